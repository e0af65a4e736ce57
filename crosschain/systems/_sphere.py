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
from functools import cached_property

import casadi
import numpy as np

from crosschain._core.validate import positive
from crosschain._generated import numpy_kernels as K
from crosschain._model.rotation import quat_conj, quat_mul, rotation_angle
from crosschain.systems._system import System

GIBBS_MAX = 2.0  # |g| <= 2: rotation error below 2 atan(2) = 127 deg, where the derived chart is tame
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

    def _fields_key(self):
        return ("sphere", float(self.radius))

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

    @cached_property
    def _hall_at_origin(self) -> np.ndarray:
        s0 = np.zeros(5)
        X = K.crosschain_sphere_fields(s0)
        B = K.crosschain_sphere_brackets(s0)
        rho = self.radius
        return np.column_stack([X / rho, B[:, :1] / rho**2, B[:, 1:] / rho**3])

    def _hall_batch(self, q: np.ndarray) -> np.ndarray:
        # the fields are invariant: the frame in the chart at q is the one at s = 0, computed once
        return np.broadcast_to(self._hall_at_origin, (len(q), 5, 5)).copy()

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
        x, y, w, a, b, c = q.tolist()  # one state in plain floats: ~3 us, not ~40
        u1, u2 = u.tolist()
        h = float(h)
        speed = math.hypot(u1, u2)
        if speed == 0.0:
            return np.array([x + h * u1, y + h * u2, w, a, b, c])
        half = 0.5 * speed * h / self.radius
        k = math.sin(half) / speed
        rw, rx, ry = math.cos(half), -u2 * k, u1 * k  # (cos, sin axis) of the turn about (-u2, u1, 0) / |u|
        qw, qx = rw * w - rx * a - ry * b, rw * a + rx * w + ry * c  # (rw, rx, ry, 0) * q (Hamilton)
        qy, qz = rw * b - rx * c + ry * w, rw * c + rx * b - ry * a
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        return np.array([x + h * u1, y + h * u2, qw / n, qx / n, qy / n, qz / n])

    def _rollout(self, q: np.ndarray, h: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Every state of a segment at once: the turn of a hold does not depend on the state (omega =
        (-u2, u1, 0) / rho in the space frame), so the attitudes are q turned by the prefix products of
        the holds' rotations (log2 k vectorised products instead of k flows; rounding ~1e-16 log2 k)."""
        speed = np.hypot(u[:, 0], u[:, 1])
        half = 0.5 * speed * h / self.radius
        moving = speed > 0
        axis = np.zeros((len(u), 3))
        axis[moving, 0], axis[moving, 1] = -u[moving, 1] / speed[moving], u[moving, 0] / speed[moving]
        prefix = np.column_stack([np.cos(half), np.sin(half)[:, None] * axis])
        shift = 1
        while shift < len(prefix):  # Hillis-Steele scan: prefix[j] = rot[j] ... rot[0], the later on the left
            prefix[shift:] = quat_mul(prefix[shift:], prefix[:-shift])
            shift *= 2
        quat = quat_mul(prefix, q[2:]) if len(prefix) else np.zeros((0, 4))
        out = np.empty((len(u) + 1, 6))
        out[0] = q
        out[1:, :2] = q[:2] + np.cumsum(h[:, None] * u, axis=0)
        out[1:, 2:] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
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


def normal_form_state(ball: RollingSphere, q, q_target) -> np.ndarray | None:
    """The error of q relative to q_target in the coordinates of (1) by the derived map (generated), None
    outside the chart (|Gibbs vector| > GIBBS_MAX)."""
    s = K.crosschain_sphere_error_chart(np.asarray(q, dtype=float), np.asarray(q_target, dtype=float), ball.radius)
    if not np.all(np.isfinite(s)) or np.linalg.norm(s[2:]) > GIBBS_MAX:
        return None
    return K.crosschain_sphere_to_x(s)


__all__ = ["GIBBS_MAX", "UNIT_TOL", "RollingSphere", "normal_form_state"]
