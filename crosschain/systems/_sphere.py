"""The rolling sphere (Fig. 1, ref. [7]): a ball of radius rho on a plane, no slip, no spin.

``RollingSphere``: a ball of radius rho rolling on a plane without slipping or spinning.

Conventions (docs/sphere.md)
----------------------------
State q = (x, y, qw, qx, qy, qz): the contact point and the unit quaternion of the orientation R
(body -> space). Inputs (u1, u2): the velocity of the contact point. The ball turns with the
space-frame angular velocity omega = (-u2, u1, 0) / rho, so x_dot = u1, y_dot = u2,
R_dot = [omega]x R, q_dot = 1/2 (0, omega) * q. Under a constant input held for h the motion is
exact: a straight translation h u and a rotation about the horizontal axis (-u2, u1, 0) by
|u| h / rho.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crosschain._core.validate import as_array, positive
from crosschain._model.rotation import quat_conj, quat_mul, rotation_angle

UNIT_TOL = 1e-3  # |q| - 1 up to 1e-3: a quaternion printed to 4 digits; q / |q| is the same rotation


@dataclass(frozen=True)
class RollingSphere:
    """A sphere of radius rho rolling on a plane without slipping or spinning.

    Parameters
    ----------
    radius : float
        rho > 0.

    Examples
    --------
    >>> import numpy as np
    >>> from crosschain.systems import RollingSphere
    >>> ball = RollingSphere(radius=0.5)
    >>> q = ball.flow([0, 0, 1, 0, 0, 0], [1.0, 0.0], 0.25 * np.pi)  # roll a quarter turn along x
    >>> np.round(q, 12).tolist()
    [0.785398163397, 0.0, 0.707106781187, 0.0, 0.707106781187, 0.0]
    """

    radius: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive(self.radius, "radius"))

    state_names = ("x", "y", "qw", "qx", "qy", "qz")
    input_names = ("u1", "u2")

    def state(self, q, name: str = "q") -> np.ndarray:
        """One validated state, shape (6,), the quaternion renormalised (after the unit-norm check).

        Raises
        ------
        ValueError
            Naming ``name``: wrong shape, non-finite, or a quaternion whose norm differs from 1 by
            more than 1e-3 (the rotation of q / |q| is kept).
        """
        arr, single = as_array(q, name, 6)
        if not single:
            raise ValueError(f"{name}: expected one state of shape (6,)")
        norm = float(np.linalg.norm(arr[2:]))
        if abs(norm - 1.0) > UNIT_TOL:
            raise ValueError(f"{name}: the quaternion (qw, qx, qy, qz) must have unit norm, got |q| = {norm:.6g}")
        arr[2:] /= norm
        return arr

    def rhs(self, q, u) -> np.ndarray:
        """q_dot = (u1, u2, 1/2 (0, omega) * q), from the generated kernel."""
        from crosschain._generated.numpy_kernels import crosschain_sphere_f

        return crosschain_sphere_f(q, u, self.radius)

    def flow(self, q, u, h) -> np.ndarray:
        """Exact state after holding the constant input u for time h (any sign of h).

        Parameters
        ----------
        q : array_like, shape (6,)
        u : array_like, shape (2,)
        h : float

        Returns
        -------
        numpy.ndarray, shape (6,)
        """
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

    def rollout(self, q0, t, u) -> np.ndarray:
        """States at the grid t (shape (n + 1,)) under u (shape (n, 2)) held on [t[k], t[k+1])."""
        q = np.asarray(q0, dtype=float)
        h = np.diff(np.asarray(t, dtype=float))
        out = np.empty((len(h) + 1, 6))
        out[0] = q
        for k, (hk, uk) in enumerate(zip(h, np.asarray(u, dtype=float), strict=True)):
            q = self.flow(q, uk, hk)
            out[k + 1] = q
        return out

    def errors(self, q, q_target) -> tuple[float, float]:
        """(position error / rho, angle of R R_target^T in [0, pi]) of one state."""
        q, qt = np.asarray(q, dtype=float), np.asarray(q_target, dtype=float)
        pos = math.hypot(q[0] - qt[0], q[1] - qt[1]) / self.radius
        return pos, float(rotation_angle(quat_mul(q[2:], quat_conj(qt[2:]))))


__all__ = ["UNIT_TOL", "RollingSphere"]
