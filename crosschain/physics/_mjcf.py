"""The ball-plate of ref. [7] (Date et al.) as an MJCF model, written from its physical parameters.

A ball of radius ``radius`` lies on a fixed floor under a free plate. The plate slides in x and y,
driven by two velocity actuators, and rests on the ball under gravity along a third, passive slide
joint (its weight is the normal load). Rolling without slipping at both contacts puts the ball centre
at half the plate's velocity, and the ball turns about the horizontal axis perpendicular to its
motion: the rolling sphere of crosschain.systems with the contact-point velocity as input.

Contacts are MuJoCo's soft ones: ``condim="6"`` (sliding, torsional and rolling friction, so the ball
does not spin about the vertical), an elliptic friction cone, ``solref``/``solimp`` the softness. The
contact's penetration (~1.6e-4 m here) shortens the effective rolling radius: the ball turns ~1.0016x
faster than the kinematic model of the same radius predicts (docs/physics.md).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from crosschain._core.validate import positive

PLATE_HALF_THICKNESS = 0.005  # m; thin: only its weight and its contact matter


@dataclass(frozen=True)
class BallPlateModel:
    """Physical parameters of the ball-plate (SI units).

    Parameters
    ----------
    radius : float
        Ball radius (m).
    ball_mass, plate_mass : float
        Masses (kg); the plate's weight is the normal load on the ball.
    friction : tuple of float
        MuJoCo's (sliding, torsional, rolling) friction coefficients of both contacts; the torsional
        one stops the spin about the vertical, the rolling one is a small resistance to rolling (m).
    solref : tuple of float
        (time constant s, damping ratio) of the soft contacts: their stiffness.
    solimp : tuple of float
        MuJoCo's impedance (dmin, dmax, width) of the soft contacts.
    timestep : float
        Integration step (s); ``solref[0]`` should be at least twice it.
    kv : float
        Gain of the plate's velocity actuators (N s / m): force = kv (command - velocity).
    plate_half_size : float
        Half-width of the square plate (m); it must cover the ball's travel relative to the plate.
    """

    radius: float = 0.05
    ball_mass: float = 0.1
    plate_mass: float = 0.5
    friction: tuple[float, float, float] = (1.0, 0.005, 1e-5)
    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, float, float] = (0.9, 0.95, 0.001)
    timestep: float = 1e-3
    kv: float = 200.0
    plate_half_size: float = 3.0

    def __post_init__(self) -> None:
        for name in ("radius", "ball_mass", "plate_mass", "timestep", "kv", "plate_half_size"):
            object.__setattr__(self, name, positive(getattr(self, name), name))
        for name, size in (("friction", 3), ("solref", 2), ("solimp", 3)):
            values = tuple(getattr(self, name))
            if len(values) != size:
                raise ValueError(f"{name}: expected {size} numbers, got {len(values)}")
            object.__setattr__(self, name, tuple(positive(v, name) for v in values))
        if self.solref[0] < 2 * self.timestep:
            raise ValueError(f"solref: the time constant {self.solref[0]:g} s must be at least twice the "
                             f"timestep {self.timestep:g} s (MuJoCo stiffens it otherwise)")

    def as_dict(self) -> dict:
        """The parameters, for a record of a run."""
        return asdict(self)

    def mjcf(self) -> str:
        """The MJCF document (XML) of this ball-plate."""
        r = self.radius
        fr, sr, si = (" ".join(f"{v:.17g}" for v in vals) for vals in (self.friction, self.solref, self.solimp))
        h = PLATE_HALF_THICKNESS
        return f"""<mujoco model="ballplate">
  <option timestep="{self.timestep:.17g}" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <default>
    <geom condim="6" friction="{fr}" solref="{sr}" solimp="{si}"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1"/>
    <body name="ball" pos="0 0 {r:.17g}">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="{r:.17g}" mass="{self.ball_mass:.17g}"/>
    </body>
    <body name="plate" pos="0 0 {2 * r + h:.17g}">
      <joint name="plate_x" type="slide" axis="1 0 0"/>
      <joint name="plate_y" type="slide" axis="0 1 0"/>
      <joint name="plate_z" type="slide" axis="0 0 1"/>
      <geom name="plate" type="box" size="{self.plate_half_size:.17g} {self.plate_half_size:.17g} {h:.17g}"
            mass="{self.plate_mass:.17g}"/>
    </body>
  </worldbody>
  <contact>
    <exclude body1="world" body2="plate"/>
  </contact>
  <actuator>
    <velocity name="plate_vx" joint="plate_x" kv="{self.kv:.17g}"/>
    <velocity name="plate_vy" joint="plate_y" kv="{self.kv:.17g}"/>
  </actuator>
</mujoco>
"""


__all__ = ["BallPlateModel"]
