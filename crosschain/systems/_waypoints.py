"""The global strategy that needs nothing of the system: waypoints through the regular set.

From a state q far from the goal (the local iteration to the goal does not contract), the path is
the straight line from q to the goal in the chart at the goal (or at q, where the goal's chart
does not hold q); it must stay in the regular set (every sample at least ``min_regularity``). The
waypoint is the farthest point w of the path whose error q - w has homogeneous size in (1), in
w's own LocalMap, at most ``reach``: within the local radius of w. One Lafferriere-Sussmann
iteration to w must contract there by WAYPOINT_CONTRACT on the true model, or land within tol of
w; when it does not, ``reach`` is halved. The next call starts from the new state, so the plan advances along the path
by about ``reach`` a segment; ``steer`` grows ``reach`` again after each success.

Also here: the goal when the target lies on the singular set (``near_singular``), the nearest
regular point within a given distance, found along rays of the chart at the target.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain.systems._iteration import (
    Segment,
    error_size,
    local_iteration,
    map_at,
    path_floor,
    regularities,
    regularity,
)

PATH_SAMPLES = 33  # regularity checked at these points of the path (ends included)
BISECTIONS = 8  # placing the waypoint: to 2^-8 of its distance along the path
MIN_STEP = 2.0**-40  # a waypoint nearer than this fraction of the path: none
HALVINGS = 8  # reach halved at most this often before the strategy gives up
WAYPOINT_CONTRACT = 0.8  # an iteration to a waypoint must contract the error to it (in (1)) by this
REACH_FACTOR = 0.5  # the first waypoint's error: this times the state's local radius
RAY_DIRECTIONS = 16  # near_singular: rays of the chart searched (the 10 axis directions and seeded ones)
RAY_SEED = 20240
ESCAPE_INPUTS = tuple(np.array(u) / np.linalg.norm(u) for u in
                      ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)))
ESCAPE_HOLDS = (0.1, 0.3, 1.0)  # x the distance to the goal (unit inputs: a path of that length)
ESCAPE_SLACK = 1.5  # the escape may end at most this much farther from the goal than it started
START_MAPS = (0.0, 1e-3, 1e-2, 0.05)  # where along the path the step's map is taken, first that exists
NEAR_FRACTION = 0.5  # near_singular: the goal is at least this fraction as regular as the best point within reach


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


def path_is_regular(system, path, floor: float) -> bool:
    """Every sample after the start at least ``floor`` (the start is where the state is: it may lie on the set)."""
    states = np.array([path(lam) for lam in np.linspace(0.0, 1.0, PATH_SAMPLES)[1:]])
    return bool(np.all(regularities(system, states) >= floor))


def place_waypoint(system, q, path, reach: float, lmap_q) -> np.ndarray | None:
    """The farthest point w of the path with error size <= reach, measured in q's own LocalMap.

    The size of w - q in q's map stands for the size of q - w in w's (both are the homogeneous
    distance between the two points, up to terms of higher order), so one map serves the search:
    lambda = 2^-k down to the first that fits, then bisection on [2^-k, 2^-k+1].
    """

    def fits(lam):
        return error_size(system, lmap_q, path(lam), q) <= reach

    if fits(1.0):
        return path(1.0)
    lo = 0.5
    while not fits(lo):
        lo *= 0.5
        if lo < MIN_STEP:
            return None
    hi = 2 * lo
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return path(lo)


def waypoint_segment(system, q, goal, dt: float, *, reach: float | None, min_regularity: float,
                     tol: float = 0.0) -> Segment | None:
    """One iteration to a waypoint on the way to goal (None when no waypoint contracts)."""
    path = chart_path(system, q, goal)
    floor = path_floor(system, q, goal, min_regularity)
    if path is None or not path_is_regular(system, path, floor):
        return None
    # q's own map sizes the step; from a state on the singular set (an aligned trailer), the nearest
    # point of the path that has one
    lmap_q = next((m for m in (map_at(system, path(lam)) for lam in START_MAPS) if m is not None), None)
    if lmap_q is None:
        return None
    r = REACH_FACTOR * lmap_q.local_radius if reach is None else float(reach)
    for _ in range(HALVINGS):
        w = place_waypoint(system, q, path, r, lmap_q)
        lmap = None if w is None else map_at(system, w)
        if lmap is not None:
            seg = local_iteration(system, q, w, lmap, dt, kind="waypoint", tol=tol, min_regularity=floor)
            # landed within tol of w: arrived, whatever the size in w's map reads (a weak direction)
            if seg is not None and (seg.size_after <= WAYPOINT_CONTRACT * seg.size_before
                                    or (tol > 0 and system.distance(seg.predicted, w) <= tol)):
                seg.reach = r
                return seg
        r *= 0.5
    return None


def escape_segment(system, q, goal) -> Segment | None:
    """A straight hold that takes a state on (or next to) the singular set into the regular set.

    There the local radius is 0 (at an aligned trailer the distribution is (2, 3, 4, 5)), so no
    iteration contracts. Of the holds u in {+-e1, +-e2, (+-1, +-1)/sqrt 2} for h in ESCAPE_HOLDS x
    the distance to the goal, the one ending most regular without moving farther than ESCAPE_SLACK x
    that distance from the goal is taken (None when none gains regularity).
    """
    q = np.asarray(q, dtype=float)
    d = system.distance(q, goal)
    start = regularity(system, q)
    best, best_reg = None, start
    for u in ESCAPE_INPUTS:
        for h in d * np.asarray(ESCAPE_HOLDS):
            try:
                end = system.flow(q, u, h)
            except ValueError:  # the hold runs into the singular set where the fields blow up
                continue
            if system.distance(end, goal) > ESCAPE_SLACK * d:
                continue
            reg = regularity(system, end)
            if reg > best_reg:
                best, best_reg = (u, h, end), reg
    if best is None:
        return None
    u, h, end = best
    lmap = map_at(system, goal)
    return Segment(t=np.array([0.0, h]), u=np.asarray(u, dtype=float)[None, :], kind="global",
                   size_before=error_size(system, lmap, q, goal), predicted=end,
                   size_after=error_size(system, lmap, end, goal), aim=np.asarray(goal, dtype=float),
                   q=np.vstack([q, end]))


def _ray_points(system, q_target, max_distance: float):
    """Per ray of the chart at q_target: the parameters t (doubling from 1e-9) up to the distance budget."""
    rng = np.random.default_rng(RAY_SEED)
    dirs = np.vstack([np.eye(5), -np.eye(5), rng.normal(size=(RAY_DIRECTIONS - 10, 5))])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for d in dirs:
        ts, t = [], 1e-9
        while system.distance(system.from_chart(t * d, q_target), q_target) <= max_distance:
            ts.append(t)
            t *= 2.0
        yield d, ts


def nearest_regular(system, q_target, max_distance: float, min_regularity: float) -> np.ndarray | None:
    """The point nearest q_target (``system.distance``, along rays of its chart) that is regular enough.

    Regular enough: regularity >= max(min_regularity, NEAR_FRACTION r_best), r_best the largest
    regularity on the rays within the distance: the nearest point that is about as steerable as
    any within the budget (the local radius shrinks to 0 at the singular set). None when none is.
    """
    qt = np.asarray(q_target, dtype=float)
    rays = [(d, ts, [regularity(system, system.from_chart(t * d, qt)) for t in ts])
            for d, ts in _ray_points(system, qt, max_distance)]
    r_best = max((max(regs) for _, _, regs in rays if regs), default=0.0)
    floor = max(min_regularity, NEAR_FRACTION * r_best)
    best, best_d = None, math.inf
    for d, ts, regs in rays:
        hit = next((k for k, r in enumerate(regs) if r >= floor), None)
        if hit is None or r_best == 0.0:
            continue
        lo, hi = (ts[hit - 1] if hit else 0.0), ts[hit]
        for _ in range(30):  # the first regular enough point along the ray, to 2^-30 of the last step
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if regularity(system, system.from_chart(mid * d, qt)) >= floor else (mid, hi)
        q = system.from_chart(hi * d, qt)
        dist = system.distance(q, qt)
        if dist <= max_distance and dist < best_d:
            best, best_d = q, dist
    return best


__all__ = ["REACH_FACTOR", "WAYPOINT_CONTRACT", "chart_path", "escape_segment", "nearest_regular", "path_is_regular",
           "place_waypoint", "waypoint_segment"]
