"""``plan_next``: the next segment of a steering plan from a (measured) state, for any (2, 3, 5) system.

In order: within ``tol`` of the goal, nothing ("done"); a local Lafferriere-Sussmann iteration to
the goal when its error is within the goal's local radius in (1) (LOCAL_FACTOR times LocalMap.radius,
the scale of the 2-jet's terms beyond the approximation) and the iteration contracts on the model
or its plan lands within tol ("local"), or, beyond that radius and without a global phase of the
system's own, when the iteration lands on the goal (its plan re-aimed on the system's motion ends within tol); else the
global strategy: the system's own global phase (``strategy="system"``, or
"auto" for a system that has one: the sphere's Euler rolls), or a waypoint through the regular set
(``strategy="waypoints"``, or "auto" for every other system). Between a non-contracting local
iteration and the system's global phase, the one ending nearer the goal is taken.

A target on the singular set (regularity below ``min_regularity``) is a ValueError naming the set,
or, with ``near_singular=distance``, the goal is the nearest regular point within that distance.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._core.validate import choice, positive
from crosschain.systems._iteration import (
    LOCAL_FACTOR,
    Segment,
    empty_segment,
    error_state,
    local_iteration,
    map_at,
    path_floor,
    regularity,
    rollout_segment,
    size_of_error,
)
from crosschain.systems._waypoints import escape_segment, nearest_regular, waypoint_segment

DT_RANGE = (1e-5, 0.1)  # finer: millions of segments; coarser: the travel average spans a quarter loop
TOL_RANGE = (1e-14, 0.1)  # below: rounding of the exact flow; above: not steering
MIN_REGULARITY = 1e-14  # the singular set: system.regularity is 0 there (rounding: ~1e-17), > 1e-10 off it
STRATEGIES = ("auto", "waypoints", "system")
ESCAPE_RADIUS = 0.01  # a state whose local radius is below this fraction of the goal's is next to the singular set
REQUIRED = ("state", "to_chart", "from_chart", "casadi_fields", "rollout", "distance")


def _system_phase(system, tol: float = 0.0):
    """The system's own global phase ``(q, goal) -> (holds, inputs)``, or None (the sphere's lands within tol)."""
    from crosschain.systems._sphere import RollingSphere

    if isinstance(system, RollingSphere):
        from crosschain.systems._sphere_rolls import sphere_phase

        return lambda q, goal: sphere_phase(system, q, goal, tol)
    return getattr(system, "global_phase", None)


def check_options(system, dt, tol, strategy, min_regularity) -> tuple[float, float, str, float]:
    """Validated (dt, tol, strategy, min_regularity); ValueError naming the argument."""
    missing = [m for m in REQUIRED if not callable(getattr(system, m, None))]
    if missing:
        raise ValueError(f"system: expected a crosschain.systems System (with {', '.join(REQUIRED)}), "
                         f"got {type(system).__name__} without {', '.join(missing)}")
    dt = positive(dt, "dt")
    if not DT_RANGE[0] <= dt <= DT_RANGE[1]:
        raise ValueError(f"dt: must be in [{DT_RANGE[0]:g}, {DT_RANGE[1]:g}] (hold on the unit-size error), got {dt:g}")
    tol = positive(tol, "tol")
    if not TOL_RANGE[0] <= tol <= TOL_RANGE[1]:
        raise ValueError(f"tol: must be in [{TOL_RANGE[0]:g}, {TOL_RANGE[1]:g}], got {tol:g}")
    strategy = choice(strategy, "strategy", STRATEGIES)
    if strategy == "system" and _system_phase(system) is None:
        raise ValueError(f"strategy: {type(system).__name__} has no global phase of its own; use 'waypoints'")
    min_regularity = positive(min_regularity, "min_regularity")
    return dt, tol, strategy, min_regularity


def resolve_goal(system, q_target, near_singular, min_regularity: float) -> tuple[np.ndarray, str]:
    """(goal, note): q_target itself when regular, else the nearest regular point (``near_singular``)."""
    reg = regularity(system, q_target)
    if reg >= min_regularity:
        return q_target, ""
    where = getattr(system, "singular_set", "the singular set")
    if near_singular is None:
        raise ValueError(f"q_target: on the singular set {where} (regularity {reg:.3g} < min_regularity "
                         f"{min_regularity:g}); pass near_singular=distance to stop at the nearest regular point")
    budget = positive(near_singular, "near_singular")
    goal = nearest_regular(system, q_target, budget, min_regularity)
    if goal is None:
        raise ValueError(f"near_singular: no regular point (regularity >= {min_regularity:g}) within distance "
                         f"{budget:g} of q_target, which is on the singular set {where}")
    d = system.distance(goal, q_target)
    return goal, (f"q_target is on the singular set {where} (regularity {reg:.3g}); the plan stops at the nearest "
                  f"regular point found, at distance {d:.3g}")


def next_segment(system, q, goal, *, dt: float, tol: float, strategy: str, min_regularity: float,
                 reach: float | None) -> Segment:
    """plan_next on validated arguments and a regular goal."""
    if system.distance(q, goal) <= tol:
        return empty_segment(q, "done", goal, reach=reach)
    lmap = map_at(system, goal)
    xi = None if lmap is None else error_state(system, lmap, q, goal, tol)  # error_size's, kept for the iteration
    size = math.nan if xi is None else size_of_error(xi)
    candidate = None
    local_max = math.inf if lmap is None else LOCAL_FACTOR * lmap.local_radius
    floor = path_floor(system, q, goal, min_regularity)
    phase = _system_phase(system, tol) if strategy in ("auto", "system") else None
    if math.isfinite(size) and size <= (local_max if reach is None else min(local_max, 2 * reach)):
        candidate = local_iteration(system, q, goal, lmap, dt, tol=tol, min_regularity=floor, xi=xi)
        # a landed plan ends within tol even where its size in (1) does not shrink: near a weak direction
        # (an ill-conditioned Hall frame) a chart error of 2e-11 reads as a size of 4e-3 through the map
        if candidate is not None and (candidate.size_after < candidate.size_before
                                      or system.distance(candidate.predicted, goal) <= tol):
            candidate.reach = reach
            return candidate
    elif math.isfinite(size) and phase is None and lmap is not None:
        # beyond the local radius the normal form's plan may still land on the goal (the landing corrects
        # the approximation's error): one landed iteration is shorter and cheaper than waypoints
        landed = local_iteration(system, q, goal, lmap, dt, tol=tol, min_regularity=floor, xi=xi)
        if landed is not None and system.distance(landed.predicted, goal) <= tol:
            landed.reach = reach
            return landed
    if phase is not None:
        holds, inputs, *rolled = phase(q, goal)  # the sphere's landed rolls come with their rollout
        seg = rollout_segment(system, q, holds, inputs, "global", goal, lmap, tol, states=rolled[0] if rolled else None)
        seg.reach = reach
        if candidate is None or system.distance(seg.predicted, goal) <= system.distance(candidate.predicted, goal):
            return seg
        return candidate
    seg = waypoint_segment(system, q, goal, dt, reach=reach, min_regularity=min_regularity, tol=tol)
    if seg is not None:
        return seg
    lmap_q = map_at(system, q)
    if lmap_q is None or (lmap is not None and lmap_q.local_radius < ESCAPE_RADIUS * lmap.local_radius):
        seg = escape_segment(system, q, goal)  # on or next to the singular set: into the regular set first
        if seg is not None:
            seg.reach = None
            return seg
    return empty_segment(q, "failed", goal, size=size, reach=reach,
                         note="no local iteration contracts and no waypoint of the straight chart path through the "
                              f"regular set (regularity >= {min_regularity:g}) does")


def plan_next(system, q, q_target, *, dt: float = 1e-2, tol: float = 1e-8, strategy: str = "auto",
              near_singular: float | None = None, min_regularity: float = MIN_REGULARITY,
              reach: float | None = None) -> Segment:
    """The next segment of the plan from a (measured) state q to q_target.

    Parameters
    ----------
    system : crosschain.systems.System
        Any (2, 3, 5) system of the contract (``RollingSphere`` and the other built-ins).
    q, q_target : array_like
        States (``system.state`` validates them, naming the argument).
    dt : float
        Output grid of the switched law on the dilated error (homogeneous size 1), in [1e-5, 0.1].
    tol : float
        Done when ``system.distance(q, goal) <= tol``; in [1e-14, 0.1].
    strategy : {"auto", "waypoints", "system"}
        The global strategy: waypoints through the regular set, the system's own global phase,
        or "auto" (the system's own when it has one).
    near_singular : float, optional
        When q_target is on the singular set, stop at the nearest regular point within this
        distance (``system.distance``) instead of raising.
    min_regularity : float
        The regular set: ``system.regularity(q) >= min_regularity`` (default: off the singular set,
        where the regularity is 0); a path or plan also keeps 5 % of its ends' regularity.
    reach : float, optional
        Homogeneous size at which the next waypoint is placed (the previous segment's ``reach``);
        default: half the local radius at q.

    Returns
    -------
    Segment

    Raises
    ------
    ValueError
        Bad arguments, or a target on the singular set (naming it) without ``near_singular``.
    """
    dt, tol, strategy, min_regularity = check_options(system, dt, tol, strategy, min_regularity)
    q = system.state(q, "q")
    goal, _note = resolve_goal(system, system.state(q_target, "q_target"), near_singular, min_regularity)
    if reach is not None:
        reach = positive(reach, "reach")
    return next_segment(system, q, goal, dt=dt, tol=tol, strategy=strategy, min_regularity=min_regularity,
                        reach=reach)


__all__ = ["DT_RANGE", "MIN_REGULARITY", "STRATEGIES", "TOL_RANGE", "check_options", "next_segment", "plan_next",
           "resolve_goal"]
