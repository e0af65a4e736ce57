"""The closed loop: a Steering feedback against a plant, measured (with noise) at each segment's end.

A plant has ``reset(q)``, ``state()`` (its true state) and ``apply(t, u)`` (run one segment). Two
plants are here: ``BallPlate`` (MuJoCo) and ``KinematicPlant`` (a system's exact kinematics with its
own parameters and actuator gains: the planner's model, perturbed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.validate import real
from crosschain._model.rotation import quat_mul
from crosschain.systems._sphere import RollingSphere


@dataclass
class KinematicPlant:
    """A system's own kinematics as the plant: ``system`` (its true parameters) under ``gains * u``.

    Parameters
    ----------
    system : System
        The true model (e.g. the planner's with its parameters off by 5 %).
    gains : tuple of float
        The actuators deliver gains[i] * u[i].
    """

    system: object
    gains: tuple[float, float] = (1.0, 1.0)
    _q: np.ndarray = field(default=None, repr=False)

    def reset(self, q) -> None:
        """Put the plant in state q."""
        self._q = self.system.state(q, "q")

    def state(self) -> np.ndarray:
        """The true state."""
        return self._q.copy()

    def apply(self, t, u) -> float:
        """Run the segment (u[k] held on [t[k], t[k+1])); returns its duration."""
        u = np.asarray(u, dtype=float).reshape(-1, 2)
        if len(u):
            self._q = self.system.rollout(self._q, t, u * np.asarray(self.gains, dtype=float))[-1]
            return float(t[-1] - t[0])
        return 0.0


def measure(system, q, noise: float, rng: np.random.Generator | None) -> np.ndarray:
    """q with Gaussian measurement noise of std ``noise`` per coordinate, in the units of ``distance``.

    The sphere (a quaternion state): the contact point moves by N(0, (noise rho)^2) per axis, the
    orientation by a rotation vector N(0, noise^2) per axis. Every other system: each of its five chart
    coordinates (lengths and radians; the body's attitude a Gibbs vector, ~ half the angle) moves by
    N(0, noise^2).
    """
    noise = real(noise, "noise")
    if noise < 0:
        raise ValueError(f"noise: must be >= 0, got {noise}")
    q = np.asarray(q, dtype=float).copy()
    if noise == 0.0:
        return q
    if rng is None:
        raise ValueError("rng: a seeded numpy Generator is needed for noise > 0")
    if isinstance(system, RollingSphere):
        q[:2] += rng.normal(0.0, noise * system.radius, 2)
        v = rng.normal(0.0, noise, 3)
        angle = float(np.linalg.norm(v))
        axis = v / angle if angle > 0 else np.zeros(3)
        q[2:] = quat_mul(np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis]), q[2:])
        return q
    return system.from_chart(rng.normal(0.0, noise, 5), q)


@dataclass
class ClosedLoopRun:
    """What one closed-loop run did, segment by segment (index 0: the start).

    Attributes
    ----------
    errors : numpy.ndarray, shape (m + 1,)
        The true distance to the target (``system.distance`` of the plant's state) at the start and
        after each of the m segments (a segment the feedback left empty is a rest).
    measured : numpy.ndarray, shape (m,)
        The distance the feedback measured before each segment.
    kinds : list of str
        "global", "local" or "rest" per segment.
    rolled : numpy.ndarray, shape (m,)
        Length of each segment's commanded path, sum |u| h (the plant's length units).
    status, reason : str
        The feedback's status at the end.
    estimate : dict
        The feedback's estimate of the plant's parameters and gains at the end.
    """

    errors: np.ndarray
    measured: np.ndarray
    kinds: list
    rolled: np.ndarray
    status: str
    reason: str
    estimate: dict

    @property
    def planned(self) -> int:
        """Number of segments that moved the plant."""
        return sum(k != "rest" for k in self.kinds)

    def settled_within(self, tol: float) -> int | None:
        """The first segment count after which the true error stays <= tol to the end (None: never)."""
        above = np.nonzero(self.errors > tol)[0]
        if not above.size:
            return 0
        k = int(above[-1]) + 1
        return k if k < len(self.errors) else None

    @property
    def floor(self) -> float:
        """The smallest true error reached."""
        return float(np.min(self.errors))


def run_closed_loop(ctl, plant, q0, *, segments: int = 40, noise: float = 0.0, rng=None,
                    stop_when_done: bool = False) -> ClosedLoopRun:
    """Run ``segments`` feedback segments on the plant from q0 (rests once the feedback is done).

    Parameters
    ----------
    ctl : Steering
        The feedback (reset here).
    plant : BallPlate or KinematicPlant
        The plant (reset to q0 here).
    q0 : array_like
        The plant's initial state.
    segments : int
        Number of calls of ``ctl.next``; after the feedback is done the plant rests (``apply`` of an
        empty segment), so that the run shows whether the state stays.
    noise : float
        Measurement noise (``measure``); ``rng`` its generator.
    stop_when_done : bool
        End the run at the first ``ctl.done`` instead.
    """
    ctl.reset()
    plant.reset(q0)
    system = ctl.system
    errors = [float(system.distance(plant.state(), ctl.q_target))]
    measured, kinds, rolled = [], [], []
    for _ in range(segments):
        if stop_when_done and ctl.done:
            break
        n_before = len(ctl.segments)
        t, u = ctl.next(measure(system, plant.state(), noise, rng))
        measured.append(ctl.errors[-1])
        plant.apply(t, u)
        kinds.append(ctl.segments[-1].kind if len(ctl.segments) > n_before else "rest")
        rolled.append(float(np.sum(np.hypot(u[:, 0], u[:, 1]) * np.diff(t))) if len(u) else 0.0)
        q = plant.state()
        errors.append(float(system.distance(q, ctl.q_target)))
    return ClosedLoopRun(errors=np.array(errors), measured=np.array(measured), kinds=kinds,
                         rolled=np.array(rolled), status=ctl.status, reason=ctl.reason, estimate=ctl.estimate)


__all__ = ["ClosedLoopRun", "KinematicPlant", "measure", "run_closed_loop"]
