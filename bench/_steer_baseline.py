"""The steering method before the shortest plans (main at fa283b5): the baseline of bench/steer.py.

Each local iteration steers (1) with the switched law (alpha 1, gamma pi; crosschain.simulate,
dense hybrid output) from the dilated error, averages the travel inputs on the grid dt and applies
them to the sphere; far from the target, the global phase of straight rolls (a Newton lead roll and
Euler rolls). Kept verbatim, only SteerResult reduced to (t, u, reached), and the sphere's flow of
that commit too (``OldSphere``: NumPy arrays a segment, ~40 us), so that the bench times and
measures the method it replaces in the same run.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._generated.numpy_kernels import crosschain_sphere_error_chart, crosschain_sphere_to_x
from crosschain._law.feedback import homogeneous_size
from crosschain._model.rotation import quat_conj, quat_mul, quat_to_matrix
from crosschain.systems import RollingSphere
from crosschain.systems._normal_form import law_inputs
from crosschain.systems._system import System

WEIGHTS = np.array([1.0, 1.0, 2.0, 3.0, 3.0])
LOCAL_SIZE = 1.5
GIBBS_MAX = 2.0
DIRECT_RESIDUAL = 0.25


class OldSphere(RollingSphere):
    """RollingSphere with the flow of fa283b5 (NumPy arrays a segment; the plans' rollouts were most of their cost)."""

    def flow(self, q, u, h) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        speed = math.hypot(u[0], u[1])
        out = q.copy()
        out[:2] = q[:2] + h * u
        if speed == 0.0:
            return out
        half = 0.5 * speed * h / self.radius
        axis = np.array([-u[1], u[0], 0.0]) / speed
        rot = np.concatenate([[math.cos(half)], math.sin(half) * axis])
        quat = quat_mul(rot, q[2:])
        out[2:] = quat / np.linalg.norm(quat)
        return out

    _flow = flow  # the System base's rollout calls _flow (crosschain.systems.System)

    # one flow a hold, as at that commit (RollingSphere's own rollout is a prefix product of rotations)
    _rollout = System._rollout


def normal_form_inputs(xi, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The switched law's plan from xi (the plan of fa283b5: crosschain.systems._normal_form.law_inputs)."""
    size = homogeneous_size(xi)
    h, v = law_inputs(xi / size**WEIGHTS, dt)
    return size * h, v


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
          max_iterations: int = 40) -> tuple[np.ndarray, np.ndarray, bool]:
    """The old steer on valid arguments (the bench's states): (t, u, reached), on the old flow."""
    system = OldSphere(radius=system.radius)
    q0 = system.state(q0, "q0")
    qt = system.state(q_target, "q_target")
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
    return t, u_all, bool(pos <= tol and ang <= tol)


