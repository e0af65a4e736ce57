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
from crosschain.systems._landing import LONGER_MAX, land_plan, sides, sides_length
from crosschain.systems._local_map import LocalMap, local_map
from crosschain.systems._normal_form import PIECES, normal_form_inputs

DEADBAND = 0.1  # components of the error in (1) moving the chart by less than DEADBAND * tol are left
RETRY_CONTRACTION = 0.25  # an iteration contracting less than this tries the balanced input scaling too
MAX_SCALE = 8.0  # bound of that scaling a (and 1 / a)
# a plan refused (its predicted path leaves the regular set) is tried again under these scalings: the loop
# along one input shrinks, e.g. Monge's q -> -1 (at q = -0.37 a waypoint of size 0.57 needs a = 1/2)
REFUSED_SCALES = (0.5, 2.0, 0.25, 4.0)
PREDICTED_SAMPLES = 17  # points of a plan's predicted path whose regularity is checked before the rollout
LOCAL_FACTOR = 1.0  # a local iteration to the goal is tried first up to this times the goal's LocalMap.radius
PATH_FRACTION = 0.05  # a path or plan may not fall below this fraction of its ends' regularity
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


def regularity(system, q) -> float:
    """The system's regularity of q (its ``regularity`` method, else the LocalMap's frame measure)."""
    fn = getattr(system, "regularity", None)
    if fn is not None:
        value = float(fn(np.asarray(q, dtype=float)))
        return value if math.isfinite(value) else 0.0
    lmap = map_at(system, q)
    return 0.0 if lmap is None else lmap.regularity


def path_floor(system, q, aim, min_regularity: float) -> float:
    """The regularity a path or plan from q to aim must keep: PATH_FRACTION of its ends', at least min_regularity."""
    return max(min_regularity, PATH_FRACTION * min(regularity(system, q), regularity(system, aim)))


def error_state(system, lmap: LocalMap, q, aim, tol: float) -> np.ndarray:
    """The error of q relative to aim in (1), its components below the dead band zeroed (nan outside).

    A component whose chart displacement (``lmap.gain``) is below DEADBAND * tol is left alone: in a
    weak direction (a near-singular Hall frame) the rounding of the flow alone gives |xi_5| ~ 1e-12,
    whose homogeneous size 1e-4 would make the law loop on the light coordinates instead of reaching tol.
    """
    with np.errstate(all="ignore"):
        xi = lmap.to_xi(system.to_chart(q, aim))
    if not np.all(np.isfinite(xi)):
        return np.full(5, math.nan)
    return np.where(np.abs(xi) * lmap.gain <= DEADBAND * tol, 0.0, xi)


def error_size(system, lmap: LocalMap | None, q, aim, tol: float = 0.0) -> float:
    """Homogeneous size in (1) of the error of q relative to aim (nan outside the chart or the map)."""
    return math.nan if lmap is None else size_of_error(error_state(system, lmap, q, aim, tol))


def size_of_error(xi) -> float:
    """Homogeneous size of an ``error_state`` (nan where it is: outside the chart or the map)."""
    return homogeneous_size(xi) if np.all(np.isfinite(xi)) else math.nan


def merge_holds(h: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Consecutive holds of the same input as one (the same motion, half the segments of a law's plan)."""
    keep = h > 0
    h, v = h[keep], v[keep]
    if not len(h):
        return h, v
    start = np.concatenate([[True], np.any(v[1:] != v[:-1], axis=1)])
    group = np.cumsum(start) - 1
    return np.bincount(group, weights=h), v[start]


def predicted_path(xi, h: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The states of (1) at the plan's grid, from xi (shape (n + 1, 5)): exact, (1) is affine in a hold's time.

    With u = (a, b) held for h from x: x1 += a h, x2 += b h, x3 += (b x1 - a x2) h,
    x4 += (b x1^2 - a (x3 + x1 x2)) h, x5 += (b (x1 x2 - x3) - a x2^2) h (crosschain.flow_constant_input),
    each increment a function of the lighter coordinates at the hold's start: cumulative sums, lightest first.
    """
    a, b = v[:, 0] * h, v[:, 1] * h

    def run(start, steps):
        return start + np.concatenate([[0.0], np.cumsum(steps)])

    x1, x2 = run(xi[0], a), run(xi[1], b)
    x3 = run(xi[2], b * x1[:-1] - a * x2[:-1])
    x4 = run(xi[3], b * x1[:-1] ** 2 - a * (x3[:-1] + x1[:-1] * x2[:-1]))
    x5 = run(xi[4], b * (x1[:-1] * x2[:-1] - x3[:-1]) - a * x2[:-1] ** 2)
    return np.column_stack([x1, x2, x3, x4, x5])


def regularities(system, states: np.ndarray) -> np.ndarray:
    """``regularity`` of many states (one batched call where the system takes a batch)."""
    fn = getattr(system, "regularity", None)
    if fn is not None:
        try:
            values = np.atleast_1d(np.asarray(fn(states), dtype=float))
        except ValueError:  # a state the system refuses (e.g. a quaternion far from unit norm): not regular
            values = np.array([regularity(system, q) for q in states])
        if values.shape == (len(states),):
            return np.where(np.isfinite(values), values, 0.0)
    return np.array([regularity(system, q) for q in states])


def _predicted_regular(system, aim, lmap: LocalMap, xi, h, v, min_regularity: float) -> bool:
    """Whether the plan's path, predicted on (1) and mapped back, stays in the regular set (sampled).

    (1) under a held input is affine in time, so the plan's states in (1) are exact
    (:func:`predicted_path`); their chart points through the inverse map predict the system's. A plan
    that would run into the singular set is refused here, before a rollout that would grind to a halt there.
    """
    path = predicted_path(xi, h, v)
    picks = np.unique(np.linspace(0, len(h), PREDICTED_SAMPLES, dtype=int))
    with np.errstate(all="ignore"):
        s = lmap.from_xi(path[picks])
        if not np.all(np.isfinite(s)):
            return False
        try:
            states = np.atleast_2d(system.from_chart(s, aim))
        except ValueError:  # a chart point the system cannot map back: leaves the chart
            return False
    return bool(np.all(regularities(system, states) >= min_regularity))


def _law_plan(system, aim, lmap, xi, dt, scale: float, min_regularity: float = 0.0):
    """(t, u) of the law's plan for xi under the input scaling (scale, 1 / scale), or None.

    (1) is invariant under x -> (a x1, b x2, a b x3, a^2 b x4, a b^2 x5), u -> (a u1, b u2): the law
    steers the scaled error and its inputs are scaled back; a = b = 1 is the law's own plan.
    """
    a, b = scale, 1.0 / scale
    weights = np.array([a, b, a * b, a * a * b, a * b * b])
    try:
        h, v = merge_holds(*normal_form_inputs(xi / weights, dt))
    except (RuntimeError, ValueError):  # beyond the law's range, or it did not reach the origin of (1)
        return None
    if min_regularity > 0 and not _predicted_regular(system, aim, lmap, xi / weights, h, v, min_regularity):
        return None
    return np.concatenate([[0.0], np.cumsum(h)]), v * np.array([a, b])


def _rolled(system, q, t, v) -> np.ndarray | None:
    """The plan's states on the model, None where it runs into the singular set."""
    try:
        states = system.rollout(q, t, v)
    except ValueError:  # the plan runs into the singular set, where the fields blow up
        return None
    return states if np.all(np.isfinite(states)) else None


def _landed(system, q, aim, lmap: LocalMap, tol: float, plan, size: float, min_regularity: float):
    """(t, u, states, size after, landed): the plan re-aimed on the system's own motion to end within tol
    of the aim (crosschain.systems._landing), or as it is (rolled out) when it does not land; None
    when it does not land and its own rollout fails.

    The landing is tried first: its own rollout verifies it, so the plan's rollout is needed only when
    it does not land. A plan that does not contract (size after >= ``size``, the size before) may then
    land at any length (not only up to LONGER_MAX times its own) when the landed plan's states keep
    ``min_regularity``: near a weak direction (the small trailer by Sigma) the least-change steps
    lengthen the plan 1.3-6 fold, and a longer plan that ends within tol beats waypoints that barely move.
    """
    if plan is None:
        return None
    t, v = plan
    landing = land_plan(system, q, aim, np.diff(t), v, tol=tol, longer_max=math.inf) if tol > 0 else None
    longer = None  # a landing longer than LONGER_MAX times the seed: only for a plan that does not contract
    if landing is not None and not landing.length <= LONGER_MAX * sides_length(sides(np.diff(t), v, PIECES)):
        longer, landing = landing, None
    if landing is None:
        states = _rolled(system, q, t, v)
        if states is None:
            return None
        size_after = error_size(system, lmap, states[-1], aim, tol)
        if (longer is not None and not size_after < size
                and np.all(regularities(system, longer.states) >= min_regularity)):
            landing = longer
        if landing is None:
            return t, v, states, size_after, False
    states = landing.states
    return (np.concatenate([[0.0], np.cumsum(landing.holds)]), landing.inputs, states,
            error_size(system, lmap, states[-1], aim, tol), True)


def local_iteration(system, q, aim, lmap: LocalMap, dt: float, kind: str = "local", *,
                    tol: float = 0.0, min_regularity: float = 0.0, xi: np.ndarray | None = None) -> Segment | None:
    """One Lafferriere-Sussmann iteration from q to aim (None when the law cannot steer that error).

    The normal form's plan, landed on the system's own motion where it lands (crosschain.systems.
    _landing: re-aimed to end within tol of the aim). When it does not land and contracts by less
    than RETRY_CONTRACTION, the plan of the error scaled so that its two weight-3 components balance
    (|x4| / a^2 b = |x5| / a b^2, a b = 1): near a weak direction (a near-singular Hall frame) that
    halves the contraction ratio typically. The plan ending nearer the aim on the model is kept.
    When both are refused (their paths leave the regular set), the first of REFUSED_SCALES whose
    plan is not. ``xi``: the caller's ``error_state(system, lmap, q, aim, tol)``, when it has it.
    """
    if xi is None:
        xi = error_state(system, lmap, q, aim, tol)
    if not np.all(np.isfinite(xi)):
        return None
    size = homogeneous_size(xi)
    if size == 0.0:
        return None
    best = _landed(system, q, aim, lmap, tol, _law_plan(system, aim, lmap, xi, dt, 1.0, min_regularity),
                   size, min_regularity)
    balance = float(np.clip(math.sqrt(abs(xi[3]) / abs(xi[4])), 1 / MAX_SCALE, MAX_SCALE)) if xi[4] else 1.0
    landed = best is not None and best[4]
    if not landed and (best is None or best[3] > RETRY_CONTRACTION * size) and abs(math.log(balance)) > 0.1:
        other = _landed(system, q, aim, lmap, tol, _law_plan(system, aim, lmap, xi, dt, balance, min_regularity),
                        size, min_regularity)
        if other is not None and (best is None or other[3] < best[3]):
            best = other
    for scale in REFUSED_SCALES if best is None else ():  # refused: the plan's loops leave the regular set
        best = _landed(system, q, aim, lmap, tol, _law_plan(system, aim, lmap, xi, dt, scale, min_regularity),
                       size, min_regularity)
        if best is not None:
            break
    if best is None:
        return None
    t, v, states, size_after, _ = best
    return Segment(t=t, u=v, kind=kind, size_before=size, predicted=states[-1], size_after=size_after,
                   aim=np.asarray(aim, dtype=float), q=states)


def rollout_segment(system, q, holds, inputs, kind: str, goal, lmap, tol: float = 0.0,
                    states: np.ndarray | None = None) -> Segment:
    """A Segment of given holds and inputs (a global phase), rolled out on the model (unless its
    ``states``, the model's rollout from q, are given)."""
    t = np.concatenate([[0.0], np.cumsum(holds)])
    if states is None:
        states = system.rollout(q, t, inputs)
    return Segment(t=t, u=np.asarray(inputs, dtype=float).reshape(-1, 2), kind=kind,
                   size_before=error_size(system, lmap, q, goal, tol), predicted=states[-1],
                   size_after=error_size(system, lmap, states[-1], goal, tol), aim=np.asarray(goal, dtype=float),
                   q=states)


__all__ = ["DEADBAND", "KINDS", "LOCAL_FACTOR", "PATH_FRACTION", "Segment", "empty_segment", "error_size",
           "error_state", "local_iteration", "map_at", "merge_holds", "path_floor", "predicted_path", "regularities",
           "regularity", "rollout_segment"]
