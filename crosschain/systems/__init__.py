"""The (2, 3, 5) machines of Fig. 1 as systems the toolkit steers, and their steering.

``System``: two vector fields in a chart, their Hall frame and regularity, the flow of a held input
(crosschain.systems._system). The machines: ``RollingSphere`` (a ball rolling on a plane without
slipping or spinning, docs/sphere.md), ``ThreeLinkSnake``, ``TwoTrailer``, ``MomentumWheelBody`` and
Cartan's ``MongeSystem`` (docs/systems.md); ``load`` reads a user's system written by
``python -m derive system``. ``crosschain.steer`` plans the inputs that take a system from
one state to another (crosschain.systems._steering), iterating the switched law of (1) on its
nilpotent approximation.
"""

from crosschain._model.rotation import quat_conj, quat_mul, quat_to_matrix, rotation_angle
from crosschain.systems._loaded import LoadedSystem, load
from crosschain.systems._machines import MomentumWheelBody, MongeSystem, ThreeLinkSnake, TwoTrailer
from crosschain.systems._sphere import RollingSphere
from crosschain.systems._system import HALL_WORDS, System

MACHINES = {"sphere": RollingSphere, "snake": ThreeLinkSnake, "trailer": TwoTrailer, "body": MomentumWheelBody,
            "monge": MongeSystem}  # the built-in systems by name (crosschain steer --system)

__all__ = ["HALL_WORDS", "MACHINES", "LoadedSystem", "MomentumWheelBody", "MongeSystem", "RollingSphere", "System",
           "ThreeLinkSnake", "TwoTrailer", "load", "quat_conj", "quat_mul", "quat_to_matrix", "rotation_angle"]
