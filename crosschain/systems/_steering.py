"""Steer the rolling sphere through the normal form (1): iterative steering after Lafferriere & Sussmann.

One local iteration: the error state (relative to the target) in the chart of SO(3) at the target,
mapped by the derived polynomial map (derive/sphere.py, generated crosschain_sphere_to_x) into the
coordinates of (1), where the sphere's nilpotent approximation *is* (1); the switched law steers
(1) to its origin (crosschain.simulate, hybrid, on the dilated state of homogeneous size 1); its
inputs, made piecewise constant on a grid, are applied to the true sphere, whose constant-input
motion is exact. The approximation error has homogeneous order >= 0, so the new error is of
higher order than the old one (the homogeneous size contracts superlinearly near the target).

Far from the target (the chart's Gibbs vector large, or the homogeneous size of the error above
the local radius) a global phase of straight rolls comes first: three rolls about horizontal axes
cancel the orientation error (an X-Y-X or Y-X-Y Euler decomposition: rolling along -y turns the
ball about x, along +x about y), preceded by one straight roll found by Newton so that they end on
the target point, or, when that is longer or fails, followed by an even number of full turns (a
straight roll of 2 pi rho is the identity rotation) that carry the ball to the target point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.validate import positive, positive_int
from crosschain._generated.numpy_kernels import crosschain_sphere_error_chart, crosschain_sphere_to_x
from crosschain._law.feedback import homogeneous_size
from crosschain._model.rotation import quat_conj, quat_mul, quat_to_matrix
from crosschain.systems._normal_form import normal_form_inputs
from crosschain.systems._sphere import RollingSphere

LOCAL_SIZE = 1.5  # homogeneous size of the error in (1) up to which the local iteration goes first
GIBBS_MAX = 2.0  # |g| <= 2: rotation error below 2 atan(2) = 127 deg, where the chart is tame
DIRECT_RESIDUAL = 0.25  # contact-point residual (/ rho) after the Euler rolls left to the local iteration
DT_RANGE = (1e-5, 0.1)  # finer: millions of segments; coarser: the travel average spans a quarter loop
TOL_RANGE = (1e-14, 0.1)  # below: rounding of the exact flow; above: not steering


@dataclass
class SteerResult:
    """A plan that steers the sphere: inputs held constant on a grid, and what they do.

    Attributes
    ----------
    t : numpy.ndarray, shape (n + 1,)
        Grid; u[k] is held on [t[k], t[k+1]).
    u : numpy.ndarray, shape (n, 2)
        Velocity of the contact point.
    q : numpy.ndarray, shape (n + 1, 6)
        States of the exact model at the grid.
    errors : numpy.ndarray, shape (m + 1, 2)
        (position error / rho, rotation angle of R R_target^T) before the first and after each
        of the m iterations.
    sizes : numpy.ndarray, shape (m + 1,)
        Homogeneous size of the error in the coordinates of (1) (nan outside the chart).
    phases : list of str
        "global" or "local", one per iteration.
    reached : bool
        position error <= tol * rho and angle <= tol at the end.
    position_error, angle_error : float
        Final errors (position in length units, angle in radians).
    q0, q_target : numpy.ndarray, shape (6,)
    radius, tol, dt : float
    iteration_index : numpy.ndarray of int, shape (n,)
        The iteration (index into ``phases``) each segment belongs to.
    """

    t: np.ndarray
    u: np.ndarray
    q: np.ndarray
    errors: np.ndarray
    sizes: np.ndarray
    phases: list[str]
    reached: bool
    position_error: float
    angle_error: float
    q0: np.ndarray
    q_target: np.ndarray
    radius: float
    tol: float
    dt: float
    iteration_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def iterations(self) -> int:
        """Number of local (Lafferriere-Sussmann) iterations."""
        return sum(p == "local" for p in self.phases)

    @property
    def time(self) -> float:
        """Duration of the plan."""
        return float(self.t[-1] - self.t[0])

    @property
    def rolled_distance(self) -> float:
        """Length of the contact path, sum |u[k]| (t[k+1] - t[k])."""
        return float(np.sum(np.hypot(self.u[:, 0], self.u[:, 1]) * np.diff(self.t)))

    @property
    def contraction(self) -> np.ndarray:
        """Ratio of consecutive homogeneous sizes over the local iterations."""
        s = self.sizes
        idx = [k for k, p in enumerate(self.phases) if p == "local" and np.isfinite(s[k]) and s[k] > 0]
        return np.array([s[k + 1] / s[k] for k in idx])

    def states_at(self, times) -> np.ndarray:
        """States of the exact model at ``times`` (the constant-input flow from the last grid point)."""
        times = np.asarray(times, dtype=float)
        if not len(self.u):
            return np.broadcast_to(self.q[0], (times.size, self.q.shape[1])).copy()
        ball = RollingSphere(radius=self.radius)
        idx = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.u) - 1)
        return np.array([ball.flow(self.q[i], self.u[i], s - self.t[i]) for i, s in zip(idx, times, strict=True)])

    def plot(self, **kwargs):
        """Contact path, inputs and the error against iteration (drawn by crosschain._plotting, lazily)."""
        from crosschain._plotting.sphere import plot_steer

        return plot_steer(self, **kwargs)


def normal_form_state(ball: RollingSphere, q, q_target) -> np.ndarray | None:
    """The error of q relative to q_target in the coordinates of (1), None outside the chart."""
    s = crosschain_sphere_error_chart(q, q_target, ball.radius)
    if not np.all(np.isfinite(s)) or np.linalg.norm(s[2:]) > GIBBS_MAX:
        return None
    return crosschain_sphere_to_x(s)


def _axis_roll(axis: str, angle: float, rho: float) -> tuple[float, np.ndarray]:
    """(duration, input) of the straight roll at unit speed that turns the ball by angle about x or y."""
    sign = 1.0 if angle >= 0 else -1.0
    u = np.array([0.0, -sign]) if axis == "x" else np.array([sign, 0.0])
    return rho * abs(angle), u


def _euler(M: np.ndarray, first: str) -> tuple[float, float, float]:
    """(a, b, c) with M = R_p(a) R_s(b) R_p(c), p = first axis, s the other horizontal one."""
    if first == "x":  # M = Rx(a) Ry(b) Rx(c)
        cb, sb_sc, sb_cc, sa_sb, ca_sb = M[0, 0], M[0, 1], M[0, 2], M[1, 0], -M[2, 0]
    else:  # M = Ry(a) Rx(b) Ry(c): the same with the axes x, y exchanged and z reversed
        cb, sb_sc, sb_cc, sa_sb, ca_sb = M[1, 1], M[1, 0], -M[1, 2], M[0, 1], M[2, 1]
    b = math.acos(max(-1.0, min(1.0, cb)))
    if math.sin(b) < 1e-9:  # gimbal: the two outer rolls are about the same axis
        c = 0.0
        R = M @ _rot(("y" if first == "x" else "x"), b).T
        a = math.atan2(R[2, 1], R[1, 1]) if first == "x" else math.atan2(R[0, 2], R[0, 0])
        return a, b, c
    return math.atan2(sa_sb, ca_sb), b, math.atan2(sb_sc, sb_cc)


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _euler_rolls(q, q_target, rho: float) -> tuple[list, np.ndarray]:
    """Three straight rolls cancelling the orientation error of q; (rolls, end contact point).

    Of the two Euler decompositions (X-Y-X, Y-X-Y) the one ending nearer the target is taken.
    """
    E = quat_to_matrix(quat_mul(np.asarray(q)[2:], quat_conj(np.asarray(q_target)[2:])))
    best = None
    for first in ("x", "y"):
        other = "y" if first == "x" else "x"
        a, b, c = _euler(E.T, first)  # rolls R3 R2 R1 E = I, so R3 R2 R1 = E^T
        rolls = [_axis_roll(first, c, rho), _axis_roll(other, b, rho), _axis_roll(first, a, rho)]
        end = np.asarray(q, dtype=float)[:2] + sum(h * u for h, u in rolls)
        residual = float(np.linalg.norm(np.asarray(q_target)[:2] - end))
        if best is None or residual < best[0]:
            best = (residual, rolls, end)
    return best[1], best[2]


def _lead_roll(ball: RollingSphere, q, q_target) -> np.ndarray | None:
    """A first straight roll v after which the Euler rolls end on the target contact point (Newton).

    Solves v + D(q after v) = p_target - p, D the Euler rolls' displacement; None when Newton does
    not converge from the two starts tried.
    """
    rho = ball.radius
    target = np.asarray(q_target, dtype=float)[:2]

    def residual(v):
        speed = float(np.linalg.norm(v))
        moved = ball.flow(q, v / speed, speed) if speed > 0 else np.asarray(q, dtype=float)
        return _euler_rolls(moved, q_target, rho)[1] - target

    starts = [target - _euler_rolls(q, q_target, rho)[1], target - np.asarray(q, dtype=float)[:2]]
    for v in starts:
        v = v + np.array([1e-3, -2e-3]) * rho  # away from the singular v = 0
        for _ in range(30):
            r = residual(v)
            if np.linalg.norm(r) <= 1e-13 * rho * (1 + np.linalg.norm(v) / rho):
                return v
            step = 1e-7 * rho
            J = np.column_stack([(residual(v + step * e) - r) / step for e in np.eye(2)])
            try:
                dv = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(dv)):
                break
            v = v + dv * min(1.0, 2.0 * rho / max(np.linalg.norm(dv), 1e-300))  # trust region 2 rho
    return None


def global_phase(ball: RollingSphere, q, q_target) -> tuple[np.ndarray, np.ndarray]:
    """Holds and inputs of straight rolls: orientation exactly, and the contact point.

    Two plans, the shorter is taken: (a) a first straight roll, found by Newton, after which the
    three Euler rolls end on the target point; (b) the Euler rolls from q and then, when the contact
    point is still more than DIRECT_RESIDUAL * rho away, an even number of full turns (each a
    straight roll of 2 pi rho: the identity rotation) carrying it there.
    """
    rho = ball.radius
    q = np.asarray(q, dtype=float)
    rolls, end = _euler_rolls(q, q_target, rho)
    d = np.asarray(q_target, dtype=float)[:2] - end
    residual = float(np.linalg.norm(d))
    if residual > DIRECT_RESIDUAL * rho:
        n_pairs = max(1, math.ceil(residual / (4 * math.pi * rho)))
        half_angle = math.acos(min(1.0, residual / (4 * math.pi * rho * n_pairs)))
        base = math.atan2(d[1], d[0])
        for sign in (1.0, -1.0):
            direction = np.array([math.cos(base + sign * half_angle), math.sin(base + sign * half_angle)])
            rolls += [(2 * math.pi * rho, direction)] * n_pairs
    v = _lead_roll(ball, q, q_target)
    if v is not None:
        speed = float(np.linalg.norm(v))
        lead = [(speed, v / speed), *_euler_rolls(ball.flow(q, v / speed, speed), q_target, rho)[0]]
        if sum(h for h, _ in lead) < sum(h for h, _ in rolls):
            rolls = lead
    holds = np.array([h for h, _ in rolls])
    inputs = np.array([u for _, u in rolls])
    keep = holds > 0
    return holds[keep], inputs[keep]


def steer(system: RollingSphere, q0, q_target, *, dt: float = 1e-2, tol: float = 1e-8,
          max_iterations: int = 40) -> SteerResult:
    """Steer the rolling sphere from q0 to q_target (iterative steering through (1)).

    Parameters
    ----------
    system : RollingSphere
    q0, q_target : array_like, shape (6,)
        (x, y, qw, qx, qy, qz); the quaternions of unit norm (within 1e-3).
    dt : float
        Output grid of the switched law on the dilated error (homogeneous size 1): the travel
        inputs are averaged over holds of at most dt times the size of the error; in [1e-5, 0.1].
    tol : float
        Reached when the position error <= tol * rho and the angle of R R_target^T <= tol;
        in [1e-14, 0.1].
    max_iterations : int
        Bound on the number of iterations (global + local).

    Returns
    -------
    SteerResult

    Raises
    ------
    ValueError
        On a system that is not a RollingSphere, bad states (shape, non-finite, non-unit
        quaternion), dt or tol outside their ranges.
    """
    if not isinstance(system, RollingSphere):
        raise ValueError(f"system: expected a crosschain.systems.RollingSphere, got {type(system).__name__}")
    q0 = system.state(q0, "q0")
    qt = system.state(q_target, "q_target")
    dt = positive(dt, "dt")
    if not DT_RANGE[0] <= dt <= DT_RANGE[1]:
        raise ValueError(f"dt: must be in [{DT_RANGE[0]:g}, {DT_RANGE[1]:g}] (hold on the unit-size error), got {dt:g}")
    tol = positive(tol, "tol")
    if not TOL_RANGE[0] <= tol <= TOL_RANGE[1]:
        raise ValueError(f"tol: must be in [{TOL_RANGE[0]:g}, {TOL_RANGE[1]:g}], got {tol:g}")
    max_iterations = positive_int(max_iterations, "max_iterations")
    rho = system.radius

    holds: list[np.ndarray] = []
    inputs: list[np.ndarray] = []
    states = [q0[None, :]]
    q = q0
    errors = [system.errors(q, qt)]
    sizes = []
    phases: list[str] = []
    global_done = False

    def size_of(state) -> float:
        xi = normal_form_state(system, state, qt)
        return math.nan if xi is None else homogeneous_size(xi)

    sizes.append(size_of(q))
    for _ in range(max_iterations):
        pos, ang = errors[-1]
        if pos <= tol and ang <= tol:
            break
        size = sizes[-1]
        plan = None
        if math.isfinite(size) and (size <= LOCAL_SIZE or global_done):
            xi = normal_form_state(system, q, qt)
            try:
                h, v = normal_form_inputs(xi, dt)
            except RuntimeError:  # the law did not reach the origin of (1): try the global phase instead
                h = None
            if h is not None:
                t_grid = np.concatenate([[0.0], np.cumsum(h)])
                cand = system.rollout(q, t_grid, rho * v)
                new_size = size_of(cand[-1])
                if global_done or (math.isfinite(new_size) and new_size < size):
                    plan = (h, rho * v, cand, "local")
        if plan is None:
            if global_done:
                break
            h, u = global_phase(system, q, qt)
            t_grid = np.concatenate([[0.0], np.cumsum(h)])
            plan = (h, u, system.rollout(q, t_grid, u), "global")
            global_done = True
        h, u, cand, phase = plan
        holds.append(h)
        inputs.append(u)
        states.append(cand[1:])
        q = cand[-1]
        phases.append(phase)
        errors.append(system.errors(q, qt))
        sizes.append(size_of(q))

    h_all = np.concatenate(holds) if holds else np.zeros(0)
    u_all = np.concatenate(inputs) if inputs else np.zeros((0, 2))
    t = np.concatenate([[0.0], np.cumsum(h_all)])
    pos, ang = errors[-1]
    return SteerResult(t=t, u=u_all, q=np.concatenate(states), errors=np.array(errors), sizes=np.array(sizes),
                       phases=phases, reached=bool(pos <= tol and ang <= tol), position_error=pos * rho,
                       angle_error=ang, q0=q0, q_target=qt, radius=rho, tol=tol, dt=dt,
                       iteration_index=np.repeat(np.arange(len(holds)), [len(x) for x in holds]))


__all__ = ["SteerResult", "global_phase", "normal_form_state", "steer"]
