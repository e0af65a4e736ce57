"""A plan that lands: a seed plan re-aimed and shortened on the true system, verified by its exact replay.

The normal form's shortest plan steers the nilpotent approximation exactly; on the true system it
ends off the target by the approximation error (of higher homogeneous order). Instead of a further
iteration from there (a further plan, a further length), the same plan is re-aimed: its N sides are
the unknowns of the shortest-plan problem on the true system's own motion,

    min 1/2 |d|^2   s.t.   the error of the end state = 0,

solved by the SQP of crosschain.systems._sqp from the seed (a few Newton steps: the seed is a
shortest plan of a close system). The result is a local shortest plan of N pieces of the true
system; it is accepted only when the system's own ``rollout`` of it ends within tol of the target.

The rolling sphere's motion under a constant input is exact (a translation and a rotation about a
horizontal axis), so its end map is exact too: the error state (x - x_t, y - y_t) / rho and
e = q * conj(q_t) obeys the same equations as the state (R -> R R_t^T commutes with
R_dot = [omega]x R), and the end error is ((x - x_t, y - y_t) / rho, the vector part of e), zero
exactly when the ball is on the target (e = +-1 are the same rotation).
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from crosschain._model.rotation import quat_conj, quat_mul
from crosschain.systems._normal_form import PIECES, plan_of
from crosschain.systems._sphere import RollingSphere
from crosschain.systems._sqp import EndMap, Shot, min_energy

SMALL_TURN = 1e-12  # |d|^2 below this: the rotation's half-angle terms by their Taylor series (no 0/0)
LAND_TOL = 1e-13  # the SQP's tolerance on the end error (in radii and radians, as the replay sees it)
STATIONARITY = 1e-5  # the length is then within ~1e-10 / kappa (relative) of the local minimum's
MAX_ITER = 60
LONGER_MAX = 1.25  # a landed plan longer than this times its seed is refused (a stalled SQP far from the seed)


def roll(q, a, b):
    """The sphere's state (error state, radius 1) after rolling by the displacement (a, b): SX, exact.

    A translation by (a, b) and the rotation by |(a, b)| about the horizontal axis (-b, a, 0) / |(a, b)|,
    left-multiplied: (cos(|d|/2), sin(|d|/2) (-b, a, 0) / |d|) * q (RollingSphere.flow at u h = (a, b)).
    """
    s = a * a + b * b
    big = s > SMALL_TURN
    r = ca.sqrt(ca.if_else(big, s, 1.0))
    c = ca.if_else(big, ca.cos(r / 2), 1 - s / 8)
    k = ca.if_else(big, ca.sin(r / 2) / r, 0.5 - s / 48)  # sin(|d|/2) / |d|
    rw, rx, ry = c, -b * k, a * k
    w, x, y, z = q[2], q[3], q[4], q[5]
    return ca.vertcat(q[0] + a, q[1] + b, rw * w - rx * x - ry * y, rw * x + rx * w + ry * z,
                      rw * y - rx * z + ry * w, rw * z + rx * y - ry * x)


@lru_cache(maxsize=8)
def sphere_end_map(pieces: int) -> EndMap:
    """The end error of the sphere (radius 1) after ``pieces`` rolls, from the error state e0 (6,)."""
    e0 = ca.SX.sym("e0", 6)
    d = ca.SX.sym("d", 2 * pieces)
    q = e0
    for k in range(pieces):
        q = roll(q, d[2 * k], d[2 * k + 1])
    return EndMap(e0, d, ca.vertcat(q[0], q[1], q[3], q[4], q[5]))


def error_state(system: RollingSphere, q, q_target) -> np.ndarray:
    """((x - x_t) / rho, (y - y_t) / rho, q * conj(q_t)): the start of the sphere's end map."""
    q, qt = np.asarray(q, dtype=float), np.asarray(q_target, dtype=float)
    return np.concatenate([(q[:2] - qt[:2]) / system.radius, quat_mul(q[2:], quat_conj(qt[2:]))])


def sides(holds, inputs, pieces: int) -> np.ndarray:
    """The plan's displacements h_k u_k as ``pieces`` sides (2 pieces,).

    A plan of at most ``pieces`` pieces is split exactly: each piece into a whole number of equal
    parts, in proportion to its length (largest remainders), so that the seed's motion is unchanged.
    A longer plan is resampled at equal arc length (chords: a seed, no longer exact).
    """
    disp = np.asarray(holds, dtype=float)[:, None] * np.asarray(inputs, dtype=float)
    length = np.hypot(disp[:, 0], disp[:, 1])
    if len(disp) > pieces:
        pts = np.vstack([np.zeros((1, 2)), np.cumsum(disp, axis=0)])
        s = np.concatenate([[0.0], np.cumsum(length)])
        g = np.linspace(0.0, s[-1], pieces + 1)
        verts = np.column_stack([np.interp(g, s, pts[:, 0]), np.interp(g, s, pts[:, 1])])
        return np.diff(verts, axis=0).ravel()
    share = length / length.sum() * pieces
    parts = np.maximum(np.floor(share).astype(int), 1)
    while parts.sum() < pieces:  # largest remainders first
        parts[np.argmax(share - parts)] += 1
    while parts.sum() > pieces:
        parts[np.argmax(np.where(parts > 1, parts - share, -np.inf))] -= 1
    return np.repeat(disp / parts[:, None], parts, axis=0).ravel()


def land_plan(system: RollingSphere, q0, q_target, holds, inputs, *, tol: float,
              pieces: int = PIECES) -> tuple[np.ndarray, np.ndarray, np.ndarray, Shot] | None:
    """The seed plan (holds, inputs) re-aimed and shortened on the system; None when it does not land.

    Parameters
    ----------
    system : RollingSphere
    q0, q_target : numpy.ndarray, shape (6,)
        Validated states.
    holds, inputs : numpy.ndarray, shapes (n,), (n, 2)
        The seed (length units for the inputs' displacement h u).
    tol : float
        The plan is accepted only when the system's rollout of it ends with position error
        <= tol rho and angle <= tol, and when it is at most LONGER_MAX times as long as the seed.
    pieces : int
        Pieces of the landed plan.

    Returns
    -------
    (holds, inputs, states, shot) or None
        Unit-speed inputs, the rollout at the plan's grid, and the SQP's outcome.
    """
    rho = system.radius
    d0 = sides(holds, inputs, pieces) / rho
    if not np.all(np.isfinite(d0)) or not d0.any():
        return None
    shot = min_energy(sphere_end_map(pieces), error_state(system, q0, q_target), d0, tol=LAND_TOL,
                      max_iter=MAX_ITER, stationarity=STATIONARITY)
    if not shot.landed or shot.length > LONGER_MAX * float(np.sum(np.hypot(d0[0::2], d0[1::2]))):
        return None
    h, u = plan_of(shot.d, rho)
    states = system.rollout(q0, np.concatenate([[0.0], np.cumsum(h)]), u)
    pos, ang = system.errors(states[-1], q_target)
    if not (pos <= tol and ang <= tol and math.isfinite(pos)):
        return None
    return h, u, states, shot


__all__ = ["error_state", "land_plan", "roll", "sides", "sphere_end_map"]
