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

STEP_FIELDS = K.STEP_OUTPUTS
GAMMA_C = (Gamma.ZERO.center, Gamma.PI.center)  # branch centre of phi by gamma index (44)
F = {k: i for i, k in enumerate(STEP_FIELDS)}
I_MODE, I_MU, I_U, I_PSI, I_TAU, I_XEND, I_PEAK = (F["mode"], F["mu1"], F["u1"], F["psi"], F["tau"], F["x1_end"],
                                                  F["u_peak"])
TRAVEL, ORIGIN = 5, 0
# a phase this short (relative to 1 + t) is "vanishing"; more than STALL_AFTER in a row: the law has stalled
SHORT_RTOL = 1e-13
STALL_AFTER = 3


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


@dataclass
class Phase:
    """One phase of a closed-loop run: it starts at time t in state x and lasts tau.

    mode, mu, u: the law's decision at x (u constant unless mode is travel); xi0: (r, d,
    phi, z1, z2) at the start (phi in the law's branch, z1 on it); u_peak: max ||u|| over
    the phase (exact: travel peaks at one of its ends, derive/phases.py).
    """

    t: float
    tau: float
    mode: int
    mu: np.ndarray
    u: np.ndarray
    xi0: np.ndarray
    x: np.ndarray
    u_peak: float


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
               direction: int = 0, d2_point: int = 0, t_max: float = 100.0, max_phases: int = 10_000) -> PhaseRun:
    """The event sequence from x0, phase by phase on the closed forms (inputs already validated).

    Raises
    ------
    RuntimeError
        When a phase has no finite duration (as the hybrid simulator).
    """
    gi = int(gamma_index)
    par = (float(alpha), float(theta), *map(float, eps), float(direction), float(d2_point))
    x, t, short = np.array(x0, dtype=float), 0.0, 0
    phases: list[Phase] = []
    for _ in range(max_phases):
        row = step_one(x, gi, par)
        mode, tau = int(row[I_MODE]), float(row[I_TAU])
        # a law that keeps asking for vanishing phases has stalled: stop, do not spin
        short = short + 1 if tau <= SHORT_RTOL * (1.0 + t) else 0
        if short > STALL_AFTER:
            break
        ph = Phase(t, 0.0, mode, row[I_MU:I_MU + 2].copy(), row[I_U:I_U + 2].copy(), _xi0(row, gi), x,
                   float(row[I_PEAK]))
        phases.append(ph)
        if mode == ORIGIN:
            return PhaseRun(phases, True, t, t, x, alpha, gi, theta)
        if not math.isfinite(tau) or tau < 0:
            raise RuntimeError(no_duration(mode, t))
        tau = min(tau, t_max - t)
        ph.tau = tau
        x, t = _end_state(x, row, tau, gi, alpha, theta), t + tau
        if t >= t_max:
            break
    return PhaseRun(phases, False, math.nan, t, x, alpha, gi, theta)


def _grid(ph: Phase, dt: float) -> np.ndarray:
    """The hybrid's sample times within a phase: linspace(0, tau, n_out + 1)[:-1]."""
    n_out = int(min(max(math.ceil(ph.tau / dt), 1), 4000))
    return np.arange(n_out) * (ph.tau / n_out)


def _affine_samples(ph: Phase, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # one state's velocity from the plain-float kernel (the NumPy kernel costs ~15 us on one state)
    xs = ph.x + ts[:, None] * np.array(S.crosschain_f(ph.x.tolist(), ph.u.tolist()))
    return ts, xs, np.broadcast_to(ph.u, (ts.size, 2))


def phase_samples(run: PhaseRun, ph: Phase, dt: float, dense: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (from the phase start), states and inputs recorded for one phase (the hybrid's grid)."""
    if not dense:  # the phase's start only: the state and the law's input there
        return np.zeros(1), ph.x[None, :], ph.u[None, :]
    ts = _grid(ph, dt)
    if ph.mode == TRAVEL:
        xs, us = travel_states(ph.xi0, ph.mu[1], ts, run.alpha, run.gamma_index, run.theta)
        xs[0], us[0] = ph.x, ph.u  # the phase starts exactly where the last one ended, with the law's input
        return ts, xs, us
    return _affine_samples(ph, ts)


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
            xu[0, :5], xu[0, 5:] = ph.x, ph.u  # the phase starts exactly where the last one ended
            out[k] = (grids[k], xu[:, :5], xu[:, 5:])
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
              scale=None, t_max=100.0, max_phases: int = 10_000) -> BatchResult:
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
    res = BatchResult(np.zeros(n, bool), np.full(n, math.nan), np.zeros(n), X.copy(), np.zeros(n, int),
                      np.zeros(n, int), np.zeros(n), np.full((n, 2), -1), [""] * n)
    t, short, last = np.zeros(n), np.zeros(n, int), np.full(n, -1)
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
            short[act] = np.where(tau <= SHORT_RTOL * (1.0 + ta), short[act] + 1, 0)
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
            tau_c = np.minimum(tau, tm[act] - ta)
            xe = S[:, I_XEND:I_XEND + 5].copy()
            for j in np.flatnonzero(move & (tau_c < tau)):  # cut at t_max: rare, one by one
                xe[j] = _end_state(x[j], S[j], tau_c[j], gi, a[act][j], th[act][j])
            mv = act[move]
            res.x_final[mv] = xe[move]
            res.u_peak[mv] = np.maximum(res.u_peak[mv], S[move, I_PEAK])
            t[mv] = ta[move] + tau_c[move]
            act = mv[t[mv] < tm[mv]]
    res.t_end = t
    return res


__all__ = ["BatchResult", "Phase", "PhaseRun", "no_duration", "phase_samples", "record", "run_batch", "run_phases",
           "step_batch", "step_one", "travel_states"]
