"""Minimum-time steering of (1) to the origin under box bounds on the inputs: the physical limit.

The switched feedback reaches the origin in finite time, but not in the least time the
actuators allow. This module computes that least time numerically, so that a switched
trajectory can be judged against it: given bounds ``|u1| <= u1_max``, ``|u2| <= u2_max``
(in the pre-rotated frame of (36)-(39), where the law acts), it solves

    min T  s.t.  x_dot = h1(x) u1 + h2(x) u2,  x(0) = Rot_theta^-1 x0,  x(T) = 0,
                 |u1(t)| <= u1_max,  |u2(t)| <= u2_max,

by direct multiple shooting (CasADi Opti + IPOPT): N intervals of length T/N, a constant
input on each, one RK4 step per interval and continuity constraints between them. For a
constant input the flow of (1) is affine in t (``x(t) = x0 + t f(x0, u)``, see
crosschain._model.flow.flow_constant_input), so the RK4 step is *exact*: the only
discretisation error is the restriction to N piecewise-constant inputs, which can only
make T larger. The NLP is non-convex, so it is solved from several initial guesses (the
switched law's own trajectory resampled on the grid, straight-line and time-scaled
variants) and the best feasible solution is returned.

Because (1) is invariant under the rotation (35)-(39), the problem in x_bar = Rot^-1 x has
the same dynamics; only the input box is tied to the frame. ``min_time_norm`` bounds the
input norm ||u|| <= u_max instead, which no rotation changes: the frame-free limit against
which switched laws with different pre-rotations and loop sizes can be compared.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from crosschain._backends.casadi import load_function
from crosschain._core.validate import homogeneous_size, one_state, positive, real
from crosschain._model.flow import flow_constant_input
from crosschain._model.transform import rotate
from crosschain._sim.simulate import simulate

# a solution counts as feasible when the continuity defects, the end point and the
# bound violations are below this (the state has size O(1) after the scaling below)
FEASIBILITY_TOL = 1e-6


@dataclass
class OptimalResult:
    """Best minimum-time solution found.

    Attributes
    ----------
    T : float
        Final time (nan when no guess converged to a feasible point).
    t : numpy.ndarray, shape (N + 1,)
        Grid times k T / N.
    x : numpy.ndarray, shape (N + 1, 5)
        States at the grid times, in the pre-rotated frame x_bar (where the bounds apply).
    u : numpy.ndarray, shape (N, 2)
        Input held on each interval, pre-rotated frame (u_bar).
    success : bool
        True when a feasible, converged solution was found.
    theta : float
        Pre-rotation angle: x_bar = Rot_theta^-1 x, u = Rot_theta u_bar.
    u_max : tuple of float
        The bounds (u1_max, u2_max) on u_bar.
    defect : float
        Largest continuity / end-point / bound violation of the returned solution.
    end_error : float
        ||x(T)|| when the returned inputs are applied exactly (crosschain._model.flow).
    guess : str
        Name of the initial guess the returned solution came from.
    n_guesses : int
        Number of guesses tried.
    n_feasible : int
        Number of guesses that converged to a feasible point.
    status : str
        IPOPT return status of the returned solution.
    all_T : dict
        Final time reached from each guess (nan where it failed).
    """

    T: float
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    success: bool
    theta: float = 0.0
    u_max: tuple[float, float] = (1.0, 1.0)
    defect: float = math.inf
    end_error: float = math.inf
    guess: str = ""
    n_guesses: int = 0
    n_feasible: int = 0
    status: str = ""
    all_T: dict = field(default_factory=dict)

    def in_original_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """States and inputs of the original problem: x = Rot_theta x_bar, u = Rot_theta u_bar."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        rot = np.array([[c, -s], [s, c]])
        return rotate(self.x, -self.theta), self.u @ rot.T


def _rk4_step(f: ca.Function, x, u, h):
    k1 = f(x, u)
    k2 = f(x + 0.5 * h * k1, u)
    k3 = f(x + 0.5 * h * k2, u)
    k4 = f(x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)


def _field_fn() -> ca.Function:
    """The right-hand side of (1), x_dot = h1(x) u1 + h2(x) u2, as generated (crosschain_f)."""
    return load_function("crosschain_f")


@lru_cache(maxsize=8)
def _problem(N: int, max_iter: int, euclidean: bool = False):
    """An Opti problem for N intervals, parametrised by the scaled x0 and the bounds.

    The state is scaled by the dilation of (1): x = D(s) x_s with D(s) = diag(s, s, s^2,
    s^3, s^3) and time by s as well (a trajectory of size s takes time ~ s at unit inputs),
    so the NLP always sees states and times of order one. ``euclidean`` replaces the box
    |u_i| <= u_max_i by the disc u1^2 + u2^2 <= u_max_1^2.
    """
    opti = ca.Opti()
    X = opti.variable(5, N + 1)
    U = opti.variable(2, N)
    T = opti.variable()
    p_x0 = opti.parameter(5)
    p_um = opti.parameter(2)
    f = _field_fn()
    h = T / N
    opti.minimize(T)
    opti.subject_to(X[:, 0] == p_x0)
    for k in range(N):
        opti.subject_to(X[:, k + 1] == _rk4_step(f, X[:, k], U[:, k], h))
    opti.subject_to(X[:, N] == 0)
    if euclidean:
        opti.subject_to(U[0, :] ** 2 + U[1, :] ** 2 <= p_um[0] ** 2)
    else:
        opti.subject_to(opti.bounded(-p_um[0], U[0, :], p_um[0]))
        opti.subject_to(opti.bounded(-p_um[1], U[1, :], p_um[1]))
    opti.subject_to(opti.bounded(1e-6, T, 1e3))
    opti.solver("ipopt", {"print_time": False, "error_on_fail": False, "expand": True},
                {"print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": 1e-10,
                 "acceptable_tol": 1e-7, "mu_strategy": "adaptive",
                 "bound_relax_factor": 0.0})
    return opti, X, U, T, p_x0, p_um


def _scale(x_bar: np.ndarray) -> float:
    return homogeneous_size(x_bar) or 1.0  # the dilation's size; 1 at the origin


def _dil(s: float) -> np.ndarray:
    return np.array([s, s, s * s, s**3, s**3])


def _resample(traj, theta: float, N: int) -> tuple[float, np.ndarray, np.ndarray]:
    """A Trajectory (crosschain.simulate) on the grid: (T, x_bar (N+1, 5), u_bar (N, 2))."""
    T = float(traj.t_final)
    keep = traj.t <= T
    t, x, u = traj.t[keep], traj.x[keep], traj.u[keep]
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    xb, ub = rotate(x, theta), u @ rot
    grid = np.linspace(0.0, T, N + 1)
    xg = np.stack([np.interp(grid, t, xb[:, j]) for j in range(5)], axis=1)
    xg[-1] = 0.0
    # input held on [t_k, t_k+1): the time average of the (sampled, piecewise) input
    ug = np.empty((N, 2))
    tt = np.append(t, T)
    for k in range(N):
        a, b = grid[k], grid[k + 1]
        lo = np.clip(tt[:-1], a, b)
        hi = np.clip(tt[1:], a, b)
        w = hi - lo
        ug[k] = (w @ ub) / (b - a) if b > a else ub[0]
    return T, xg, ug


def _straight(x_bar0: np.ndarray, T: float, N: int) -> tuple[float, np.ndarray, np.ndarray]:
    grid = np.linspace(0.0, 1.0, N + 1)[:, None]
    xg = (1.0 - grid) * x_bar0[None, :]
    ug = np.broadcast_to(-x_bar0[:2] / T, (N, 2)).copy()
    return T, xg, ug


def _as_guess(g, theta: float, N: int, name: str) -> tuple[str, tuple[float, np.ndarray, np.ndarray]]:
    if hasattr(g, "t_final") and hasattr(g, "u"):
        if not (g.reached and math.isfinite(g.t_final) and g.t_final > 0):
            raise ValueError(f"guesses: {name} is a trajectory that does not reach the origin")
        return name, _resample(g, theta, N)
    try:
        T, x, u = g
        T = positive(T, f"guesses[{name}].T")
        x = np.asarray(x, dtype=float).reshape(N + 1, 5)
        u = np.asarray(u, dtype=float).reshape(N, 2)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"guesses: {name} must be a Trajectory or (T, x (N+1, 5), u (N, 2)) ({exc})") from None
    return name, (T, x, u)


def _exact_end(x_bar0: np.ndarray, u: np.ndarray, T: float) -> np.ndarray:
    """Apply the piecewise-constant inputs exactly (flow of (1) for constant u)."""
    h = T / u.shape[0]
    x = x_bar0.copy()
    for k in range(u.shape[0]):
        x = flow_constant_input(x, u[k], h)
    return x


def min_time(x0, u1_max: float, u2_max: float, *, theta: float = 0.0, N: int = 60,
             guesses: Sequence | None = None, max_iter: int = 1500) -> OptimalResult:
    """Minimum-time steering of (1) from x0 to the origin under |u_bar1| <= u1_max, |u_bar2| <= u2_max.

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state of (1), original frame.
    u1_max, u2_max : float
        Bounds (> 0) on the inputs in the pre-rotated frame u_bar = Rot_theta^-1 u.
    theta : float
        Pre-rotation angle of (34)-(39); x_bar0 = crosschain.rotate(x0, theta). The bounds
        of a switched trajectory are those of its own frame (Trajectory.theta).
    N : int
        Number of shooting intervals (piecewise-constant inputs), >= 2.
    guesses : sequence, optional
        Extra initial guesses, each a crosschain.Trajectory (resampled on the grid, with its
        t_final as T) or a tuple (T, x_bar (N+1, 5), u_bar (N, 2)). Without any, the
        switched law's own trajectory (crosschain.simulate(x0, theta=theta)) is used. Each
        trajectory guess is also tried with its time scaled by 0.75 and 0.5 (inputs scaled
        up and clipped), and a straight line x0 -> 0 is tried at the same times.
    max_iter : int
        IPOPT iteration limit per guess.

    Returns
    -------
    OptimalResult
        The feasible solution with the least T over all guesses (``success`` False and
        T = nan when none converged). ``x`` and ``u`` are in the pre-rotated frame.
    """
    xs = one_state(x0)
    um = (positive(u1_max, "u1_max"), positive(u2_max, "u2_max"))
    th = real(theta, "theta")
    N = _intervals(N)
    if guesses is None:
        guesses = _own_trajectory(xs, th)
    base = [_as_guess(g, th, N, f"guess{i}") for i, g in enumerate(guesses)]
    return _solve(rotate(xs, th), um, False, th, N, base, int(max_iter))


def min_time_norm(x0, u_max: float = 1.0, N: int = 60, guesses: Sequence | None = None, *,
                  max_iter: int = 1500) -> OptimalResult:
    """Minimum-time steering of (1) from x0 to the origin under ||u|| = sqrt(u1^2 + u2^2) <= u_max.

    The Euclidean bound is invariant under the rotation (35)-(39), like (1) itself, so the
    problem has no frame: every pre-rotation angle of the switched law faces the same
    limit. And since (1) is driftless, a trajectory whose peak input norm is m can be run
    at the bound u_max in time T m / u_max (same path, time rescaled), so
    ``T_switched * max ||u|| / min_time_norm(x0, 1).T`` compares switched laws with
    different loop sizes, alphas and thetas at equal actuator authority.

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state of (1).
    u_max : float
        Bound (> 0) on the input norm.
    N : int
        Number of shooting intervals (piecewise-constant inputs), >= 2.
    guesses : sequence, optional
        Extra initial guesses, as for ``min_time`` (trajectories are first rescaled in time
        to peak norm u_max). Without any, the switched law's own trajectory is used.
    max_iter : int
        IPOPT iteration limit per guess.

    Returns
    -------
    OptimalResult
        As ``min_time``, with theta = 0 (x, u in the original frame) and u_max = (u_max, u_max).
    """
    xs = one_state(x0)
    um = positive(u_max, "u_max")
    N = _intervals(N)
    if guesses is None:
        guesses = _own_trajectory(xs, 0.0)
    base = []
    for i, g in enumerate(guesses):
        name, (T, x, u) = _as_guess(g, 0.0, N, f"guess{i}")
        peak = float(np.max(np.hypot(u[:, 0], u[:, 1]))) if u.size else 0.0
        k = peak / um if peak > 0 else 1.0  # run the guess at the bound: same path, time x k
        base.append((name, (T * k, x, u / k)))
    return _solve(xs, (um, um), True, 0.0, N, base, int(max_iter))


def _intervals(N) -> int:
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 2:
        raise ValueError(f"N: must be an integer >= 2, got {N!r}")
    return int(N)


def _own_trajectory(xs: np.ndarray, theta: float) -> list:
    if not np.any(xs):  # at the origin already: nothing to guess
        return []
    tr = simulate(xs, theta=theta, dense=True)
    return [tr] if tr.reached else []


def _clip(u: np.ndarray, um: tuple[float, float], euclidean: bool) -> np.ndarray:
    if not euclidean:
        return np.clip(u, -np.array(um), np.array(um))
    n = np.hypot(u[:, 0], u[:, 1])
    return u * np.minimum(1.0, um[0] / np.maximum(n, 1e-300))[:, None]


def _violation(u: np.ndarray, um: tuple[float, float], euclidean: bool) -> float:
    excess = np.hypot(u[:, 0], u[:, 1]) - um[0] if euclidean else np.abs(u) - np.array(um)
    return float(max(np.max(excess), 0.0))


def _solve(x_bar0: np.ndarray, um: tuple[float, float], euclidean: bool, th: float, N: int,
           base: list, max_iter: int) -> OptimalResult:
    """The best feasible solution over the guesses in ``base`` and their variants."""
    if not np.any(x_bar0):
        return OptimalResult(0.0, np.zeros(N + 1), np.zeros((N + 1, 5)), np.zeros((N, 2)), True, th, um,
                             0.0, 0.0, "origin", 0, 0, "trivial")
    # a lower bound on T: x1_bar, x2_bar move at most at u_max
    if euclidean:
        t_lb = math.hypot(x_bar0[0], x_bar0[1]) / um[0]
    else:
        t_lb = max(abs(x_bar0[0]) / um[0], abs(x_bar0[1]) / um[1])
    s = _scale(x_bar0)
    t_refs = sorted({round(g[1][0], 12) for g in base} or {max(3.0 * s / min(um), 2.0 * t_lb)})
    candidates: list[tuple[str, tuple[float, np.ndarray, np.ndarray]]] = []
    for name, (T, x, u) in base:
        candidates.append((name, (T, x, _clip(u, um, euclidean))))
        for k in (0.75, 0.5):
            if k * T > t_lb:
                candidates.append((f"{name} x{k}", (k * T, x, _clip(u / k, um, euclidean))))
    for T in t_refs:
        candidates.append((f"straight T={T:.3g}", _straight(x_bar0, T, N)))
        if 0.5 * T > t_lb:
            candidates.append((f"straight T={0.5 * T:.3g}", _straight(x_bar0, 0.5 * T, N)))

    opti, X, U, Tv, p_x0, p_um = _problem(N, max_iter, euclidean)
    D = _dil(s)
    ts = s  # time scale: at unit inputs, size s is crossed in time ~ s
    # in scaled variables x = D x_s, t = ts t_s, u = (s / ts) u_s = u_s: (1) is homogeneous
    opti.set_value(p_x0, x_bar0 / D)
    opti.set_value(p_um, np.array(um))
    best: OptimalResult | None = None
    all_T: dict[str, float] = {}
    n_feasible = 0
    for name, (T, x, u) in candidates:
        opti.set_initial(X, (x / D).T)
        opti.set_initial(U, u.T)
        opti.set_initial(Tv, T / ts)
        try:
            sol = opti.solve()
        except RuntimeError:  # IPOPT gave up from this guess (e.g. local infeasibility): try the next
            all_T[name] = math.nan
            continue
        stats = opti.stats()
        status = str(stats.get("return_status", ""))
        Ts = float(sol.value(Tv)) * ts
        xv = np.asarray(sol.value(X)).reshape(5, N + 1).T * D
        uv = np.asarray(sol.value(U)).reshape(2, N).T
        end = _exact_end(x_bar0, uv, Ts)
        defect = max(float(np.max(np.abs(end / D))), _violation(uv, um, euclidean))
        ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and defect <= FEASIBILITY_TOL
        all_T[name] = Ts if ok else math.nan
        if not ok:
            continue
        n_feasible += 1
        if best is None or Ts < best.T:
            best = OptimalResult(Ts, np.linspace(0.0, Ts, N + 1), xv, uv, True, th, um, defect,
                                 float(np.linalg.norm(end)), name, 0, 0, status)
    if best is None:
        return OptimalResult(math.nan, np.full(N + 1, math.nan), np.full((N + 1, 5), math.nan),
                             np.full((N, 2), math.nan), False, th, um, math.inf, math.inf, "", len(candidates),
                             0, "no feasible solution", all_T)
    best.n_guesses, best.n_feasible, best.all_T = len(candidates), n_feasible, all_T
    return best


def switched_bounds(traj) -> tuple[float, float]:
    """max |u_bar1|, max |u_bar2| along a switched trajectory, in its own frame (u_bar = Rot^-1 u).

    Parameters
    ----------
    traj : crosschain.Trajectory
        A (dense) trajectory; the travel phases vary u, so sample them finely.

    Returns
    -------
    tuple of float
    """
    c, s = math.cos(traj.theta), math.sin(traj.theta)
    ub = traj.u_applied @ np.array([[c, -s], [s, c]])
    m = np.max(np.abs(ub), axis=0) if ub.size else np.zeros(2)
    return float(m[0]), float(m[1])


__all__ = ["OptimalResult", "min_time", "min_time_norm", "switched_bounds"]
