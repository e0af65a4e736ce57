"""The global strategy that needs nothing of the system: waypoints through the regular set.

From a state q far from the goal (the local iteration to the goal does not contract), the path is
the straight line from q to the goal in the chart at the goal (or at q, where the goal's chart
does not hold q); it must stay in the regular set (every sample at least ``min_regularity``). The
waypoint is the farthest point w of the path whose error q - w has homogeneous size in (1), in
w's own LocalMap, at most ``reach``: within the local radius of w. One Lafferriere-Sussmann
iteration to w must contract there by WAYPOINT_CONTRACT on the true model; when it does not,
``reach`` is halved. The next call starts from the new state, so the plan advances along the path
by about ``reach`` a segment; ``steer`` grows ``reach`` again after each success.

Also here: the goal when the target lies on the singular set (``near_singular``), the nearest
regular point within a given distance, found along rays of the chart at the target.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain.systems._iteration import Segment, error_size, local_iteration, map_at

PATH_SAMPLES = 33  # regularity checked at these points of the path (ends included)
BISECTIONS = 12  # placing the waypoint: 2^-12 of the path
HALVINGS = 8  # reach halved at most this often before the strategy gives up
WAYPOINT_CONTRACT = 0.5  # an iteration to a waypoint must halve the error to it
REACH_DEFAULT = 0.5  # homogeneous size of the first waypoint's error (the local iteration tried 1.5 first)
RAY_DIRECTIONS = 16  # near_singular: rays of the chart searched (the 10 axis directions and seeded ones)
RAY_SEED = 20240


def regularity(system, q) -> float:
    """The system's regularity of q (its ``regularity`` method, else the LocalMap's frame measure)."""
    fn = getattr(system, "regularity", None)
    if fn is not None:
        value = float(fn(np.asarray(q, dtype=float)))
        return value if math.isfinite(value) else 0.0
    lmap = map_at(system, q)
    return 0.0 if lmap is None else lmap.regularity


def chart_path(system, q, goal):
    """lambda in [0, 1] -> the state on the straight chart line from q (0) to goal (1), or None."""
    q, goal = np.asarray(q, dtype=float), np.asarray(goal, dtype=float)
    with np.errstate(all="ignore"):
        s0 = system.to_chart(q, goal)
        if np.all(np.isfinite(s0)) and np.allclose(system.to_chart(system.from_chart(s0, goal), goal), s0,
                                                   rtol=1e-9, atol=1e-12):
            return lambda lam: system.from_chart((1.0 - lam) * s0, goal)
        s1 = system.to_chart(goal, q)
        if np.all(np.isfinite(s1)):
            return lambda lam: system.from_chart(lam * s1, q)
    return None


def path_is_regular(system, path, min_regularity: float) -> bool:
    return all(regularity(system, path(lam)) >= min_regularity for lam in np.linspace(0.0, 1.0, PATH_SAMPLES))


def place_waypoint(system, q, path, reach: float):
    """(w, its LocalMap): the farthest point of the path whose error q - w has size <= reach in w's map."""

    def size_to(lam):
        w = path(lam)
        lmap = map_at(system, w)
        return w, lmap, error_size(system, lmap, q, w)

    w, lmap, size = size_to(1.0)
    if lmap is not None and size <= reach:
        return w, lmap
    lo, hi, best = 0.0, 1.0, None
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        w, lmap, size = size_to(mid)
        if lmap is not None and size <= reach:
            lo, best = mid, (w, lmap)
        else:
            hi = mid
    return best if best is not None else (None, None)


def waypoint_segment(system, q, goal, dt: float, *, reach: float | None, min_regularity: float) -> Segment | None:
    """One iteration to a waypoint on the way to goal (None when no waypoint contracts)."""
    path = chart_path(system, q, goal)
    if path is None or not path_is_regular(system, path, min_regularity):
        return None
    r = REACH_DEFAULT if reach is None else float(reach)
    for _ in range(HALVINGS):
        w, lmap = place_waypoint(system, q, path, r)
        if lmap is not None:
            seg = local_iteration(system, q, w, lmap, dt, kind="waypoint")
            if seg is not None and seg.size_after <= WAYPOINT_CONTRACT * seg.size_before:
                seg.reach = r
                return seg
        r *= 0.5
    return None


def nearest_regular(system, q_target, max_distance: float, min_regularity: float) -> np.ndarray | None:
    """The regular point nearest q_target (``system.distance``) found along rays of its chart, or None."""
    qt = np.asarray(q_target, dtype=float)
    rng = np.random.default_rng(RAY_SEED)
    dirs = np.vstack([np.eye(5), -np.eye(5), rng.normal(size=(RAY_DIRECTIONS - 10, 5))])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    best, best_d = None, math.inf
    for d in dirs:
        t, found = 1e-9, None
        while found is None:  # double t until regular or beyond the distance
            q = system.from_chart(t * d, qt)
            if system.distance(q, qt) > min(max_distance, best_d):
                break
            if regularity(system, q) >= min_regularity:
                found = t
            t *= 2.0
        if found is None:
            continue
        lo, hi = found / 2, found
        for _ in range(30):  # the boundary along the ray, to 2^-30 of the last step
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if regularity(system, system.from_chart(mid * d, qt)) >= min_regularity else (mid, hi)
        q = system.from_chart(hi * d, qt)
        dist = system.distance(q, qt)
        if dist <= max_distance and dist < best_d:
            best, best_d = q, dist
    return best


__all__ = ["REACH_DEFAULT", "WAYPOINT_CONTRACT", "chart_path", "nearest_regular", "path_is_regular",
           "place_waypoint", "regularity", "waypoint_segment"]
