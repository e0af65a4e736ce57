"""Steering the normal form (1) itself: the inputs that take a state of (1) to its origin.

The local step of every steering plan: a system's error, mapped into the coordinates of (1) (its
nilpotent approximation at the target), is steered to the origin of (1), and the same inputs are
applied to the system. Two plans of (1):

- ``objective="length"`` (default): the shortest plan of ``pieces`` constant-input pieces. For a
  constant input the flow of (1) is exact and affine in time (x + h f(x, u): Df f = 0), so a plan is
  a polygon in the (x1, x2) plane whose end state is a polynomial of its sides; the shortest one is
  found by SQP (``crosschain.systems._sqp``) from the switched law's own path (Section III-D),
  resampled at equal arc length. It is a local minimum, about 1 % above the minimum time of
  ``crosschain.optimal.min_time_norm`` (60 intervals) at 16 pieces (docs/performance.md).
- ``objective="law"``: the switched law of Section III-D on the dilated state, its travel inputs
  averaged on the output grid dt (a plan of hundreds of pieces, several times longer).

(1) is homogeneous (x1, x2 of weight 1, x3 of 2, x4, x5 of 3; the fields of degree -1), so both are
computed for the state dilated to homogeneous size 1 and scaled back: the same inputs, times
scaled by the size.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from crosschain._backends.casadi import load_function
from crosschain._core.modes import Mode
from crosschain._core.validate import choice, one_state, positive, positive_int
from crosschain._law.feedback import homogeneous_size
from crosschain.systems._plan_table import WEIGHTS, table
from crosschain.systems._sqp import EndMap, Shot, min_energy

SMOOTH_JUMP = 0.3  # |u[k+1] - u[k]| above this (unit-size loop) is a switch, not a smooth travel input
PIECES = 16  # the shortest plan's pieces: 16 is ~1 % above the 60-interval minimum time, 8 ~5 %, 24 ~0.5 %
PIECES_RANGE = (4, 64)
OBJECTIVES = ("length", "law")
SEED_DT = 2e-2  # output grid of the law's run that seeds the SQP (unit size: ~300 samples)
LAND_TOL = 1e-12  # the SQP's KKT tolerance at unit size; the exact polygon then lands to ~1e-15
TABLE_PIECES = 16  # the pieces of the table's plans (crosschain/systems/_data/shortest16.npy)
TABLE_SEEDS = 3  # warm starts tried from the table (the shortest converged one is kept)
TABLE_MAX_ITER = 30  # a table seed is ~5 iterations from its plan (median): more means another basin


def law_inputs(unit: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Holds and inputs of the switched law (alpha 1, gamma pi) from a state of homogeneous size 1.

    The travel inputs, which vary along a loop, are replaced by their trapezoidal average on the
    output grid dt.
    """
    traj = _law_run(unit, dt)
    keep = traj.t <= traj.t_final
    t, u, mode = traj.t[keep], traj.u[keep], traj.mode[keep]
    h = np.diff(t)
    v = u[:-1].copy()
    travel = (mode[:-1] == Mode.TRAVEL) & (mode[1:] == Mode.TRAVEL)
    smooth = travel & (np.linalg.norm(u[1:] - u[:-1], axis=1) <= SMOOTH_JUMP)
    v[smooth] = 0.5 * (u[:-1][smooth] + u[1:][smooth])
    pos = h > 0
    return h[pos], v[pos]


def _law_run(unit: np.ndarray, dt: float):
    from crosschain._sim.simulate import simulate

    traj = simulate(unit, alpha=1.0, gamma=math.pi, method="hybrid", dt=dt, dense=True)
    if not traj.reached:
        raise RuntimeError(f"the switched law did not reach the origin of (1) from {unit.tolist()}")
    return traj


@lru_cache(maxsize=8)
def polygon_map(pieces: int) -> EndMap:
    """The end state of (1) after ``pieces`` constant-input pieces, as a function of their sides.

    Piece k, the input u held for h with displacement d_k = h u, maps x to x + f(x, d_k)
    (crosschain_f, generated: f is linear in u, and the flow of a constant input is affine in time).
    """
    f = load_function("crosschain_f")
    xi = ca.SX.sym("xi", 5)
    d = ca.SX.sym("d", 2 * pieces)
    x = xi
    for k in range(pieces):
        x = x + f(x, d[2 * k:2 * k + 2])
    return EndMap(xi, d, x)


def resample(points: np.ndarray, pieces: int) -> np.ndarray:
    """Displacements (2 pieces,) of the polygon through ``points`` (m, 2) at equal arc length."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    g = np.linspace(0.0, s[-1], pieces + 1)
    verts = np.column_stack([np.interp(g, s, points[:, 0]), np.interp(g, s, points[:, 1])])
    return np.diff(verts, axis=0).ravel()


def law_seed(unit: np.ndarray, pieces: int) -> np.ndarray:
    """The law's path from a unit-size state, as ``pieces`` sides of equal length ending at the origin."""
    traj = _law_run(unit, SEED_DT)
    keep = traj.t <= traj.t_final
    pts = traj.x[keep, :2]
    pts = np.vstack([pts, np.zeros((1, 2))])  # the law ends on the origin of (1)
    return resample(pts, pieces)


def shortest_unit_plan(unit: np.ndarray, pieces: int = PIECES, *, seeds: int = TABLE_SEEDS) -> Shot:
    """The shortest plan of ``pieces`` pieces from a state of (1) of homogeneous size 1.

    SQP from the nearest plan of the table (crosschain.systems._plan_table; 16 pieces), then from
    the next ones while it does not converge (up to ``seeds``); when none converges (or for another
    number of pieces), SQP from the switched law's own path. The first converged plan is as short
    as the shortest of the 5 nearest seeds on 96 of 100 seeded states, and within 2.2 % on the rest
    (docs/performance.md).
    """
    problem = polygon_map(pieces)
    if pieces == TABLE_PIECES:
        for d0, lam0 in table().seeds(unit, seeds):
            shot = min_energy(problem, unit, d0, lam0=lam0, tol=LAND_TOL, max_iter=TABLE_MAX_ITER)
            if shot.converged:
                return shot
    return min_energy(problem, unit, law_seed(unit, pieces), tol=LAND_TOL)


def _unit_state(xi) -> tuple[np.ndarray, float]:
    size = homogeneous_size(xi)
    return xi / size**WEIGHTS, size


def normal_form_inputs(xi, dt: float, *, objective: str = "length",
                       pieces: int = PIECES) -> tuple[np.ndarray, np.ndarray]:
    """Holds and inputs (in chart units: time, u / rho) that steer (1) from xi to its origin.

    Parameters
    ----------
    xi : array_like, shape (5,)
        A state of (1), not the origin.
    dt : float
        The law's output grid at homogeneous size 1 (``objective="law"``); unused by "length".
    objective : {"length", "law"}
        "length": the shortest plan of ``pieces`` pieces at unit speed (SQP from the law's path;
        the law's own plan when the SQP does not converge). "law": the switched law's plan.
    pieces : int
        Pieces of the shortest plan, in [4, 64].

    Returns
    -------
    holds, inputs : numpy.ndarray, shapes (n,), (n, 2)
        inputs[k] held for holds[k] > 0.

    Raises
    ------
    ValueError
        On a bad xi (shape, non-finite, the origin), dt, objective or pieces.
    RuntimeError
        When the switched law does not reach the origin of (1) (it always does for a state of
        size 1; the error names the state).
    """
    xi = one_state(xi, "xi")
    if not np.any(xi):
        raise ValueError("xi: the origin of (1) needs no plan")
    dt = positive(dt, "dt")
    objective = choice(objective, "objective", OBJECTIVES)
    pieces = positive_int(pieces, "pieces")
    if not PIECES_RANGE[0] <= pieces <= PIECES_RANGE[1]:
        raise ValueError(f"pieces: must be in [{PIECES_RANGE[0]}, {PIECES_RANGE[1]}], got {pieces}")
    unit, size = _unit_state(xi)
    if objective == "length":
        shot = shortest_unit_plan(unit, pieces)
        if shot.converged:
            return plan_of(shot.d, size)
    h, v = law_inputs(unit, dt)
    return size * h, v


def plan_of(d: np.ndarray, size: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Holds and unit-speed inputs of the displacements d (2N,), scaled by ``size``; empty sides dropped."""
    sides = np.asarray(d, dtype=float).reshape(-1, 2)
    length = np.hypot(sides[:, 0], sides[:, 1])
    keep = length > 0
    return size * length[keep], sides[keep] / length[keep, None]


__all__ = ["OBJECTIVES", "PIECES", "SMOOTH_JUMP", "WEIGHTS", "law_inputs", "normal_form_inputs", "plan_of",
           "polygon_map", "resample", "shortest_unit_plan"]
