"""Steer any (2, 3, 5) system through the normal form (1): ``steer`` is a loop over ``plan_next``.

Each step is a segment of ``plan_next`` (crosschain.systems._plan): a Lafferriere-Sussmann
iteration to the goal through its nilpotent approximation mapped onto (1) (numerically, from the
fields' jets: crosschain.systems._local_map), an iteration to a waypoint through the regular set,
or a system's own global phase. Each iteration is the normal form's shortest plan, landed on the
system's own motion (crosschain.systems._landing). The segments are applied to the system's model
(its flow), so the result's ``reached`` is measured there, against ``system.distance``;
``refine=True`` then polishes the whole plan with IPOPT (crosschain.systems._refine).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.validate import flag, positive, positive_int
from crosschain.systems._plan import MIN_REGULARITY, check_options, next_segment, resolve_goal
from crosschain.systems._refine import Refined, refine_plan
from crosschain.systems._sphere import RollingSphere

MAX_ITERATIONS = 200  # segments of one plan: local iterations (~6-10) plus waypoints on a long path
REACH_GROWTH = 1.25  # after a waypoint that contracted, the next one is placed this much farther


@dataclass
class SteerResult:
    """A plan that steers a system: inputs held constant on a grid, and what they do on its model.

    Attributes
    ----------
    t : numpy.ndarray, shape (n + 1,)
        Grid; u[k] is held on [t[k], t[k+1]).
    u : numpy.ndarray, shape (n, 2)
        Inputs (the sphere: velocity of the contact point).
    q : numpy.ndarray, shape (n + 1, len(state))
        States of the model at the grid.
    errors : numpy.ndarray, shape (m + 1, k)
        Before the first and after each of the m segments: the sphere's (position error / rho,
        rotation angle of R R_target^T); other systems' ``system.distance`` to the goal (k = 1).
    sizes : numpy.ndarray, shape (m + 1,)
        Homogeneous size of the error to the goal in the coordinates of (1) (nan outside the chart).
    phases : list of str
        The kind of each segment: "local", "waypoint" or "global"; a last "refine" when the
        polished plan replaced them (``refinement``).
    reached : bool
        ``system.distance(q[-1], goal) <= tol`` (the sphere: position error <= tol rho and angle <= tol).
    position_error, angle_error : float
        The sphere's final errors (length units, radians); nan for other systems.
    q0, q_target : numpy.ndarray
    radius : float
        The sphere's radius (nan for other systems).
    tol, dt : float
    iteration_index : numpy.ndarray of int, shape (n,)
        The segment (index into ``phases``) each grid interval belongs to.
    refinement : Refined or None
        With ``refine=True`` and a plan that reached: the plan before the polish, both lengths,
        and whether the polished plan (phase "refine") replaced it.
    system : object
        The system steered.
    goal : numpy.ndarray
        Where the plan ends: q_target, or the nearest regular point (``near_singular``).
    note : str
        Why the goal is not q_target, or why the plan stopped short; empty otherwise.
    distances : numpy.ndarray, shape (m + 1,)
        ``system.distance`` to the goal before and after each segment.
    segments : list of Segment
        The segments of ``plan_next`` (their sizes relative to their own aims).
    """

    t: np.ndarray
    u: np.ndarray
    q: np.ndarray
    errors: np.ndarray
    sizes: np.ndarray
    phases: list[str]
    reached: bool
    position_error: float
    angle_error: float
    q0: np.ndarray
    q_target: np.ndarray
    radius: float
    tol: float
    dt: float
    iteration_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    system: object = None
    goal: np.ndarray | None = None
    note: str = ""
    distances: np.ndarray = field(default_factory=lambda: np.zeros(0))
    segments: list = field(default_factory=list)
    refinement: Refined | None = None

    @property
    def iterations(self) -> int:
        """Number of Lafferriere-Sussmann iterations (to the goal and to waypoints)."""
        return sum(p in ("local", "waypoint") for p in self.phases)

    @property
    def time(self) -> float:
        """Duration of the plan."""
        return float(self.t[-1] - self.t[0])

    @property
    def path_length(self) -> float:
        """sum |u[k]| (t[k+1] - t[k]): the length in the metric that makes the two fields orthonormal."""
        return float(np.sum(np.hypot(self.u[:, 0], self.u[:, 1]) * np.diff(self.t)))

    @property
    def rolled_distance(self) -> float:
        """The sphere's contact path length (= ``path_length``)."""
        return self.path_length

    @property
    def contraction(self) -> np.ndarray:
        """size after / size before of each iteration, each relative to its own aim (goal or waypoint)."""
        return np.array([s.contraction for s in self.segments if s.kind in ("local", "waypoint")])

    def states_at(self, times) -> np.ndarray:
        """States of the model at ``times`` (the constant-input flow from the last grid point)."""
        times = np.asarray(times, dtype=float)
        if not len(self.u):
            return np.broadcast_to(self.q[0], (times.size, self.q.shape[1])).copy()
        system = self.system if self.system is not None else RollingSphere(radius=self.radius)
        idx = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.u) - 1)
        return np.array([system.flow(self.q[i], self.u[i], s - self.t[i]) for i, s in zip(idx, times, strict=True)])

    def plot(self, **kwargs):
        """The sphere's contact path, inputs and the error against iteration (crosschain._plotting, lazily)."""
        from crosschain._plotting.sphere import plot_steer

        return plot_steer(self, **kwargs)


def _errors(system, q, goal) -> tuple[float, ...]:
    if isinstance(system, RollingSphere):
        return system.errors(q, goal)
    return (float(system.distance(q, goal)),)


def steer(system, q0, q_target, *, dt: float = 1e-2, tol: float = 1e-8, max_iterations: int = MAX_ITERATIONS,
          strategy: str = "auto", near_singular: float | None = None,
          min_regularity: float = MIN_REGULARITY, refine: bool = False) -> SteerResult:
    """Steer a (2, 3, 5) system from q0 to q_target (iterative steering through (1)).

    Parameters
    ----------
    system : crosschain.systems.System
        Any system of the contract: ``RollingSphere`` and the other built-ins, or the user's own.
    q0, q_target : array_like
        States (the sphere: (x, y, qw, qx, qy, qz), the quaternions of unit norm within 1e-3).
    dt : float
        Output grid of the switched law on the dilated error (homogeneous size 1): the travel
        inputs are averaged over holds of at most dt times the size of the error; in [1e-5, 0.1].
    tol : float
        Reached when ``system.distance(q, goal) <= tol`` (the sphere: position error <= tol rho
        and the angle of R R_target^T <= tol); in [1e-14, 0.1].
    max_iterations : int
        Bound on the number of segments (local, waypoint and global).
    strategy : {"auto", "waypoints", "system"}
        The global strategy far from the goal (see :func:`plan_next`).
    near_singular : float, optional
        A q_target on the singular set: stop at the nearest regular point within this distance
        (the result's ``goal`` and ``note`` say so) instead of raising.
    min_regularity : float
        The regular set: ``system.regularity(q) >= min_regularity`` (default: off the singular set);
        with ``near_singular``, raise it to stop farther from the set.
    refine : bool
        Polish the plan that reached with IPOPT on the system's own kinematics (exact for the
        sphere and the body; the RK4 model in the chart, then landed on the system's rollout for the others),
        kept only when its replay is within tol and it is shorter (``SteerResult.refinement``).

    Returns
    -------
    SteerResult

    Raises
    ------
    ValueError
        On a system without the System interface, bad states, dt, tol or strategy, or a target
        on the singular set (naming the set) without ``near_singular``.
    """
    dt, tol, strategy, min_regularity = check_options(system, dt, tol, strategy, min_regularity)
    q0 = system.state(q0, "q0")
    qt = system.state(q_target, "q_target")
    if near_singular is not None:
        near_singular = positive(near_singular, "near_singular")
    max_iterations = positive_int(max_iterations, "max_iterations")
    refine = flag(refine, "refine")
    goal, note = resolve_goal(system, qt, near_singular, min_regularity)

    segments, reach, q = [], None, q0
    for _ in range(max_iterations):
        seg = next_segment(system, q, goal, dt=dt, tol=tol, strategy=strategy, min_regularity=min_regularity,
                           reach=reach)
        if seg.kind in ("done", "failed"):
            note = "; ".join(filter(None, [note, seg.note]))
            break
        segments.append(seg)
        q = seg.predicted
        reach = None if seg.reach is None else seg.reach * (REACH_GROWTH if seg.kind == "waypoint" else 1.0)
    result = _result(system, q0, qt, goal, segments, tol=tol, dt=dt, note=note)
    return _refined(system, result) if refine and result.reached and len(result.u) else result


def _refined(system, result: SteerResult) -> SteerResult:
    """The result with its plan polished (one more phase, "refine") when the polish is accepted."""
    from crosschain.systems._iteration import error_size, map_at

    refinement = refine_plan(system, result.q0, result.goal, np.diff(result.t), result.u, tol=result.tol)
    result.refinement = refinement
    if not refinement.accepted:
        return result
    end = refinement.states[-1]
    result.t = np.concatenate([[0.0], np.cumsum(refinement.holds)])
    result.u, result.q = refinement.inputs, refinement.states
    result.phases = [*result.phases, "refine"]
    result.iteration_index = np.full(len(refinement.holds), len(result.phases) - 1)
    result.errors = np.vstack([result.errors, _errors(system, end, result.goal)])
    result.distances = np.append(result.distances, float(system.distance(end, result.goal)))
    result.sizes = np.append(result.sizes, error_size(system, map_at(system, result.goal), end, result.goal,
                                                      result.tol))
    result.reached = bool(result.distances[-1] <= result.tol)
    if isinstance(system, RollingSphere):
        result.position_error, result.angle_error = result.errors[-1, 0] * system.radius, result.errors[-1, 1]
    return result


def _result(system, q0, qt, goal, segments, *, tol, dt, note) -> SteerResult:
    from crosschain.systems._iteration import map_at

    lmap = map_at(system, goal)
    holds = [np.diff(s.t) for s in segments]
    h_all = np.concatenate(holds) if holds else np.zeros(0)
    states = [q0[None, :]] + [s.q[1:] for s in segments]
    ends = [q0] + [s.predicted for s in segments]
    errors = np.array([_errors(system, e, goal) for e in ends])
    sphere = isinstance(system, RollingSphere)
    distances = np.array([float(system.distance(e, goal)) for e in ends]) if sphere else errors[:, 0].copy()
    rho = system.radius if sphere else math.nan
    return SteerResult(
        t=np.concatenate([[0.0], np.cumsum(h_all)]),
        u=np.concatenate([s.u for s in segments]) if segments else np.zeros((0, 2)),
        q=np.concatenate(states), errors=errors,
        sizes=_sizes(system, lmap, q0, goal, segments, tol), phases=[s.kind for s in segments],
        reached=bool(distances[-1] <= tol), position_error=errors[-1, 0] * rho if sphere else math.nan,
        angle_error=errors[-1, 1] if sphere else math.nan, q0=q0, q_target=qt, radius=rho, tol=tol, dt=dt,
        iteration_index=np.repeat(np.arange(len(holds)), [len(x) for x in holds]).astype(int), system=system,
        goal=goal, note=note, distances=distances, segments=segments)


def _sizes(system, lmap, q0, goal, segments, tol: float) -> np.ndarray:
    """The error sizes at q0 and at each segment's end relative to the goal: a local iteration's own (its
    aim is the goal, its sizes those of ``error_size`` at the same tol), the others' computed."""
    from crosschain.systems._iteration import error_size

    def own(seg) -> bool:
        return seg.kind == "local" and np.array_equal(seg.aim, goal)

    first = segments[0].size_before if segments and own(segments[0]) else error_size(system, lmap, q0, goal, tol)
    return np.array([first] + [s.size_after if own(s) else error_size(system, lmap, s.predicted, goal, tol)
                               for s in segments])


__all__ = ["SteerResult", "steer"]
