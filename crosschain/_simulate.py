"""Closed-loop simulation of (1) under the switched feedback: hybrid and sampled.

Both simulators integrate the original dynamics (1) in x; the figure-8
coordinates only decide the input. ``hybrid`` is event-driven: each phase has
constant mu, its length comes from the derived mu-dynamics, and the state is
propagated exactly (constant u: the flow of (1) is affine in t) or spectrally
(travel along a loop, where u varies). ``sampled`` is the digital controller:
u is held for dt; a held mode is kept until its own target is crossed, which
bounds the number of mode changes as dt -> 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crosschain._dynamics import mu_to_u, xi_dot
from crosschain._feedback import MODE_NAMES, SwitchedFeedback, homogeneous_size
from crosschain._integrate import flow_constant_input, integrate_inputs
from crosschain._kernels import MODE_CASE
from crosschain._transform import rotate, to_x
from crosschain._tuning import OBJECTIVES
from crosschain._validate import choice, flag, gamma_index, one_state, plan_sign, positive, positive_int, real

HALF_PI = 0.5 * math.pi


@dataclass
class Trajectory:
    """A closed-loop run of (1).

    Attributes
    ----------
    t : numpy.ndarray, shape (m,)
        Sample times (every switching instant is a sample).
    x : numpy.ndarray, shape (m, 5)
        States of (1).
    u : numpy.ndarray, shape (m, 2)
        Inputs applied from each sample on.
    mu : numpy.ndarray, shape (m, 2)
        New inputs of (27) (zero in Cases 0, 1 and 4, which act on u directly).
    case : numpy.ndarray, shape (m,)
        Case 0-4 of Section III-D.
    mode : numpy.ndarray, shape (m,)
        Sub-mode, an index into crosschain.MODE_NAMES.
    events : list of (float, str)
        Every mode change: time and what was reached.
    reached : bool
        True when the origin was reached within t_max.
    t_final : float
        First time the origin is reached (nan if not reached).
    x_final : numpy.ndarray, shape (5,)
        Last state.
    n_switches : int
        Number of mode changes.
    method : str
        "hybrid" or "sampled".
    alpha, gamma, theta : float
        The law's aspect ratio, final reference and pre-rotation angle.
    direction, d2_point : int
        The law's plan inputs (0: chosen by the law's cost), see SwitchedFeedback.
    x0 : numpy.ndarray, shape (5,)
        Initial state.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    mu: np.ndarray
    case: np.ndarray
    mode: np.ndarray
    events: list[tuple[float, str]]
    reached: bool
    t_final: float
    x_final: np.ndarray
    n_switches: int
    method: str = "hybrid"
    alpha: float = 1.0
    gamma: float = math.pi
    theta: float = 0.0
    direction: int = 0
    d2_point: int = 0
    x0: np.ndarray = field(default_factory=lambda: np.zeros(5))

    @property
    def u_applied(self) -> np.ndarray:
        """The inputs of the samples before t_final (all samples when not reached), shape (k, 2).

        The sample at t_final records u = 0 at the origin; it is not an input of the run.
        """
        return self.u[self.t < self.t_final] if self.reached else self.u

    @property
    def u_peak(self) -> float:
        """max ||u|| over ``u_applied`` (rotation invariant).

        The travel phases vary u, so it is exact only as fine as the output (dense, dt).
        Since (1) is driftless, ``t_final * u_peak`` is the reach time of the same path with
        the inputs scaled to peak norm 1.
        """
        u = self.u_applied
        return float(np.max(np.hypot(u[:, 0], u[:, 1]))) if u.size else 0.0


def event_name(old: int, new: int) -> str:
    """What a change of mode from old to new means on the paper's timeline."""
    if old == 3:
        return "z1 = 0"
    if old == 4:
        return "z2 = 0"
    if old == 6:
        return "left D"
    if old == 7:
        return "loop enlarged"
    return {0: "origin reached", 1: "r = 0 (sigma1)", 2: "phi = gamma (sigma2)",
            3: "far end of D1 reached", 4: "D2 reached", 5: "travel", 6: "entered D",
            7: "phi = gamma (loop too small)"}[new]


class _Recorder:
    """Collects samples and events of either simulator."""

    def __init__(self) -> None:
        self.t, self.x, self.u, self.mu, self.mode = [], [], [], [], []
        self.events: list[tuple[float, str]] = []
        self.last_mode: int | None = None
        self.last_added: tuple[int, int] | None = None

    def add(self, t, x, u, mu, mode) -> None:
        t = np.atleast_1d(t)
        self.t.append(t)
        self.x.append(np.atleast_2d(x))
        self.u.append(np.broadcast_to(u, (t.size, 2)))
        self.mu.append(np.broadcast_to(mu, (t.size, 2)))
        self.mode.append(np.full(t.size, mode))

    def switch(self, t: float, mode: int) -> None:
        if self.last_mode is not None and mode != self.last_mode:
            self.events.append((float(t), event_name(self.last_mode, mode)))
        self.last_mode = mode

    def result(self, reached, t_final, x_final, **meta) -> Trajectory:
        mode = np.concatenate(self.mode).astype(int)
        return Trajectory(
            t=np.concatenate(self.t), x=np.concatenate(self.x), u=np.concatenate(self.u),
            mu=np.concatenate(self.mu), case=np.asarray(MODE_CASE)[mode], mode=mode,
            events=self.events, reached=bool(reached), t_final=float(t_final),
            x_final=np.asarray(x_final, dtype=float), n_switches=len(self.events), **meta)


def _next_set(psi: float, direction: float, eps: float) -> float:
    """The next multiple of pi/2 strictly ahead of psi in the direction of travel."""
    k = psi / HALF_PI
    if direction > 0:
        return (math.floor(k + 2 * eps / HALF_PI) + 1) * HALF_PI
    return (math.ceil(k - 2 * eps / HALF_PI) - 1) * HALF_PI


def _phase(K: SwitchedFeedback, x: np.ndarray):
    """(mode, mu, u or u(t), duration) of the phase the law starts at x."""
    out = K.law(x)
    mode = int(out.mode[0])
    mu, u = out.mu[0], out.u[0]
    r, d, psi = float(out.r[0]), float(out.d[0]), float(out.psi[0])
    phi = psi + K.gamma_c
    xi = np.array([r, d, phi, out.z1[0], out.z2[0]])
    if mode == 0:
        return mode, mu, u, 0.0
    if mode == 1:  # Case 1 in the original inputs: x2_bar -> 0 at unit speed
        return mode, mu, u, abs(rotate(x, K.theta)[1])
    if mode == 2:  # r -> 0 at phi = gamma: r_dot = C mu1 = -|C|
        return mode, mu, u, r / abs(math.cos(phi))
    if mode == 3:  # far end of D1: z1 = x4_bar - k r^3 with k from the derived transform
        k = to_x([1.0, d, phi, 0.0, 0.0], K.alpha, K.gamma)[3]
        r_star = (rotate(x, K.theta)[3] / k) ** (1.0 / 3.0)
        return mode, mu, u, abs(r - r_star) / abs(math.cos(phi))
    if mode == 4:  # D2: z2_dot = g2 mu1 with r fixed (C = 0)
        g2 = xi_dot(xi, [1.0, 0.0], K.alpha, K.gamma)[4]
        return mode, mu, u, abs(out.z2[0] / g2)
    if mode == 5:  # travel: phi_dot = mu2 = +-1 to the next switching set
        target = _next_set(psi, mu[1], K.eps[0])
        c, s = math.cos(K.theta), math.sin(K.theta)
        rot = np.array([[c, -s], [s, c]])

        def u_of_t(t, xi=xi, m2=mu[1]):
            xis = np.repeat(xi[None, :], len(t), axis=0)
            xis[:, 2] = phi + m2 * t
            return mu_to_u(xis, np.broadcast_to([0.0, m2], (len(t), 2)), K.alpha) @ rot.T

        return mode, mu, u_of_t, abs(target - psi)
    if mode == 7:  # enlarge r at phi = gamma, where only r moves
        return mode, mu, u, abs(out.r_target[0] - r) / abs(math.cos(phi))
    # 6: leave D along gamma's radial segment, where r = t, to the law's exit radius
    return mode, mu, u, float(out.r_target[0])


def _hybrid(K: SwitchedFeedback, x0: np.ndarray, dt: float, t_max: float, dense: bool,
            max_phases: int) -> tuple[_Recorder, bool, float, np.ndarray]:
    rec = _Recorder()
    x, t = x0.copy(), 0.0
    short = 0
    for _ in range(max_phases):
        mode, mu, u, tau = _phase(K, x)
        # a law that keeps asking for vanishing phases has stalled: stop, do not spin
        short = short + 1 if tau <= 1e-13 * (1.0 + t) else 0
        if short > 3:
            break
        rec.switch(t, mode)
        if mode == 0:
            rec.add(t, x, np.zeros(2), mu, mode)
            return rec, True, t, x
        if not math.isfinite(tau) or tau < 0:
            raise RuntimeError(f"phase {MODE_NAMES[mode]} has no finite duration at t = {t}")
        tau = min(tau, t_max - t)
        n_out = int(min(max(math.ceil(tau / dt), 1), 4000)) if dense else 1
        ts = np.linspace(0.0, tau, n_out + 1)[:-1]
        if callable(u):
            arc = integrate_inputs(x, u, tau, n=48 if tau <= 2.0 else 96)
            xs, us, x_end = arc(ts), u(ts), arc.x[-1]
        else:
            xs, us, x_end = flow_constant_input(x, u, ts), u, flow_constant_input(x, u, tau)
        rec.add(t + ts, xs, us, mu, mode)
        x, t = x_end, t + tau
        if t >= t_max:
            break
    rec.add(t, x, np.zeros(2), np.zeros(2), rec.last_mode if rec.last_mode is not None else 5)
    return rec, False, math.nan, x


def simulate(x0, alpha: float = 1.0, gamma: float = math.pi, method: str = "hybrid",
             dt: float = 1e-3, t_max: float = 100.0, *, prerotate: bool = True,
             theta: float | None = None, direction: int = 0, d2_point: int = 0, tuned: bool | str = False,
             dense: bool = True, max_phases: int = 10_000) -> Trajectory:
    """Simulate (1) in closed loop with the switched feedback from x0.

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state of (1).
    alpha : float
        Aspect ratio of the loop (14), > 0.
    gamma : {0, pi}
        Final reference of phi (43).
    method : {"hybrid", "sampled"}
        Event-driven exact phases, or a zero-order hold at period dt.
    dt : float
        Sampling period (sampled) or output resolution (hybrid), > 0.
    t_max : float
        Time limit, > 0; a run that has not reached the origin by then returns
        ``reached = False``.
    prerotate : bool
        Apply the pre-rotation of Section III-C (theta of (34)); with x1 = x2 = 0
        it is undefined and theta = 0 is used.
    theta : float, optional
        An explicit pre-rotation angle instead of (34) (any angle is admissible:
        (1) is invariant under (35)-(39)); overrides ``prerotate``.
    direction : {0, 1, -1}
        Direction of travel on the loop to the far end of D1 (psi = direction * pi);
        0 lets the law's cost choose. See SwitchedFeedback.
    d2_point : {0, 1, -1}
        Point of D2 (psi = d2_point * pi/2) where z2 is steered; 0: the nearer one.
    tuned : bool or {"time", "normalized"}
        Choose alpha, gamma, theta, direction and d2_point per x0 for the shortest reach
        time (``SwitchedFeedback.tuned``; True means "time", "normalized" the shortest
        reach time at peak input norm 1, crosschain._tuning); the alpha, gamma, theta,
        direction and d2_point arguments are then ignored.
    dense : bool
        Record every output sample (hybrid: every dt within each phase; sampled: every
        sample); else only the switching instants and the final state.
    max_phases : int
        Safety bound on the number of phases (hybrid).

    Returns
    -------
    Trajectory
    """
    xs = one_state(x0)
    a = positive(alpha, "alpha")
    gi = gamma_index(gamma)
    method = choice(method, "method", ("hybrid", "sampled"))
    dt = positive(dt, "dt")
    t_max = positive(t_max, "t_max")
    prerotate, dense = flag(prerotate, "prerotate"), flag(dense, "dense")
    if isinstance(tuned, str):
        objective = choice(tuned, "tuned", OBJECTIVES)
    else:
        objective = "time" if flag(tuned, "tuned") else None
    tuned = objective is not None
    max_phases = positive_int(max_phases, "max_phases")
    plan = {"direction": plan_sign(direction, "direction"), "d2_point": plan_sign(d2_point, "d2_point")}
    if tuned:
        K = SwitchedFeedback.tuned(xs, method=method, dt=dt, t_max=t_max, objective=objective)
        a, gi = K.alpha, K.gamma_index
    else:
        K = SwitchedFeedback.for_initial_state(xs, a, (0.0, math.pi)[gi], prerotate=prerotate, **plan)
    if theta is not None and not tuned:
        K = SwitchedFeedback(a, (0.0, math.pi)[gi], real(theta, "theta"), tol=K.tol, scale=K.scale, **plan)
    if method == "hybrid":
        rec, reached, t_final, x_final = _hybrid(K, xs, dt, t_max, dense, max_phases)
    else:
        from crosschain._sampled import sampled_run

        rec, reached, t_final, x_final = sampled_run(K, xs, dt, t_max, _Recorder(), dense)
    return rec.result(reached, t_final, x_final, method=method, alpha=a,
                      gamma=(0.0, math.pi)[gi], theta=K.theta, direction=K.direction, d2_point=K.d2_point,
                      x0=xs.copy())


__all__ = ["Trajectory", "event_name", "homogeneous_size", "simulate"]
