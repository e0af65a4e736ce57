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

Chart at q_ref: s = ((x - x_ref)/rho, (y - y_ref)/rho, g), g the Gibbs vector of q * conj(q_ref)
(rotations by less than pi). The fields are invariant (R -> R R_ref^T commutes with the left
action), so in the chart they do not depend on q_ref: s_dot = X1(s) u1 / rho + X2(s) u2 / rho with
X1, X2 the generated rho = 1 fields (derive/sphere.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi
import numpy as np

from crosschain._core.validate import positive
from crosschain._generated import numpy_kernels as K
from crosschain._model.rotation import quat_conj, quat_mul, rotation_angle
from crosschain.systems._system import System

UNIT_TOL = 1e-3  # |q| - 1 up to 1e-3: a quaternion printed to 4 digits; q / |q| is the same rotation


@dataclass(frozen=True, repr=False)
class RollingSphere(System):
    """A sphere of radius rho rolling on a plane without slipping or spinning.

    Reference: the rolling sphere of the paper's Section I, ref. [7]; the ball-plate system is the
    same with the inputs halved (the ball's centre moves at half the upper plate's velocity).

    Parameters
    ----------
    radius : float
        rho > 0, the ball's radius (length units).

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

    name = "sphere"
    state_names = ("x", "y", "qw", "qx", "qy", "qz")
    input_names = ("u1", "u2")
    reference = ("Rolling sphere of Ishikawa & Astolfi, Section I, ref. [7]: a ball of radius rho on a plane, "
                 "no slip, no spin; (x, y) the contact point, (qw, qx, qy, qz) the orientation body -> space; "
                 "u the velocity of the contact point")
    singular_set = "none: (2, 3, 5) everywhere (the chart covers rotations by less than pi)"
    flow_tolerance = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive(self.radius, "radius"))

    @property
    def params(self) -> dict[str, float]:
        return {"radius": self.radius}

    def _normalise(self, q: np.ndarray, name: str) -> np.ndarray:
        """The quaternion renormalised, after a unit-norm check within 1e-3."""
        norm = float(np.linalg.norm(q[2:]))
        if abs(norm - 1.0) > UNIT_TOL:
            raise ValueError(f"{name}: the quaternion (qw, qx, qy, qz) must have unit norm, got |q| = {norm:.6g}")
        q = q.copy()
        q[2:] /= norm
        return q

    def rhs(self, q, u) -> np.ndarray:
        """q_dot = (u1, u2, 1/2 (0, omega) * q), from the generated kernel."""
        return K.crosschain_sphere_f(q, u, self.radius)

    def _fields_batch(self, q: np.ndarray) -> np.ndarray:
        return np.stack([K.crosschain_sphere_f(q, e, self.radius) for e in np.eye(2)], axis=-1)

    def _hall_batch(self, q: np.ndarray) -> np.ndarray:
        s0 = np.zeros(5)  # the fields are invariant: the frame in the chart at q is the one at s = 0
        X = K.crosschain_sphere_fields(s0)
        B = K.crosschain_sphere_brackets(s0)
        rho = self.radius
        H = np.column_stack([X / rho, B[:, :1] / rho**2, B[:, 1:] / rho**3])
        return np.broadcast_to(H, (len(q), 5, 5)).copy()

    def _casadi_chart_fields(self) -> casadi.Function:
        from crosschain._backends.casadi import load_function

        X = load_function("crosschain_sphere_fields")
        s = casadi.SX.sym("s", 5)
        q_ref = casadi.SX.sym("q_ref", 6)
        F = casadi.reshape(X(s), 2, 5).T / self.radius  # the generated output is row-major (5, 2)
        return casadi.Function("sphere_chart_fields", [s, q_ref], [F + 0 * q_ref[0]], ["s", "q_ref"], ["fields"])

    def _to_chart(self, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        return K.crosschain_sphere_error_chart(q, q_ref, self.radius)

    def _from_chart(self, s: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        g = s[:, 2:]
        e = np.concatenate([np.ones((len(s), 1)), g], axis=1) / np.sqrt(1.0 + np.sum(g * g, axis=1))[:, None]
        quat = quat_mul(e, q_ref[2:])
        return np.concatenate([q_ref[:2] + self.radius * s[:, :2], quat], axis=1)

    def distance(self, q, q_target) -> float:
        """max(|p - p_target| / rho, angle of R R_target^T): the criterion of ``tol``."""
        return max(self.errors(self.state(q), self.state(q_target, "q_target")))

    def _flow(self, q, u, h) -> np.ndarray:
        speed = math.hypot(u[0], u[1])
        out = np.array(q, dtype=float)
        out[:2] = q[:2] + h * u
        if speed == 0.0:
            return out
        half = 0.5 * speed * h / self.radius
        axis = np.array([-u[1], u[0], 0.0]) / speed
        rot = np.concatenate([[math.cos(half)], math.sin(half) * axis])
        quat = quat_mul(rot, q[2:])
        out[2:] = quat / np.linalg.norm(quat)
        return out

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
        return super().flow(q, u, h)

    def errors(self, q, q_target) -> tuple[float, float]:
        """(position error / rho, angle of R R_target^T in [0, pi]) of one state."""
        q, qt = np.asarray(q, dtype=float), np.asarray(q_target, dtype=float)
        pos = math.hypot(q[0] - qt[0], q[1] - qt[1]) / self.radius
        return pos, float(rotation_angle(quat_mul(q[2:], quat_conj(qt[2:]))))


__all__ = ["UNIT_TOL", "RollingSphere"]
