"""The unit-input law: u = K(x) / ||K(x)||_2, the paper's path at ||u|| = 1 throughout.

(1) is driftless, x_dot = H(x) u, so scaling u by a positive factor only changes the speed
along the same path: u / ||u|| runs the law's path with dt_unit = ||K(x)|| dt_law. One
function, shared by every backend that evaluates the static feedback (SwitchedFeedback,
CFeedback, the solve_ivp events), so they normalise identically.
"""

from __future__ import annotations

import numpy as np

__all__ = ["unit_inputs"]


def unit_inputs(u: np.ndarray) -> np.ndarray:
    """u / ||u||_2 row by row (shape (2,) or (n, 2)); rows with u = 0 (the origin) stay 0."""
    u = np.asarray(u, dtype=float)
    n = np.hypot(u[..., 0], u[..., 1])[..., None]
    return np.divide(u, n, out=np.zeros_like(u), where=n > 0)
