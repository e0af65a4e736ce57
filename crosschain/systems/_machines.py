"""The machines of Fig. 1 beside the sphere: snake, two-trailer, momentum-wheel body, Monge's system.

Each is a frozen dataclass of its parameters on the generated folder generated/systems/<name>/
(derive/systems/<name>.py derives its fields from its own constraints; generated/systems/SYSTEMS.md compares
them with the published ones). The reference, state and input names and the singular set are
read from the folder's manifest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from crosschain._core.validate import positive, real
from crosschain._model.rotation import quat_conj, quat_mul, rotation_angle
from crosschain.systems._loaded import GeneratedSystem, Kernels, builtin_folder, kernels
from crosschain.systems._sphere import UNIT_TOL


class _Machine(GeneratedSystem):
    """A built-in machine: its folder is generated/systems/<_folder>, its parameters the dataclass fields."""

    _folder = ""

    @cached_property
    def _kernels(self) -> Kernels:
        return kernels(builtin_folder(self._folder))

    @property
    def params(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def _check_positive(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, positive(getattr(self, f.name), f.name))


@dataclass(frozen=True, repr=False)
class ThreeLinkSnake(_Machine):
    """The three-link kinematic snake (Ishikawa, ref. [9]): a non-sliding wheel at each link's centre.

    State (x, y, theta, q1, q2): the head wheel, the head's heading, the joint angles (middle to head,
    tail to middle). Inputs: the joint rates. Singular set D = h0 sin q2 - h1 sin(q1 - q2) - h2 sin q1
    = 0 (the straight shape; for equal links every arc q1 = q2), where the fields blow up.

    Parameters
    ----------
    h0, h1, h2 : float
        Half-lengths (> 0) of the head, middle and tail links (length units).
    """

    h0: float = 0.5
    h1: float = 0.5
    h2: float = 0.5
    _folder = "snake"

    def __post_init__(self) -> None:
        self._check_positive()


@dataclass(frozen=True, repr=False)
class TwoTrailer(_Machine):
    """A unicycle tractor with two off-axle trailers (Vendittelli & Oriolo, ref. [17]).

    State (x1, x2, phi, theta1, theta2): the tractor's axle midpoint and heading, the trailers'
    headings. Inputs (v, omega): the tractor's speed and yaw rate. Singular set Sigma (every aligned
    configuration among it): d1^2 (d0 + l1 cos b1) sin b2 = l1^2 (l2 + d1 cos b2) sin b1.

    Parameters
    ----------
    d0 : float
        Tractor axle -> hitch 1 (> 0; with d0 = 0 the growth is (2, 3, 4, 5) everywhere).
    l1 : float
        Hitch 1 -> trailer-1 axle (> 0).
    d1 : float
        Trailer-1 axle -> hitch 2 (> 0).
    l2 : float
        Hitch 2 -> trailer-2 axle (> 0).
    """

    d0: float = 0.3
    l1: float = 1.0
    d1: float = 0.3
    l2: float = 1.0
    _folder = "trailer"

    def __post_init__(self) -> None:
        self._check_positive()


@dataclass(frozen=True, repr=False)
class MomentumWheelBody(_Machine):
    """A free-flying rigid body turned by two momentum wheels at zero total angular momentum (ref. [16]).

    State (qw, qx, qy, qz, r1, r2): the attitude (unit quaternion body -> inertial) and the wheel
    angles. Inputs: the wheel rates. The body rate is omega = -J^-1 (I1 b1 u1 + I2 b2 u2), b1 = e1,
    b2 = cos(alpha) e1 + sin(alpha) e2. The flow of a held input is exact (a rotation about the
    constant body axis omega). (2, 3, 5) everywhere while the axes are not parallel.

    Parameters
    ----------
    J1, J2, J3 : float
        Principal inertias of the body with the wheels locked (> 0, kg m^2).
    I1, I2 : float
        Axial inertias of the wheels (> 0).
    alpha : float
        Angle between the wheel axes (rad), sin(alpha) != 0.
    """

    J1: float = 1.0
    J2: float = 1.2
    J3: float = 1.5
    I1: float = 0.1
    I2: float = 0.1
    alpha: float = math.pi / 2
    _folder = "body"

    def __post_init__(self) -> None:
        for name in ("J1", "J2", "J3", "I1", "I2"):
            object.__setattr__(self, name, positive(getattr(self, name), name))
        a = real(self.alpha, "alpha")
        if abs(math.sin(a)) < 1e-6:
            raise ValueError(f"alpha: the wheel axes must not be parallel (|sin alpha| >= 1e-6), got {a!r}")
        object.__setattr__(self, "alpha", a)

    def _normalise(self, q: np.ndarray, name: str) -> np.ndarray:
        norm = float(np.linalg.norm(q[:4]))
        if abs(norm - 1.0) > UNIT_TOL:
            raise ValueError(f"{name}: the quaternion (qw, qx, qy, qz) must have unit norm, got |q| = {norm:.6g}")
        q = q.copy()
        q[:4] /= norm
        return q

    def distance(self, q, q_target) -> float:
        """max(angle of R_target^T R, |r1 - r1_target|, |r2 - r2_target|) (radians)."""
        q, qt = self.state(q), self.state(q_target, "q_target")
        angle = float(rotation_angle(quat_mul(quat_conj(qt[:4]), q[:4])))
        return max(angle, float(np.max(np.abs(q[4:] - qt[4:]))))

    def _flow(self, q, u, h):
        out = super()._flow(q, u, h)
        out[:4] /= np.linalg.norm(out[:4])  # the closed form is a unit quaternion up to rounding
        return out


@dataclass(frozen=True, repr=False)
class MongeSystem(_Machine):
    """Cartan's Monge system z' = F(y''), F(q) = q^2/2 + q^3/6 (Cartan 1910): the tutorial's system.

    State (x, y, p, q, z) with p = y', q = y''. Inputs (x_dot, q_dot). Not nilpotent; its singular
    set is F''(q) = 1 + q = 0. The flow of a held input is exact (a polynomial in the hold time).
    """

    _folder = "monge"


__all__ = ["MomentumWheelBody", "MongeSystem", "ThreeLinkSnake", "TwoTrailer"]
