"""Plants that no one here wrote: the ball-plate of ref. [7] in MuJoCo, and perturbed kinematic models.

``BallPlateModel`` writes the MJCF of the ball-plate from its physical parameters; ``BallPlate`` runs
segments of contact-point velocities on it and measures the ball (MuJoCo is the extra
``crosschain[physics]``, imported when a ``BallPlate`` is made).
"""

from crosschain.physics._ballplate import BallPlate, PlantRecord
from crosschain.physics._loop import ClosedLoopRun, KinematicPlant, measure, run_closed_loop
from crosschain.physics._mjcf import BallPlateModel

__all__ = ["BallPlate", "BallPlateModel", "ClosedLoopRun", "KinematicPlant", "PlantRecord", "measure",
           "run_closed_loop"]
