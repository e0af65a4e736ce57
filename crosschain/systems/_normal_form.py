"""Steering the normal form (1) itself: the inputs that take a state of (1) to its origin.

The local step of every steering plan: a system's error, mapped into the coordinates of (1) (its
nilpotent approximation at the target), is steered by the switched law of Section III-D, and the
same inputs are applied to the system.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._core.modes import Mode
from crosschain._law.feedback import homogeneous_size

WEIGHTS = np.array([1.0, 1.0, 2.0, 3.0, 3.0])  # of (1) and of the privileged coordinates
SMOOTH_JUMP = 0.3  # |u[k+1] - u[k]| above this (unit-size loop) is a switch, not a smooth travel input


def normal_form_inputs(xi: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Holds and inputs (in chart units: time, u / rho) that steer (1) from xi to its origin.

    The law runs on the dilated state of homogeneous size 1 (the fields of (1) have degree -1, so
    the inputs for xi are the same at times scaled by the size); its travel inputs, which vary
    along a loop, are replaced by their trapezoidal average on the output grid dt.
    """
    from crosschain._sim.simulate import simulate

    size = homogeneous_size(xi)
    unit = xi / size**WEIGHTS
    traj = simulate(unit, alpha=1.0, gamma=math.pi, method="hybrid", dt=dt, dense=True)
    if not traj.reached:
        raise RuntimeError(f"the switched law did not reach the origin of (1) from {unit.tolist()}")
    keep = traj.t <= traj.t_final
    t, u, mode = traj.t[keep], traj.u[keep], traj.mode[keep]
    h = np.diff(t)
    v = u[:-1].copy()
    travel = (mode[:-1] == Mode.TRAVEL) & (mode[1:] == Mode.TRAVEL)
    smooth = travel & (np.linalg.norm(u[1:] - u[:-1], axis=1) <= SMOOTH_JUMP)
    v[smooth] = 0.5 * (u[:-1][smooth] + u[1:][smooth])
    pos = h > 0
    return size * h[pos], v[pos]


__all__ = ["SMOOTH_JUMP", "WEIGHTS", "normal_form_inputs"]
