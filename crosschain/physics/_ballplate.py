"""The MuJoCo ball-plate as a plant: segments of contact-point velocities in, measured ball states out.

The plant is the ball's state q = (x, y, qw, qx, qy, qz) of crosschain.systems.RollingSphere: the
contact point (the ball centre's projection on the floor) and the ball's orientation, both read from
MuJoCo's state. A segment (t, u), u[k] the contact-point velocity held on [t[k], t[k+1]), drives the
plate at twice that velocity (the ball centre moves at half the plate's velocity).

Re-timing. The kinematics is driftless, so a plan run slower is the same path; MuJoCo is not, so a
segment is run at a bounded speed (``max_speed``) and over at least ``min_duration`` (the plans for
small errors last microseconds, shorter than a MuJoCo step). The commanded plate velocity of each
MuJoCo step is the average of the re-timed plan over that step, so the commanded plate displacement is
exact at every step; then the plate is held still for ``settle`` before the ball is measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.validate import positive
from crosschain.physics._mjcf import BallPlateModel

INSTALL_HINT = "the MuJoCo plant needs the physics extra: pip install 'crosschain[physics]'"
SETTLE_START = 0.5  # s of rest after loading: the plate sinks onto the ball, the contacts reach equilibrium


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return mujoco


@dataclass
class PlantRecord:
    """What the plant did: its time and the ball's and the plate's states, for a figure or an animation.

    Attributes
    ----------
    t : list of float
        Simulated time (s).
    ball : list of numpy.ndarray
        Ball (x, y, z, qw, qx, qy, qz) at each recorded time.
    plate : list of numpy.ndarray
        Plate (x, y, z) at each recorded time.
    segment_ends : list of int
        Index into the lists of each segment's end (where the ball was measured).
    """

    t: list = field(default_factory=list)
    ball: list = field(default_factory=list)
    plate: list = field(default_factory=list)
    segment_ends: list = field(default_factory=list)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, ball, plate) as arrays of shapes (n,), (n, 7), (n, 3)."""
        return np.array(self.t), np.array(self.ball).reshape(-1, 7), np.array(self.plate).reshape(-1, 3)


class BallPlate:
    """The ball-plate of ref. [7] in MuJoCo, driven segment by segment.

    Parameters
    ----------
    model : BallPlateModel
        The physical parameters (written to MJCF by ``BallPlateModel.mjcf``).
    max_speed : float
        Bound on the ball centre's speed (m/s) a segment is run at (slower plans are not sped up).
    min_duration : float
        Shortest simulated duration of a segment (s).
    settle : float
        Rest after each segment before the ball is measured (s): the plate's velocity servo settles.
    record_every : int or None
        Record the states every so many MuJoCo steps (for ``record``); None: record nothing.
    """

    def __init__(self, model: BallPlateModel | None = None, *, max_speed: float = 0.05, min_duration: float = 1.0,
                 settle: float = 0.05, record_every: int | None = None) -> None:
        mujoco = _mujoco()
        self.model = BallPlateModel() if model is None else model
        if not isinstance(self.model, BallPlateModel):
            raise ValueError(f"model: expected a BallPlateModel, got {type(self.model).__name__}")
        self.max_speed = positive(max_speed, "max_speed")
        self.min_duration = positive(min_duration, "min_duration")
        self.settle = positive(settle, "settle")
        if record_every is not None and (not isinstance(record_every, int) or record_every < 1):
            raise ValueError(f"record_every: expected a positive int or None, got {record_every!r}")
        self.record_every = record_every
        self._mj = mujoco
        self.mj_model = mujoco.MjModel.from_xml_string(self.model.mjcf())
        self.mj_data = mujoco.MjData(self.mj_model)
        self._ball = self.mj_model.joint("ball").qposadr[0]
        self._plate = np.array([self.mj_model.joint(n).qposadr[0] for n in ("plate_x", "plate_y", "plate_z")])
        mujoco.mj_step(self.mj_model, self.mj_data, round(SETTLE_START / self.model.timestep))
        self._settled = (self.mj_data.qpos.copy(), self.mj_data.qacc_warmstart.copy())
        self.record = PlantRecord()
        self.reset([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])

    @property
    def time(self) -> float:
        """Simulated time since the last reset (s)."""
        return float(self.mj_data.time)

    @property
    def penetration(self) -> float:
        """How far the settled ball centre sits below its radius (m): the contacts' compression."""
        return float(self.model.radius - self._settled[0][self._ball + 2])

    def reset(self, q) -> None:
        """Put the ball at rest in state q = (x, y, qw, qx, qy, qz), the plate above it, the clock at 0."""
        q = np.asarray(q, dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q: expected a finite state of shape (6,), got shape {q.shape}")
        norm = float(np.linalg.norm(q[2:]))
        if abs(norm - 1.0) > 1e-3:
            raise ValueError(f"q: the quaternion (qw, qx, qy, qz) must have unit norm, got |q| = {norm:.6g}")
        mj, d = self._mj, self.mj_data
        mj.mj_resetData(self.mj_model, d)
        qpos, warm = self._settled
        d.qpos[:] = qpos
        d.qacc_warmstart[:] = warm
        d.qpos[self._ball:self._ball + 2] = q[:2]
        d.qpos[self._ball + 3:self._ball + 7] = q[2:] / norm
        d.qpos[self._plate[:2]] = q[:2]  # the plate centred over the ball
        mj.mj_forward(self.mj_model, d)
        self.record = PlantRecord()
        self._record()

    def state(self) -> np.ndarray:
        """The ball's state (x, y, qw, qx, qy, qz) read from MuJoCo (the quaternion with qw >= 0)."""
        pos = self.mj_data.qpos[self._ball:self._ball + 7]
        quat = pos[3:] / np.linalg.norm(pos[3:])
        return np.concatenate([pos[:2], quat if quat[0] >= 0 else -quat])

    def duration(self, t, u) -> float:
        """The simulated duration a segment (t, u) is run over (s), before the settling rest."""
        t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
        if not len(u):
            return 0.0
        speed = float(np.max(np.hypot(u[:, 0], u[:, 1])))
        length = float(t[-1] - t[0])
        return max(self.min_duration, length * max(1.0, speed / self.max_speed))

    def apply(self, t, u) -> float:
        """Run one segment: u[k] (contact-point velocity, m/s) held on [t[k], t[k+1]), re-timed; then settle.

        Returns
        -------
        float
            The simulated time the segment took, the rest included (s).
        """
        t, u = _segment(t, u)
        mj, m, d = self._mj, self.mj_model, self.mj_data
        start = d.time
        if len(u):
            duration = self.duration(t, u)
            step = self.model.timestep
            n = math.ceil(duration / step - 1e-9)
            # path of the contact point at the step boundaries of the re-timed segment (exact integral)
            knots = (t - t[0]) * (duration / (t[-1] - t[0]))
            path = np.concatenate([np.zeros((1, 2)), np.cumsum(np.diff(t)[:, None] * u, axis=0)])
            grid = np.minimum(np.arange(n + 1) * step, knots[-1])
            at = np.column_stack([np.interp(grid, knots, path[:, i]) for i in range(2)])
            plate_velocity = 2.0 * np.diff(at, axis=0) / step
            for k in range(n):
                d.ctrl[:] = plate_velocity[k]
                mj.mj_step(m, d)
                self._record_step()
        d.ctrl[:] = 0.0
        for _ in range(round(self.settle / self.model.timestep)):
            mj.mj_step(m, d)
            self._record_step()
        self._record()
        self.record.segment_ends.append(len(self.record.t) - 1)
        return float(d.time - start)

    def _record_step(self) -> None:
        if self.record_every is not None and round(self.mj_data.time / self.model.timestep) % self.record_every == 0:
            self._record()

    def _record(self) -> None:
        if self.record_every is None:
            return
        d = self.mj_data
        self.record.t.append(float(d.time))
        self.record.ball.append(d.qpos[self._ball:self._ball + 7].copy())
        self.record.plate.append(d.qpos[self._plate].copy())


def _segment(t, u) -> tuple[np.ndarray, np.ndarray]:
    """A validated segment: t increasing of shape (n + 1,), u finite of shape (n, 2)."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float).reshape(-1, 2) if np.size(u) else np.zeros((0, 2))
    if t.ndim != 1 or len(t) != len(u) + 1:
        raise ValueError(f"t: expected shape ({len(u) + 1},) for u of shape {u.shape}, got {t.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(u))):
        raise ValueError("t, u: contain NaN or infinity")
    if np.any(np.diff(t) < 0) or (len(u) and t[-1] <= t[0]):
        raise ValueError("t: must be non-decreasing and span a positive time")
    return t, u


__all__ = ["INSTALL_HINT", "BallPlate", "PlantRecord"]
