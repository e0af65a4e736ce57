"""The static switched law of Section III-D as ``scipy.integrate.solve_ivp`` events.

The static feedback u = K(x) is discontinuous: its switching sets {psi = k pi/2},
{z1 = 0}, {z2 = 0}, {r = 0}, {x2_bar = 0}, {r = r_target} have zero width, and a
trajectory integrated (or sampled) with u = K(x) re-evaluated at every step crosses
them without ever being *on* them, so the law never sees that a phase has ended
(tests/test_events.py::test_static_law_in_a_plain_zoh_loop_stalls). Its solutions
are those of the hybrid system "mode held until its switching set is reached":
an event-driven simulation. This module offers exactly that to solve_ivp users:

- ``switching_events(K, x)`` gives the phase the law starts at x: the right-hand
  side of (1) with that mode's input held, and the event functions whose zeros are
  the switching sets that end the mode (terminal, with the direction of crossing);
- ``solve_switched(K, x0)`` is the driver loop: it restarts solve_ivp at each event
  with the mode the law picks there, until the law reports the origin (mode 0).

SciPy is optional (a test dependency): it is imported only when ``solve_switched``
runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.kernels import by_gamma
from crosschain._core.modes import MODE_NAMES, Mode
from crosschain._core.unit import unit_inputs
from crosschain._core.validate import MAX_REACH_TOL, choice, one_state, positive, positive_int
from crosschain._generated.numpy_kernels import crosschain_f as _field  # unchecked: the solver passes finite arrays
from crosschain._law.feedback import SwitchedFeedback
from crosschain._model.dynamics import mu_to_u
from crosschain._model.transform import rotate, to_x

__all__ = ["EventSolution", "SwitchingPhase", "solve_switched", "switching_events"]

HALF_PI = 0.5 * math.pi


def _wrap(a: float) -> float:
    """a in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _next_set(psi: float, direction: float, eps: float) -> float:
    """The next multiple of pi/2 strictly (by more than eps) ahead of psi in the direction of travel."""
    k = psi / HALF_PI
    if direction > 0:
        return (math.floor(k + 2 * eps / HALF_PI) + 1) * HALF_PI
    return (math.ceil(k - 2 * eps / HALF_PI) - 1) * HALF_PI


def _event(fun: Callable[[float, np.ndarray], float], direction: float, name: str):
    """Mark fun as a terminal solve_ivp event crossing zero in ``direction``."""
    fun.terminal = True
    fun.direction = float(direction)
    fun.__name__ = name
    return fun


@dataclass(frozen=True)
class SwitchingPhase:
    """One phase of the static law: the mode chosen at the start state and how it ends.

    Attributes
    ----------
    mode : int
        Mode (index into crosschain.MODE_NAMES) the law picks at ``x_start``.
    x_start : numpy.ndarray, shape (5,)
        State where the phase starts.
    fun : callable
        ``fun(t, x) -> xdot``: (1) with the mode held, for ``solve_ivp``. In the modes with
        mu2 = 0 (1, 2, 3, 4, 6, 7) phi does not move, so the input of (27) is the constant
        ``u_start``; on a travel (mode 5) u = Rot_theta (27)(xi(x), (0, mu2)) follows the state
        (divided by its norm when ``K.unit_input``: the same events, reached at the unit-input times).
    events : tuple of callables
        ``g(t, x)``: zero on the switching set that ends the mode, ``terminal = True``,
        ``direction`` the sign of g's crossing. Empty in mode 0 (the origin).
    u_start : numpy.ndarray, shape (2,)
        The law's input at ``x_start``.
    target : float
        The value the ended quantity reaches (psi set, r_target, or 0).
    horizon : float
        Time by which the phase is over (inf: none). In mode 3 with r decreasing, r
        reaches 0 at r/|C| and the line of constant u goes on out of the other side of D,
        where z1 crosses back: integrate no further than this, or a long step can jump over
        both crossings. Where z1 = 0 only at r = 0 (x4_bar = 0) the event touches zero
        there without crossing; ``solve_switched`` then ends the phase at the horizon.
    """

    mode: int
    x_start: np.ndarray
    fun: Callable[[float, np.ndarray], np.ndarray]
    events: tuple
    u_start: np.ndarray
    target: float
    horizon: float = math.inf

    @property
    def name(self) -> str:
        return MODE_NAMES[self.mode]


def switching_events(K: SwitchedFeedback, x) -> SwitchingPhase:
    """The phase the static law K starts at x: held-mode dynamics and the events that end it.

    Parameters
    ----------
    K : SwitchedFeedback
        The static law (its tolerances decide which set x is on).
    x : array_like, shape (5,)
        State of (1).

    Returns
    -------
    SwitchingPhase
        Pass ``phase.fun`` and ``phase.events`` to ``scipy.integrate.solve_ivp``; at the
        terminal event call ``switching_events(K, x_event)`` again (``solve_switched`` does).

    Raises
    ------
    ValueError
        If K is not a SwitchedFeedback or x is not one finite state.

    Examples
    --------
    >>> import crosschain
    >>> K = crosschain.SwitchedFeedback.for_initial_state(crosschain.PAPER_X0)
    >>> ph = crosschain.switching_events(K, crosschain.PAPER_X0)
    >>> ph.mode, ph.events[0].direction          # travel, psi increasing to the next set
    (5, 1.0)
    """
    if not isinstance(K, SwitchedFeedback):
        raise ValueError(f"K: expected a SwitchedFeedback, got {type(K).__name__}")
    xs = one_state(x, "x")
    out = K.law(xs)
    mode = int(out.mode[0])
    u0 = out.u[0].copy()
    mu = out.mu[0].copy()
    theta, alpha, gc = K.theta, K.alpha, K.gamma_c
    to_xi_k = by_gamma("x_to_xi", K.gamma_index)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])

    def xi_of(y: np.ndarray) -> np.ndarray:
        return to_xi_k(rotate(y, theta)[None, :], alpha)[0]

    def held(t: float, y: np.ndarray) -> np.ndarray:  # modes with mu2 = 0: phi fixed, u constant
        return _field(y, u0)

    fun: Callable[[float, np.ndarray], np.ndarray] = held
    xb = rotate(xs, theta)
    target, horizon = 0.0, math.inf
    if mode == Mode.ORIGIN:
        events: tuple = ()
    elif mode == Mode.D_TO_ZERO:  # x2_bar -> 0 at unit speed
        events = (_event(lambda t, y: rotate(y, theta)[1], -math.copysign(1.0, xb[1]), "x2_bar"),)
    elif mode == Mode.R_TO_ZERO:  # r -> 0 at phi = gamma: there x1_bar = r cos(gamma_c)
        events = (_event(lambda t, y: rotate(y, theta)[0] * math.cos(gc), -1.0, "r"),)
    elif mode == Mode.Z1_AT_FAR_END:  # z1 on the law's branch of the far end of D1: x4_bar - k r^3
        phi_far = gc + float(out.branch[0]) * math.pi
        k_far = float(to_x([1.0, float(out.d[0]), phi_far, 0.0, 0.0], alpha, K.gamma)[3])

        def z1_far(t, y):
            return rotate(y, theta)[3] - k_far * xi_of(y)[0] ** 3

        events = (_event(z1_far, -math.copysign(1.0, z1_far(0.0, xs)), "z1"),)
        cos_far = math.cos(phi_far)  # r_dot = C mu1 (26)
        if mu[0] * cos_far < 0:
            horizon = float(out.r[0]) / abs(cos_far)
            if K.unit_input:  # at ||u|| = 1 the law's time stretches by its ||u|| (constant here)
                horizon *= float(np.hypot(*mu_to_u(xi_of(xs), mu, alpha)))
    elif mode == Mode.Z2_AT_D2:
        z2_0 = float(xi_of(xs)[4])
        events = (_event(lambda t, y: xi_of(y)[4], -math.copysign(1.0, z2_0), "z2"),)
    elif mode in (Mode.EXIT_D, Mode.ENLARGE_R):  # r grows to the law's r_target (exit from D / enlarge the loop)
        target = float(out.r_target[0])
        events = (_event(lambda t, y: xi_of(y)[0] - target, 1.0, "r"),)
    else:  # Mode.TRAVEL: phi_dot = mu2 = +-1 to the next multiple of pi/2
        m2 = float(mu[1])
        target = _next_set(float(out.psi[0]), m2, K.eps[0])

        unit = K.unit_input

        def travel(t: float, y: np.ndarray) -> np.ndarray:
            u = rot @ mu_to_u(xi_of(y), (0.0, m2), alpha)
            return _field(y, unit_inputs(u) if unit else u)

        # continuous within a quarter loop: the wrap cut is at the point opposite the target
        events = (_event(lambda t, y: _wrap(float(xi_of(y)[2]) - gc - target), m2, "psi"),)
        fun = travel
    return SwitchingPhase(mode=mode, x_start=xs, fun=fun, events=events, u_start=u0, target=target,
                          horizon=horizon)


@dataclass
class EventSolution:
    """An event-driven solve_ivp run of the static law.

    Attributes
    ----------
    t, x : numpy.ndarray, shapes (m,), (m, 5)
        The integrator's steps, phases concatenated (each event time appears at the end of
        one phase and the start of the next).
    event_t : numpy.ndarray, shape (p,)
        Start time of each phase.
    event_mode : numpy.ndarray of int, shape (p,)
        Mode of each phase (the last one is 0 when the origin was reached).
    reached : bool
        True only when the law chose mode 0 (origin) at the final state and
        ``||x_final||_inf <= tol``.
    x_final : numpy.ndarray, shape (5,)
        Final state.
    t_final : float
        Final time.
    n_switches : int
        Number of mode changes (consecutive phases of the same mode, e.g. a travel passing
        D2 without stopping, are not changes).
    nfev : int
        Right-hand-side evaluations, all phases.
    message : str
        Why the run stopped.
    phases : list of SwitchingPhase
        Every phase, in order (``phases[i].x_start`` is the state at ``event_t[i]``).
    """

    t: np.ndarray
    x: np.ndarray
    event_t: np.ndarray
    event_mode: np.ndarray
    reached: bool
    x_final: np.ndarray
    t_final: float
    n_switches: int
    nfev: int
    message: str = ""
    phases: list = field(default_factory=list, repr=False)


def solve_switched(K: SwitchedFeedback, x0, *, t_max: float = 100.0, tol: float = 1e-6,
                   method: str = "DOP853", rtol: float = 1e-12, atol: float = 1e-12,
                   max_phases: int = 200) -> EventSolution:
    """Integrate (1) under the static law with solve_ivp, one call per phase, restarting at each event.

    Parameters
    ----------
    K : SwitchedFeedback
        The static law. Its tolerances must exceed the integrator's error at an event (the
        state solve_ivp returns is on the set only to about ``rtol * norm(x)``), e.g.
        ``SwitchedFeedback.for_initial_state(x0, tol=1e-9)`` with the default rtol.
    x0 : array_like, shape (5,)
        Initial state.
    t_max : float
        Time limit, > 0.
    tol : float
        ``reached`` requires ``||x_final||_inf <= tol``, > 0.
    method : {"DOP853", "RK45", "Radau", "LSODA"}
        solve_ivp method.
    rtol, atol : float
        solve_ivp tolerances, > 0.
    max_phases : int
        Bound on the number of phases (a stalled law stops here, ``reached = False``).

    Returns
    -------
    EventSolution
    """
    if not isinstance(K, SwitchedFeedback):
        raise ValueError(f"K: expected a SwitchedFeedback, got {type(K).__name__}")
    xs = one_state(x0)
    t_max, tol = positive(t_max, "t_max"), positive(tol, "tol")
    if tol > MAX_REACH_TOL:
        raise ValueError(f"tol: a reach tolerance must be <= {MAX_REACH_TOL:g} (a larger one is no target), "
                         f"got {tol:g}")
    method = choice(method, "method", ("DOP853", "RK45", "Radau", "LSODA"))
    rtol, atol = positive(rtol, "rtol"), positive(atol, "atol")
    max_phases = positive_int(max_phases, "max_phases")
    from scipy.integrate import solve_ivp  # optional dependency: only this driver needs it

    ts, xs_out, ev_t, ev_mode, phases = [np.array([0.0])], [xs[None, :]], [], [], []
    t, x, nfev, message, reached = 0.0, xs.copy(), 0, "max_phases reached", False
    short = 0
    for _ in range(max_phases):
        ph = switching_events(K, x)
        ev_t.append(t)
        ev_mode.append(ph.mode)
        phases.append(ph)
        if ph.mode == Mode.ORIGIN:
            reached = bool(np.max(np.abs(x)) <= tol)
            message = "origin (Mode.ORIGIN)" if reached else f"Mode.ORIGIN at ||x||inf = {np.max(np.abs(x)):.3g} > tol"
            break
        t_end = min(t_max, t + ph.horizon)
        sol = solve_ivp(ph.fun, (t, t_end), x, method=method, events=ph.events, rtol=rtol, atol=atol)
        nfev += int(sol.nfev)
        if sol.status == -1:
            message = f"solve_ivp failed in {ph.name}: {sol.message}"
            break
        hit = sol.status == 1 and sol.t_events[0].size > 0
        t_new = float(sol.t_events[0][0]) if hit else float(sol.t[-1])
        x_new = sol.y_events[0][0] if hit else sol.y[:, -1]
        ts.append(sol.t[1:])
        xs_out.append(sol.y[:, 1:].T)
        if hit and (sol.t.size == 0 or sol.t[-1] != t_new):
            ts.append(np.array([t_new]))
            xs_out.append(x_new[None, :])
        # a law that keeps asking for vanishing phases has stalled: stop, do not spin
        short = short + 1 if t_new - t <= 1e-12 * (1.0 + t) else 0
        t, x = t_new, np.asarray(x_new, dtype=float).copy()
        if short > 3:
            message = f"stalled in {ph.name} at t = {t:.6g}"
            break
        if not hit and t_end == t_max:
            message = f"t_max = {t_max} reached in {ph.name}"
            break
        # at the horizon (mode 3: r = 0, where z1 = x4_bar - k r^3 may touch 0 without crossing)
        # the phase is over as well: the law decides what follows
    modes = np.asarray(ev_mode, dtype=int)
    n_switches = int(np.count_nonzero(np.diff(modes))) if modes.size > 1 else 0
    return EventSolution(t=np.concatenate(ts), x=np.concatenate(xs_out), event_t=np.asarray(ev_t),
                         event_mode=modes, reached=reached, x_final=x, t_final=t, n_switches=n_switches,
                         nfev=nfev, message=message, phases=phases)
