"""The event sequence of the closed loop on the closed-form phases (derive/phases.py).

Every phase of the law has a closed form in the figure-8 coordinates: the generated
``crosschain_step_<g>`` returns the law's decision at x together with the duration of the
phase it starts, its end state and its peak ||u|` (travel: x(t) = Rot_theta x(r, d, phi0 +
mu2 t, z1, z2); every other phase: constant u, the affine flow x + t f(x, u) of (1)). A
closed-loop run is therefore a loop over that one function, with no numerical integration:

- ``run_phases`` / ``dense_output``: one state, phase by phase (the hybrid simulator), with
  dense output evaluated from the same closed forms;
- ``run_batch``: many states at once, each in its own phase, vectorised over the states
  (Monte-Carlo runs, tuning candidates). Each state may carry its own alpha, gamma, theta,
  plan and tolerances.

With ``unit_input`` (Design.unit_input, u = K(x) / ||K(x)||) the phases, their order and
their end states are the same; only the clock changes, dt_unit = ||u_law|| dt_law ((1) is
driftless). A constant-u phase lasts ||u|| tau; a travel (|phi_dot| = 1) lasts
int ||u|| dphi over its quarter loop, ``travel_time`` (Gauss-Legendre on the generated
integrand ``crosschain_travel_norm``).

Both evaluate the generated CasADi Function (its virtual machine, no compiler needed): one
state through a Function bound to NumPy buffers (~3 us a call), a batch through
``Function.map`` (``crosschain._casadi.casadi_batch``). The map evaluates the same
instructions per state as the single call, so a state gets the same bits alone or in a batch
of any size (tested), and the loop logic below is the one of the hybrid simulator.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from crosschain._casadi import casadi_batch, load_function
from crosschain._feedback import homogeneous_size
from crosschain._generated import numpy_kernels as K
from crosschain._generated import scalar_kernels as S
from crosschain._kernels import SUFFIX
from crosschain._modes import Gamma, Mode
from crosschain._transform import angle34
from crosschain._unit import unit_inputs

STEP_FIELDS = K.STEP_OUTPUTS
GAMMA_C = (Gamma.ZERO.center, Gamma.PI.center)  # branch centre of phi by gamma index (44)
F = {k: i for i, k in enumerate(STEP_FIELDS)}
I_MODE, I_MU, I_U, I_PSI, I_TAU, I_XEND, I_PEAK = (F["mode"], F["mu1"], F["u1"], F["psi"], F["tau"], F["x1_end"],
                                                  F["u_peak"])
TRAVEL, ORIGIN = 5, 0
# a phase this short (relative to 1 + t) is "vanishing"; more than STALL_AFTER in a row: the law has stalled
SHORT_RTOL = 1e-13
STALL_AFTER = 3
QUARTER = 0.5 * math.pi
# travel_time: 16 Gauss-Legendre nodes on each of the 10 panels of a quarter loop [k, k + 1] pi/2, graded
# towards its ends (c = cos 2 phi = +-1, where ||u|| ~ sqrt(phi^2 + 4 alpha^2) nears a complex zero for
# small alpha) and its middle (c = 0, where ||u|| ~ sqrt(1/2 + 4 alpha^2 c^2) does for large alpha):
# relative error <= 1e-14 against scipy's quad over ALPHA_RANGE (tests/test_unit_input.py)
TRAVEL_GL_NODES = 16
_GRADING = (1 / 8, 1 / 64)
TRAVEL_BREAKS = tuple(sorted({0.0, 0.5, 1.0} | {b for f in _GRADING for b in (f, 1 - f, 0.5 - f / 2, 0.5 + f / 2)}))
_GL_X, _GL_W = np.polynomial.legendre.leggauss(TRAVEL_GL_NODES)


def no_duration(mode: int, t: float) -> str:
    """The error of a phase without finite duration (one message for one state and for a batch)."""
    m = Mode(int(mode))
    return f"phase {m.label} (Case {m.case}) has no finite duration at t = {t}"


def _step_name(gi: int) -> str:
    return f"crosschain_step_{SUFFIX[gi]}"


class _OneStep:
    """The step Function of one gamma bound to NumPy buffers: one state per call, no conversion."""

    def __init__(self, gi: int) -> None:
        fn = load_function(_step_name(gi))
        self.x = np.zeros(5)
        self.par = [np.zeros(1) for _ in range(fn.n_in() - 1)]
        self.out = np.zeros(fn.size1_out(0))
        self.buf, self.trigger = fn.buffer()
        for i, a in enumerate([self.x, *self.par]):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))

    def __call__(self, x: np.ndarray, par: tuple[float, ...]) -> np.ndarray:
        self.x[:] = x
        for a, v in zip(self.par, par, strict=True):
            a[0] = v
        self.trigger()
        return self.out.copy()


_LOCAL = threading.local()  # buffers are per thread: concurrent runs never share them


def step_one(x, gi: int, par: tuple[float, ...]) -> np.ndarray:
    """STEP_FIELDS at one state: par = (alpha, theta, eps_phi, eps_r, eps_z, direction, d2_point)."""
    steps = getattr(_LOCAL, "steps", None)
    if steps is None:
        steps = _LOCAL.steps = {}
    fn = steps.get(gi)
    if fn is None:
        fn = steps[gi] = _OneStep(gi)
    return fn(x, par)


def step_batch(X: np.ndarray, gi: int, par: tuple[np.ndarray, ...]) -> np.ndarray:
    """STEP_FIELDS at a batch of states (n, 5); each parameter a scalar or shape (n,)."""
    return casadi_batch(_step_name(gi), X, *par)


_MONOMIALS = K.LOOP_MONOMIALS  # (a, b, e): the column phi^a cos^b sin^e of crosschain_loop_coeffs_<g>
_TOP_C = max(b for _, b, _ in _MONOMIALS)
_TOP_S = max(e for _, _, e in _MONOMIALS)


def _powers(v: np.ndarray, top: int) -> list:
    out = [None, v]  # None: the power 0, a factor 1 left out
    for _ in range(top - 1):
        out.append(out[-1] * v)
    return out


def loop_basis(phi: np.ndarray) -> np.ndarray:
    """The travel's monomials (LOOP_MONOMIALS) at the samples phi, shape (K, n): one sin and one
    cos a sample, the powers as products."""
    cs, ss = _powers(np.cos(phi), _TOP_C), _powers(np.sin(phi), _TOP_S)
    out = np.empty((len(_MONOMIALS), phi.size))
    for row, (a, b, e) in zip(out, _MONOMIALS, strict=True):
        factors = [f for f in (phi if a else None, cs[b], ss[e]) if f is not None]
        if not factors:
            row.fill(1.0)
        elif len(factors) == 1:
            row[:] = factors[0]
        else:
            np.multiply(factors[0], factors[1], out=row)
            for f in factors[2:]:
                row *= f
    return out


def _loop_coeffs(xi0, mu2: float, alpha: float, gi: int, theta: float) -> np.ndarray:
    """(7, K): the coefficients of a travel's x, u in its monomials (generated crosschain_loop_coeffs_<g>)."""
    r, d, _, z1, z2 = (float(v) for v in xi0)
    coeffs = (S.crosschain_loop_coeffs_gpi if gi else S.crosschain_loop_coeffs_g0)(r, d, z1, z2, mu2, alpha, theta)
    return np.array(coeffs).reshape(7, -1)


def travel_states(xi0, mu2: float, ts, alpha: float, gi: int, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """x(t) and u(t) along a travel phase from xi0 = (r, d, phi0, z1, z2): phi = phi0 + mu2 t.

    The loop in closed form, crosschain_loop_<g>, as (its coefficients, generated
    crosschain_loop_coeffs_<g>, evaluated once for the phase's r, d, z) @ (its monomials at the
    samples): the same polynomial in a few array passes.
    """
    phi = xi0[2] + mu2 * np.asarray(ts, dtype=float)
    out = (_loop_coeffs(xi0, mu2, alpha, gi, theta) @ loop_basis(phi)).T
    return out[:, :5], out[:, 5:]


def travel_time(phi_a, phi_b, r, alpha) -> np.ndarray:
    """Duration at ||u|| = 1 of a travel from phi_a to phi_b: r int ||u||/r dphi (|phi_dot| = 1 in law time).

    Arrays broadcast (shape (n,) or scalars). [phi_a, phi_b] must lie in one quarter loop
    [k, k + 1] pi/2 (up to the law's tolerance: travels end at the next multiple of pi/2), the
    quarter of its midpoint; the integrand ``crosschain_travel_norm`` is smooth and positive
    there, and the fixed rule (TRAVEL_GL_NODES on TRAVEL_BREAKS) is accurate to rounding.
    """
    a, b, r, alpha = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (phi_a, phi_b, r, alpha)))
    lo, hi = np.minimum(a, b)[..., None], np.maximum(a, b)[..., None]
    q = np.floor(0.5 * (lo + hi) / QUARTER)
    pts = np.sort(np.concatenate([lo, hi, np.clip((q + np.array(TRAVEL_BREAKS)) * QUARTER, lo, hi)], axis=-1),
                  axis=-1)
    half, mid = 0.5 * np.diff(pts, axis=-1), 0.5 * (pts[..., 1:] + pts[..., :-1])
    phi = mid[..., None] + half[..., None] * _GL_X
    g = K.crosschain_travel_norm(phi, 1.0, alpha[..., None, None])
    return r * np.sum(half * np.sum(_GL_W * g, axis=-1), axis=-1)


def travel_times_along(phi0: float, mu2: float, s, r: float, alpha: float) -> np.ndarray:
    """travel_time(phi0, phi0 + mu2 s_k, r, alpha) at every sample s_k (law time, ascending from 0) of
    one travel: one composite rule on the samples and TRAVEL_BREAKS together, summed cumulatively.

    Every panel lies inside one of travel_time's graded panels, so each is integrated at least
    as accurately, with at most TRAVEL_GL_NODES (n + 10) evaluations instead of 12 TRAVEL_GL_NODES n.
    """
    s = np.asarray(s, dtype=float)
    if s.size < 2:
        return np.zeros(s.size)
    ends = phi0 + mu2 * s[[0, -1]]
    lo, hi = float(ends.min()), float(ends.max())
    q = math.floor(0.5 * (lo + hi) / QUARTER)
    br = (q + np.array(TRAVEL_BREAKS)) * QUARTER
    s_br = (br[(br > lo) & (br < hi)] - phi0) / mu2
    pts = np.unique(np.concatenate([s, s_br]))
    half, mid = 0.5 * np.diff(pts), 0.5 * (pts[1:] + pts[:-1])
    g = K.crosschain_travel_norm(phi0 + mu2 * (mid[:, None] + half[:, None] * _GL_X), 1.0, alpha)
    cum = np.concatenate([[0.0], np.cumsum(half * (g @ _GL_W))])
    return r * cum[np.searchsorted(pts, s)] - r * cum[np.searchsorted(pts, s[0])]


def unit_durations(S: np.ndarray, gi: int, alpha, tau=None) -> np.ndarray:
    """The unit-input durations of the phases in step rows S (n, len(STEP_FIELDS)) lasting tau
    (law time; default their full tau): ||u|| tau, a travel's travel_time, 0 at the origin.
    alpha: scalar or shape (n,)."""
    S = np.atleast_2d(S)
    n = S.shape[0]
    tau = S[:, I_TAU] if tau is None else np.broadcast_to(np.asarray(tau, dtype=float), (n,))
    alpha = np.broadcast_to(np.asarray(alpha, dtype=float), (n,))
    mode = S[:, I_MODE].astype(int)
    with np.errstate(invalid="ignore"):  # inf * 0: a phase without finite duration stays inf / nan
        out = np.hypot(S[:, I_U], S[:, I_U + 1]) * tau
    tr = np.flatnonzero((mode == TRAVEL) & np.isfinite(tau))
    if tr.size:
        phi0 = S[tr, I_PSI] + GAMMA_C[gi]
        out[tr] = travel_time(phi0, phi0 + S[tr, I_MU + 1] * tau[tr], S[tr, F["r"]], alpha[tr])
    out[mode == ORIGIN] = 0.0
    return out


def law_time_within(row: np.ndarray, gi: int, alpha: float, budget: float) -> float:
    """The law time after which the phase of ``row`` has used ``budget`` of unit-input time
    (budget < its unit duration): exact for constant u, bisection on travel_time for a travel."""
    tau = float(row[I_TAU])
    if int(row[I_MODE]) != TRAVEL:
        return budget / float(np.hypot(row[I_U], row[I_U + 1]))
    phi0, m2, r = float(row[I_PSI]) + GAMMA_C[gi], float(row[I_MU + 1]), float(row[F["r"]])
    lo, hi = 0.0, tau
    for _ in range(60):  # the unit time is increasing in the law time: 60 halvings reach rounding
        mid = 0.5 * (lo + hi)
        if float(travel_time(phi0, phi0 + m2 * mid, r, alpha)) < budget:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass
class Phase:
    """One phase of a closed-loop run: it starts at time t in state x and lasts tau.

    mode, mu, u: the law's decision at x (u constant unless mode is travel; normalised for a
    unit-input run); xi0: (r, d, phi, z1, z2) at the start (phi in the law's branch, z1 on
    it); u_peak: max ||u|| over the phase (exact: travel peaks at one of its ends,
    derive/phases.py; 1 for a unit-input run); tau_law: its duration in the paper law's time
    (phi_dot = mu2 on a travel; = tau unless the run is unit-input).
    """

    t: float
    tau: float
    mode: int
    mu: np.ndarray
    u: np.ndarray
    xi0: np.ndarray
    x: np.ndarray
    u_peak: float
    tau_law: float = 0.0
    u_law: np.ndarray | None = None  # the paper law's u at x (None: u itself)


@dataclass
class PhaseRun:
    """The phases of one run and how it ended (the hybrid simulator's outcome)."""

    phases: list[Phase]
    reached: bool
    t_final: float  # time of the origin (nan when not reached)
    t_end: float  # time the run stopped
    x_final: np.ndarray
    alpha: float
    gamma_index: int
    theta: float
    unit_input: bool = False  # times on the unit-input clock, u normalised (Design.unit_input)

    @property
    def u_peak(self) -> float:
        """max ||u|| over the phases before the origin (exact)."""
        return max((p.u_peak for p in self.phases if p.mode != ORIGIN), default=0.0)


def _xi0(row: np.ndarray, gi: int) -> np.ndarray:
    return np.array([row[F["r"]], row[F["d"]], row[I_PSI] + GAMMA_C[gi], row[F["z1"]], row[F["z2"]]])


def _end_state(x, row, tau, gi, alpha, theta) -> np.ndarray:
    """State after tau of the phase `row` starts at x (tau <= the phase's duration)."""
    if tau == row[I_TAU]:
        return row[I_XEND:I_XEND + 5].copy()
    if int(row[I_MODE]) == TRAVEL:
        xe, _ = travel_states(_xi0(row, gi), row[I_MU + 1], [tau], alpha, gi, theta)
        return xe[0]
    return x + tau * K.crosschain_f(x, row[I_U:I_U + 2])


def run_phases(x0, *, alpha: float, gamma_index: int, theta: float, eps: tuple[float, float, float],
               direction: int = 0, d2_point: int = 0, t_max: float = 100.0, max_phases: int = 10_000,
               unit_input: bool = False) -> PhaseRun:
    """The event sequence from x0, phase by phase on the closed forms (inputs already validated).

    With ``unit_input`` the same phases in the same order, on the unit-input clock (times,
    t_max and the recorded inputs u / ||u||; see the module docstring).

    Raises
    ------
    RuntimeError
        When a phase has no finite duration (as the hybrid simulator).
    """
    gi = int(gamma_index)
    par = (float(alpha), float(theta), *map(float, eps), float(direction), float(d2_point))
    x, t, t_law, short = np.array(x0, dtype=float), 0.0, 0.0, 0
    phases: list[Phase] = []
    for _ in range(max_phases):
        row = step_one(x, gi, par)
        mode, tau = int(row[I_MODE]), float(row[I_TAU])
        # a law that keeps asking for vanishing phases has stalled: stop, do not spin (in law time, so that
        # a unit-input run stops at the same phase)
        short = short + 1 if tau <= SHORT_RTOL * (1.0 + t_law) else 0
        if short > STALL_AFTER:
            break
        u, peak, u_law = row[I_U:I_U + 2].copy(), float(row[I_PEAK]), None
        if unit_input:
            u, peak, u_law = unit_inputs(u), (1.0 if peak > 0 else 0.0), u
        ph = Phase(t, 0.0, mode, row[I_MU:I_MU + 2].copy(), u, _xi0(row, gi), x, peak, u_law=u_law)
        phases.append(ph)
        if mode == ORIGIN:
            return PhaseRun(phases, True, t, t, x, alpha, gi, theta, unit_input)
        if not math.isfinite(tau) or tau < 0:
            raise RuntimeError(no_duration(mode, t))
        tau_u = float(unit_durations(row, gi, alpha)[0]) if unit_input else tau
        if tau_u > t_max - t:  # cut at t_max (the user's clock)
            tau_u = t_max - t
            tau = law_time_within(row, gi, alpha, tau_u) if unit_input else tau_u
        ph.tau, ph.tau_law = tau_u, tau
        x, t, t_law = _end_state(x, row, tau, gi, alpha, theta), t + tau_u, t_law + tau
        if t >= t_max:
            break
    return PhaseRun(phases, False, math.nan, t, x, alpha, gi, theta, unit_input)


def _grid(ph: Phase, dt: float) -> np.ndarray:
    """The hybrid's sample times within a phase, in the law's time: linspace(0, tau_law, n_out + 1)[:-1]
    with n_out from the recorded duration (tau_law = tau unless the run is unit-input)."""
    n_out = int(min(max(math.ceil(ph.tau / dt), 1), 4000))
    return np.arange(n_out) * (ph.tau_law / n_out)


def _affine_samples(ph: Phase, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # one state's velocity from the plain-float kernel (the NumPy kernel costs ~15 us on one state)
    u_law = ph.u if ph.u_law is None else ph.u_law
    xs = ph.x + ts[:, None] * np.array(S.crosschain_f(ph.x.tolist(), u_law.tolist()))
    if ph.u_law is not None and ph.tau_law > 0:
        ts = ts * (ph.tau / ph.tau_law)  # unit-input: constant u, unit time = ||u_law|| law time
    return ts, xs, np.broadcast_to(ph.u, (ts.size, 2))


def _unit_travel(run: PhaseRun, ph: Phase, ts, us) -> tuple[np.ndarray, np.ndarray]:
    """A travel's law-time samples at their unit-input times, with u / ||u|| (unit-input runs)."""
    if not run.unit_input:
        return ts, us
    return travel_times_along(ph.xi0[2], ph.mu[1], ts, ph.xi0[0], run.alpha), unit_inputs(us)


def phase_samples(run: PhaseRun, ph: Phase, dt: float, dense: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (from the phase start), states and inputs recorded for one phase (the hybrid's grid)."""
    if not dense:  # the phase's start only: the state and the law's input there
        return np.zeros(1), ph.x[None, :], ph.u[None, :]
    ts = _grid(ph, dt)
    if ph.mode == TRAVEL:
        xs, us = travel_states(ph.xi0, ph.mu[1], ts, run.alpha, run.gamma_index, run.theta)
        return _travel_samples(run, ph, ts, xs, us)
    return _affine_samples(ph, ts)


def _travel_samples(run: PhaseRun, ph: Phase, ts, xs, us) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A travel's samples as recorded: on the run's clock, starting exactly where the last phase
    ended, with the law's input there."""
    ts, us = _unit_travel(run, ph, ts, us)
    xs[0], us[0] = ph.x, ph.u
    return ts, xs, us


def dense_samples(run: PhaseRun, dt: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``phase_samples(run, ph, dt, True)`` of every phase before the origin, the monomials of all
    the travels evaluated in one pass (their fixed cost paid once a run, not once a phase)."""
    phases = [ph for ph in run.phases if ph.mode != ORIGIN]
    grids = [_grid(ph, dt) for ph in phases]
    travels = [k for k, ph in enumerate(phases) if ph.mode == TRAVEL]
    out = [None if ph.mode == TRAVEL else _affine_samples(ph, ts) for ph, ts in zip(phases, grids, strict=True)]
    if travels:
        basis = loop_basis(np.concatenate([phases[k].xi0[2] + phases[k].mu[1] * grids[k] for k in travels]))
        i = 0
        for k in travels:
            ph, n = phases[k], grids[k].size
            xu = (_loop_coeffs(ph.xi0, ph.mu[1], run.alpha, run.gamma_index, run.theta) @ basis[:, i:i + n]).T
            i += n
            out[k] = _travel_samples(run, ph, grids[k], xu[:, :5], xu[:, 5:])
    return out


def record(run: PhaseRun, rec, dt: float, dense: bool):
    """Feed a recorder (``.switch(t, mode)``, ``.add(t, x, u, mu, mode)``) with the run's samples,
    as the hybrid simulator records them; returns rec."""
    samples = iter(dense_samples(run, dt)) if dense else None
    for ph in run.phases:
        rec.switch(ph.t, ph.mode, float(np.sign(ph.mu[1])) if ph.mode == TRAVEL else 0.0)
        if ph.mode == ORIGIN:
            rec.add(ph.t, ph.x, np.zeros(2), ph.mu, ph.mode)
            return rec
        ts, xs, us = next(samples) if dense else phase_samples(run, ph, dt, False)
        rec.add(ph.t + ts, xs, us, ph.mu, ph.mode)
    last = rec.last_mode if rec.last_mode is not None else TRAVEL
    rec.add(run.t_end, run.x_final, np.zeros(2), np.zeros(2), last)
    return rec


# --------------------------------------------------------------------------- batch


def prerotation_angles(X: np.ndarray) -> np.ndarray:
    """theta of (34) for each row, by the one-state function itself: NumPy's vectorised arctan2
    can differ from math.atan2 in the last bit, and a state must get the same run alone or in a
    batch."""
    return np.array([angle34(x) for x in X])


def homogeneous_sizes(X: np.ndarray) -> np.ndarray:
    """crosschain._feedback.homogeneous_size for each row (the same bits, see prerotation_angles)."""
    return np.array([homogeneous_size(x) for x in X])


@dataclass
class BatchResult:
    """Outcome of ``run_batch`` per state (leading axis n).

    reached, t_final (nan if not), t_end (time the run stopped), x_final (n, 5), n_switches
    (mode changes, as Trajectory.n_switches), n_phases, u_peak (max ||u|| before the origin,
    exact), last_change (n, 2): the (old, new) modes of the last mode change (-1: none),
    error: "" or why the run raised (a phase without finite duration).
    """

    reached: np.ndarray
    t_final: np.ndarray
    t_end: np.ndarray
    x_final: np.ndarray
    n_switches: np.ndarray
    n_phases: np.ndarray
    u_peak: np.ndarray
    last_change: np.ndarray
    error: list[str]


def _per_state(v, n: int, name: str) -> np.ndarray:
    a = np.broadcast_to(np.asarray(v, dtype=float), (n,))
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: must be finite")
    return np.array(a)


def run_batch(X0, *, alpha=1.0, gamma_index=1, theta=None, direction=0, d2_point=0, tol: float = 1e-11,
              scale=None, t_max=100.0, max_phases: int = 10_000, unit_input=False) -> BatchResult:
    """Run the closed loop from every row of X0 at once (the hybrid simulator's event sequence).

    Parameters
    ----------
    X0 : array_like, shape (n, 5)
        Initial states.
    alpha, gamma_index, theta, direction, d2_point : scalar or array_like, shape (n,)
        The law's design per state; gamma_index 0 (gamma = 0) or 1 (gamma = pi); theta None:
        (34) from each state.
    tol, scale : float, or scale array_like (n,)
        The law's tolerances (tol, tol scale, tol scale^3); scale None: 1 + the homogeneous
        size of each state, as ``simulate``.
    t_max : float or array_like (n,)
        Time limit per state.
    max_phases : int
        Bound on the phases of one state.
    unit_input : bool or array_like of bool, shape (n,)
        Run the unit-input law (Design.unit_input) for these states: the same phases, times
        on the unit-input clock (t_max too), u_peak 1.

    Returns
    -------
    BatchResult
    """
    X = np.array(X0, dtype=float)
    if X.ndim != 2 or X.shape[1] != 5 or not np.all(np.isfinite(X)):
        raise ValueError(f"X0: expected finite values of shape (n, 5), got {X.shape}")
    n = X.shape[0]
    a = _per_state(alpha, n, "alpha")
    gis = np.broadcast_to(np.asarray(gamma_index), (n,)).astype(int)
    th = prerotation_angles(X) if theta is None else _per_state(theta, n, "theta")
    sc = 1.0 + homogeneous_sizes(X) if scale is None else _per_state(scale, n, "scale")
    eps = (np.full(n, float(tol)), tol * sc, tol * sc**3)
    dr, d2 = _per_state(direction, n, "direction"), _per_state(d2_point, n, "d2_point")
    tm = _per_state(t_max, n, "t_max")
    unit = np.array(np.broadcast_to(np.asarray(unit_input, dtype=bool), (n,)))
    res = BatchResult(np.zeros(n, bool), np.full(n, math.nan), np.zeros(n), X.copy(), np.zeros(n, int),
                      np.zeros(n, int), np.zeros(n), np.full((n, 2), -1), [""] * n)
    t, t_law, short, last = np.zeros(n), np.zeros(n), np.zeros(n, int), np.full(n, -1)
    last_dir = np.zeros(n)  # sign of the last travel (0: not a travel), as Recorder.switch counts reversals
    for gi in (0, 1):
        act = np.flatnonzero(gis == gi)
        for _ in range(max_phases):
            if act.size == 0:
                break
            x = res.x_final[act]
            S = step_batch(x, gi, (a[act], th[act], eps[0][act], eps[1][act], eps[2][act], dr[act], d2[act]))
            mode, tau = S[:, I_MODE].astype(int), S[:, I_TAU]
            ta = t[act]
            # stall test in law time: a unit-input run stops at the same phase as the paper's
            short[act] = np.where(tau <= SHORT_RTOL * (1.0 + t_law[act]), short[act] + 1, 0)
            go = short[act] <= STALL_AFTER
            d = np.where(mode == TRAVEL, np.sign(S[:, I_MU + 1]), 0.0)
            reversed_ = (mode == last[act]) & (d != 0) & (last_dir[act] != 0) & (d != last_dir[act])
            changed = go & (last[act] >= 0) & ((mode != last[act]) | reversed_)
            last_dir[act[go]] = d[go]
            res.n_switches[act] += changed
            res.last_change[act[changed]] = np.stack([last[act][changed], mode[changed]], axis=-1)
            last[act[go]] = mode[go]
            res.n_phases[act] += go
            origin = go & (mode == ORIGIN)
            res.reached[act[origin]] = True
            res.t_final[act[origin]] = ta[origin]
            bad = go & ~origin & ~(np.isfinite(tau) & (tau >= 0))
            for i in act[bad]:
                res.error[i] = f"RuntimeError: {no_duration(last[i], t[i])}"
            move = go & ~origin & ~bad
            ua = unit[act]
            tau_u = tau.copy()  # the phase's duration on each state's clock
            if ua.any():
                iu = np.flatnonzero(ua & move)
                tau_u[iu] = unit_durations(S[iu], gi, a[act][iu])
            tau_uc = np.minimum(tau_u, tm[act] - ta)
            tau_c = tau.copy()  # and in law time, cut at t_max
            xe = S[:, I_XEND:I_XEND + 5].copy()
            for j in np.flatnonzero(move & (tau_uc < tau_u)):  # cut at t_max: rare, one by one
                tau_c[j] = (law_time_within(S[j], gi, a[act][j], tau_uc[j]) if ua[j] else tau_uc[j])
                xe[j] = _end_state(x[j], S[j], tau_c[j], gi, a[act][j], th[act][j])
            mv = act[move]
            res.x_final[mv] = xe[move]
            peak = np.where(ua[move], np.where(S[move, I_PEAK] > 0, 1.0, 0.0), S[move, I_PEAK])
            res.u_peak[mv] = np.maximum(res.u_peak[mv], peak)
            t_law[mv] = t_law[mv] + tau_c[move]
            t[mv] = ta[move] + tau_uc[move]
            act = mv[t[mv] < tm[mv]]
    res.t_end = t
    return res


__all__ = ["TRAVEL_BREAKS", "TRAVEL_GL_NODES", "BatchResult", "Phase", "PhaseRun", "law_time_within", "no_duration",
           "phase_samples", "record", "run_batch", "run_phases", "step_batch", "step_one", "travel_states",
           "travel_time", "travel_times_along", "unit_durations"]
