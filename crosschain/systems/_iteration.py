"""One step of the steering method from a (measured) state: ``plan_next`` and the ``Segment`` it returns.

The local step is one Lafferriere-Sussmann iteration: the error of the state relative to the aim,
in the chart at the aim, is mapped onto (1) by the aim's LocalMap (its nilpotent approximation,
crosschain.systems._local_map); ``normal_form_inputs`` steers (1) from there to the origin; the same
inputs are applied to the system (its own flow), and the homogeneous size of the new error in (1)
says whether the iteration contracted. The approximation error has weighted order >= 0, so near the
aim the size contracts superlinearly.

When the goal is too far for that (no contraction), the global strategy chooses the step: a
waypoint on a path through the regular set, within the local radius of the state
(crosschain.systems._waypoints), or a system's own global phase (the sphere's Euler rolls).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.validate import homogeneous_size
from crosschain.systems._local_map import LocalMap, local_map
from crosschain.systems._normal_form import normal_form_inputs

LOCAL_SIZE = 1.5  # homogeneous size of the error in (1) up to which a local iteration to the goal is tried first
KINDS = ("local", "waypoint", "global", "done", "failed")
_CACHE_SIZE = 256  # LocalMaps kept (one per aim: the goal and the recent waypoints)

_LOCK = threading.Lock()
_MAPS: OrderedDict[tuple[int, bytes], tuple[object, LocalMap | None]] = OrderedDict()


@dataclass
class Segment:
    """The next piece of a steering plan: inputs held constant on a grid, and what the model predicts.

    Attributes
    ----------
    t : numpy.ndarray, shape (n + 1,)
        Grid from 0; u[k] is held on [t[k], t[k+1]).
    u : numpy.ndarray, shape (n, 2)
        Inputs, in the system's input units.
    kind : str
        "local" (an iteration to the goal), "waypoint" (an iteration to a waypoint), "global" (a
        system's global phase), "done" (within tol: empty plan), "failed" (no step found: empty plan,
        ``note`` says why).
    size_before : float
        Homogeneous size in (1) of the error relative to ``aim`` before the segment (nan outside the chart).
    predicted : numpy.ndarray
        The state at the end of the segment on the system's model (``system.rollout``).
    size_after : float
        The same size at ``predicted``.
    aim : numpy.ndarray
        What the segment steers to: the goal or a waypoint.
    q : numpy.ndarray, shape (n + 1, len(state))
        The model's states on the grid.
    reach : float or None
        Homogeneous size at which waypoints are placed (pass it to the next ``plan_next``).
    note : str
        Why a segment failed; empty otherwise.
    """

    t: np.ndarray
    u: np.ndarray
    kind: str
    size_before: float
    predicted: np.ndarray
    size_after: float = math.nan
    aim: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    reach: float | None = None
    note: str = ""

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def contraction(self) -> float:
        """size_after / size_before (nan when undefined)."""
        if not (math.isfinite(self.size_before) and self.size_before > 0):
            return math.nan
        return self.size_after / self.size_before


def empty_segment(q, kind: str, aim, *, size=math.nan, reach=None, note: str = "") -> Segment:
    q = np.asarray(q, dtype=float)
    return Segment(t=np.zeros(1), u=np.zeros((0, 2)), kind=kind, size_before=size, predicted=q.copy(),
                   size_after=size, aim=np.asarray(aim, dtype=float), q=q[None, :].copy(), reach=reach, note=note)


def map_at(system, aim) -> LocalMap | None:
    """The LocalMap at ``aim`` (cached per system object and aim), None where it does not exist."""
    aim = np.ascontiguousarray(aim, dtype=float)
    key = (id(system), aim.tobytes())
    with _LOCK:
        hit = _MAPS.get(key)
        if hit is not None and hit[0] is system:
            _MAPS.move_to_end(key)
            return hit[1]
    try:
        lmap = local_map(system, aim)
    except ValueError:
        lmap = None
    with _LOCK:
        _MAPS[key] = (system, lmap)
        while len(_MAPS) > _CACHE_SIZE:
            _MAPS.popitem(last=False)
    return lmap


def error_size(system, lmap: LocalMap | None, q, aim) -> float:
    """Homogeneous size in (1) of the error of q relative to aim (nan outside the chart or the map)."""
    if lmap is None:
        return math.nan
    with np.errstate(all="ignore"):
        xi = lmap.to_xi(system.to_chart(q, aim))
    return homogeneous_size(xi) if np.all(np.isfinite(xi)) else math.nan


def local_iteration(system, q, aim, lmap: LocalMap, dt: float, kind: str = "local") -> Segment | None:
    """One Lafferriere-Sussmann iteration from q to aim (None when the law cannot steer that error)."""
    with np.errstate(all="ignore"):
        xi = lmap.to_xi(system.to_chart(q, aim))
    if not np.all(np.isfinite(xi)):
        return None
    size = homogeneous_size(xi)
    if size == 0.0:
        return None
    try:
        h, v = normal_form_inputs(xi, dt)
    except (RuntimeError, ValueError):  # beyond the law's range, or it did not reach the origin of (1)
        return None
    t = np.concatenate([[0.0], np.cumsum(h)])
    states = system.rollout(q, t, v)
    if not np.all(np.isfinite(states)):
        return None
    return Segment(t=t, u=v, kind=kind, size_before=size, predicted=states[-1],
                   size_after=error_size(system, lmap, states[-1], aim), aim=np.asarray(aim, dtype=float), q=states)


def rollout_segment(system, q, holds, inputs, kind: str, goal, lmap) -> Segment:
    """A Segment of given holds and inputs (a global phase), rolled out on the model."""
    t = np.concatenate([[0.0], np.cumsum(holds)])
    states = system.rollout(q, t, inputs)
    return Segment(t=t, u=np.asarray(inputs, dtype=float).reshape(-1, 2), kind=kind,
                   size_before=error_size(system, lmap, q, goal), predicted=states[-1],
                   size_after=error_size(system, lmap, states[-1], goal), aim=np.asarray(goal, dtype=float), q=states)


__all__ = ["KINDS", "LOCAL_SIZE", "Segment", "empty_segment", "error_size", "local_iteration", "map_at",
           "rollout_segment"]
