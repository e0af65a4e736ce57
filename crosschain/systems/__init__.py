"""Mechanical systems of Fig. 1 that the toolkit steers through the normal form (1), and their steering.

``RollingSphere``: a ball of radius rho rolling on a plane without slipping or spinning
(docs/sphere.md). ``crosschain.steer`` plans the inputs that take
it from one state to another (crosschain.systems._steering), iterating the switched law of (1) on its
nilpotent approximation.
"""

from crosschain._model.rotation import quat_conj, quat_mul, quat_to_matrix, rotation_angle
from crosschain.systems._sphere import RollingSphere

__all__ = ["RollingSphere", "quat_conj", "quat_mul", "quat_to_matrix", "rotation_angle"]
