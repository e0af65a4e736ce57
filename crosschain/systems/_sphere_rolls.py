"""The rolling sphere's global phase: straight rolls that cancel the orientation error exactly.

Three rolls about horizontal axes cancel the orientation error (an X-Y-X or Y-X-Y Euler
decomposition: rolling along -y turns the ball about x, along +x about y), preceded by one straight
roll found by Newton so that they end on the target point, or, when that is longer or fails,
followed by an even number of full turns (a straight roll of 2 pi rho is the identity rotation)
that carry the ball to the target point. ``land_far`` re-aims and shortens such rolls on the
sphere's exact motion (crosschain.systems._landing) so that they end on the target. A
system-specific shortcut of the steering method (``strategy="system"``); the generic global
strategy is crosschain.systems._waypoints.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._model.rotation import quat_conj, quat_mul, quat_to_matrix
from crosschain.systems._landing import LONGER_MAX_ROLLS, land_plan
from crosschain.systems._sphere import RollingSphere

DIRECT_RESIDUAL = 0.25  # contact-point residual (/ rho) after the Euler rolls left to the local iteration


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


def _split_rolls(ball: RollingSphere, q, q_target, first: str) -> tuple[np.ndarray, np.ndarray]:
    """Half the straight roll to the target point, the Euler rolls about ``first``, the other, ``first``
    that cancel the orientation error, the other half (holds, unit inputs; empty rolls dropped)."""
    other = "y" if first == "x" else "x"
    E = quat_to_matrix(quat_mul(q[2:], quat_conj(np.asarray(q_target)[2:])))
    a, b, c = _euler(E.T, first)
    rolls = [_axis_roll(axis, angle, ball.radius) for axis, angle in ((first, c), (other, b), (first, a))]
    rest = np.asarray(q_target)[:2] - q[:2] - sum(h * u for h, u in rolls)
    half = (0.5 * float(np.linalg.norm(rest)), rest / max(float(np.linalg.norm(rest)), 1e-300))
    rolls = [half, *rolls, half]
    holds = np.array([h for h, _ in rolls])
    keep = holds > 0
    return holds[keep], np.array([u for _, u in rolls])[keep]


def land_far(ball: RollingSphere, q, q_target, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Straight rolls re-aimed and shortened on the sphere (crosschain.systems._landing), with their rollout
    (holds, inputs, states); None when none lands.

    The seed: half the straight roll to the target point, the three rolls that cancel the orientation
    error (Euler X-Y-X or Y-X-Y, the shorter seed first), the other half. It ignores the turn of its
    straight halves; landing fixes it. Measured on seeded far states: split around the Euler rolls it
    lands 8 % shorter than with the straight roll after them (40 states), the shorter seed first 2 %
    shorter and 14 % faster than X-Y-X first (60 states).
    """
    q = np.asarray(q, dtype=float)
    seeds = sorted((_split_rolls(ball, q, q_target, first) for first in ("x", "y")), key=lambda hu: float(hu[0].sum()))
    for holds, inputs in seeds:
        landed = (land_plan(ball, q, q_target, holds, inputs, tol=tol, longer_max=LONGER_MAX_ROLLS)
                  if len(holds) else None)
        if landed is not None:
            return landed.holds, landed.inputs, landed.states
    return None


def sphere_phase(ball: RollingSphere, q, q_target, tol: float) -> tuple[np.ndarray, ...]:
    """The sphere's global phase: the straight rolls landed on the target with their rollout (holds, inputs,
    states), else ``global_phase``'s rolls (holds, inputs)."""
    landed = land_far(ball, q, q_target, tol) if tol > 0 else None
    return landed if landed is not None else global_phase(ball, q, q_target)


__all__ = ["global_phase", "land_far", "sphere_phase"]
