"""The (2, 3, 5) machines of Fig. 1 as systems the toolkit steers, and their steering.

``System``: two vector fields in a chart, their Hall frame and regularity, the flow of a held input
(crosschain.systems._system). ``RollingSphere``: a ball of radius rho rolling on a plane without
slipping or spinning (docs/sphere.md). ``crosschain.steer`` plans the inputs that take a system from
one state to another (crosschain.systems._steering), iterating the switched law of (1) on its
nilpotent approximation.
"""

from crosschain._model.rotation import quat_conj, quat_mul, quat_to_matrix, rotation_angle
from crosschain.systems._sphere import RollingSphere
from crosschain.systems._system import HALL_WORDS, System

__all__ = ["HALL_WORDS", "RollingSphere", "System", "quat_conj", "quat_mul", "quat_to_matrix", "rotation_angle"]
