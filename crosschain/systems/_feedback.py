"""Steering as a feedback: the next segment of the open-loop method, planned from each measured state.

``Steering(system, q_target)`` is the iterative steering of crosschain.steer closed through the
plant: every call ``next(q_measured)`` plans one step of the method (a local Lafferriere-Sussmann
iteration through (1), or the global phase far from the target) from the state measured at the end
of the last one. The plan is made on a model whose parameters and input gains are estimated from the
segments already run (crosschain.systems._estimate): a plant that differs from the nominal model by a
parameter error eps contracts each segment by ~3 eps only (the weight-3 coordinates of the error scale
like (1 + eps)^3 under the wrong length scale), the estimated model removes that systematic part and
leaves the plant's unmodelled motion and the measurement noise, which set the floor (docs/physics.md).

A run always ends: ``done`` once the measured error is within ``tol`` ("reached"), after
``max_segments`` segments, when the error has not halved over ``patience`` segments ("stalled": the
floor), or when the planner finds no plan ("failed"); ``status`` and ``reason`` say which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.validate import positive_int
from crosschain.systems._estimate import ModelEstimator
from crosschain.systems._iteration import LOCAL_FACTOR, error_size, local_iteration, map_at, path_floor
from crosschain.systems._plan import MIN_REGULARITY, _system_phase, check_options, plan_next
from crosschain.systems._steering import REACH_GROWTH

STALL_FACTOR = 0.5  # "progress": the best error of the last `patience` segments below half the best before
FOLLOWED = 0.5  # a plant followed a segment when it ended within half the predicted motion of the prediction
TERMINAL = ("max_segments", "stalled", "failed")
REFINE_RATIO = 0.1  # a plan the model predicts to contract the error less than 10x is re-planned on a finer grid
LOCAL_RETRY = 20.0  # after a local segment the local iteration is tried again up to this times the local radius
RETRY_CONTRACTION = 0.8  # ... taken when the model predicts this contraction of the error's homogeneous size
# (what a waypoint's iteration must do, crosschain.systems._waypoints.WAYPOINT_CONTRACT)
DT_MIN = 1e-3  # the finest grid tried (~10^4 holds per plan, ~0.5 s to plan; residual ~1e-2 of dt = 1e-2's)


@dataclass
class FeedbackSegment:
    """One segment the feedback planned: its inputs and what it was planned from.

    Attributes
    ----------
    t : numpy.ndarray, shape (n + 1,)
        Grid from 0; u[k] is held on [t[k], t[k+1]).
    u : numpy.ndarray, shape (n, 2)
        The commanded inputs (the plan divided by the estimated input gains).
    kind : str
        ``plan_next``'s: "local" (one iteration through (1) to the target), "waypoint" (to a waypoint
        through the regular set) or "global" (a system's own global phase, the sphere's rolls).
    error : float
        The measured distance to the target it was planned from.
    predicted : numpy.ndarray
        The end state the estimated model predicts (``plan_next``'s prediction).
    estimate : dict
        The parameters and gains of the model it was planned on.
    dt : float
        The grid it was planned on (``Steering.dt`` or finer near the target).
    followed : bool or None
        Whether the plant followed it: the measured end nearer the prediction than FOLLOWED x the
        predicted motion (None until measured).
    """

    t: np.ndarray
    u: np.ndarray
    kind: str
    error: float
    predicted: np.ndarray
    estimate: dict = field(default_factory=dict)
    dt: float = math.nan
    followed: bool | None = None


def _segment(t, u, kind, error, predicted, estimate, dt) -> FeedbackSegment:
    return FeedbackSegment(t=t - t[0], u=u, kind=kind, error=error, predicted=predicted, estimate=estimate, dt=dt)


class Steering:
    """Closed-loop steering of a (2, 3, 5) system to ``q_target``, one re-planned segment per measurement.

    Parameters
    ----------
    system : System
        The planner's model (e.g. ``RollingSphere(radius=0.05)``): the nominal parameters.
    q_target : array_like
        The target state.
    dt : float
        Output grid of the switched law on the unit-size error (as in crosschain.steer).
    tol : float
        Reached when ``system.distance(q_measured, q_target) <= tol``.
    max_segments : int
        Bound on the number of segments planned.
    patience : int
        Stalled when the best measured error of the last ``patience`` segments is not below half the
        best before them (the floor of noise and unmodelled motion).
    estimate : sequence of str or None
        The parameters of ``system.params`` to estimate from the measured motion (None: all of them;
        ``()``: none, plan on the nominal model).
    gains : bool
        Estimate the gain of each input as well.
    strategy : {"auto", "waypoints", "system"}
        The global strategy of ``crosschain.plan_next``.

    Attributes
    ----------
    status : str
        "running", "reached", "stalled", "max_segments" or "failed"; ``reason`` says why in words.
    done : bool
        ``status != "running"``.
    errors : list of float
        The measured distance to the target at each call of ``next``.
    segments : list of FeedbackSegment
        Every segment planned.
    estimate : dict
        The current estimate of the plant's parameters and input gains.

    Raises
    ------
    ValueError
        Naming the argument: not a System, dt or tol outside plan_next's ranges, a bad strategy,
        max_segments or patience not a positive int, an unknown parameter in ``estimate``.

    Examples
    --------
    >>> import numpy as np
    >>> from crosschain import Steering
    >>> from crosschain.systems import RollingSphere
    >>> ball = RollingSphere(radius=1.0)
    >>> plant = RollingSphere(radius=0.97)              # the ball rolls on a 3 % smaller radius
    >>> ctl = Steering(ball, [0, 0, 1, 0, 0, 0], tol=1e-6)
    >>> q = np.array([0.3, -0.2, 0.8, 0.0, 0.6, 0.0])    # 0.3 rho, -0.2 rho, turned 74 deg about y
    >>> while not ctl.done:
    ...     t, u = ctl.next(q)
    ...     q = plant.rollout(q, t, u)[-1] if len(u) else q
    >>> ctl.status, ctl.errors[-1] <= 1e-6, round(ctl.estimate["radius"], 6)
    ('reached', True, 0.97)
    """

    def __init__(self, system, q_target, *, dt: float = 1e-2, tol: float = 1e-8, max_segments: int = 100,
                 patience: int = 6, estimate=None, gains: bool = True, strategy: str = "auto") -> None:
        # plan_next's own checks (a System, dt and tol in its ranges, the strategy), named as there
        self.dt, self.tol, self.strategy, _ = check_options(system, dt, tol, strategy, MIN_REGULARITY)
        self.system = system
        self.q_target = system.state(q_target, "q_target")
        self.max_segments = positive_int(max_segments, "max_segments")
        self.patience = positive_int(patience, "patience")
        names = tuple(system.params) if estimate is None else tuple(estimate)
        if not all(isinstance(n, str) for n in names):
            raise ValueError(f"estimate: expected parameter names, got {estimate!r}")
        self.estimator = ModelEstimator(system, params=names, gains=bool(gains))
        # plan_next's global strategy is waypoints: a system without a global phase of its own, or asked to
        self._waypoints = self.strategy == "waypoints" or _system_phase(system) is None
        self.reset()

    def reset(self) -> None:
        """Start again: no segment, the estimate back to nominal."""
        self.estimator.reset()
        self.errors: list[float] = []
        self.segments: list[FeedbackSegment] = []
        self.status = "running"
        self.reason = ""
        self._pending: tuple[np.ndarray, FeedbackSegment] | None = None
        self._reach: float | None = None

    @property
    def done(self) -> bool:
        """True once the last measurement was within tol, or the run has ended (status says why)."""
        return self.status != "running"

    @property
    def estimate(self) -> dict[str, float]:
        """The current estimate of the plant's parameters and input gains."""
        return self.estimator.values

    def next(self, q_measured) -> tuple[np.ndarray, np.ndarray]:
        """The next segment (t, u) from the measured state; empty (t = [0], u of shape (0, 2)) when done.

        Parameters
        ----------
        q_measured : array_like
            The plant's state at the end of the previous segment (or at the start).

        Returns
        -------
        t : numpy.ndarray, shape (n + 1,)
            From 0; u[k] is held on [t[k], t[k+1]).
        u : numpy.ndarray, shape (n, 2)
        """
        q = self.system.state(q_measured, "q_measured")
        if self._pending is not None:
            q0, seg = self._pending
            self.estimator.update(q0, seg.t, seg.u, q, predicted=seg.predicted)
            seg.followed = self._distance(q, seg.predicted) <= FOLLOWED * self._distance(seg.predicted, q0)
            self._pending = None
        error = self._distance(q, self.q_target)
        self.errors.append(error)
        empty = (np.zeros(1), np.zeros((0, 2)))
        if self.status in TERMINAL:
            return empty
        if error <= self.tol:
            self.status, self.reason = "reached", f"measured error {error:.3g} <= tol {self.tol:.3g}"
            return empty
        if len(self.segments) >= self.max_segments:
            self.status, self.reason = "max_segments", f"{self.max_segments} segments planned, error {error:.3g}"
            return empty
        if self._stalled():
            best = min(self.errors)
            self.status = "stalled"
            self.reason = (f"the error has not fallen below {STALL_FACTOR:g} x {best:.3g} in {self.patience} "
                           "segments: the floor of measurement noise and unmodelled plant motion")
            return empty
        try:
            seg = self._segment(q, error)
        except (RuntimeError, ValueError) as exc:
            self.status, self.reason = "failed", f"no plan from the measured state: {exc}"
            return empty
        if seg is None:
            self.status, self.reason = "stalled", "the estimated model is within tol where the measurement is not"
            return empty
        self.segments.append(seg)
        self._pending = (q, seg)
        self.status, self.reason = "running", ""
        return seg.t.copy(), seg.u.copy()

    def _distance(self, q, q_target) -> float:
        return float(self.system.distance(q, q_target))

    def _segment(self, q: np.ndarray, error: float) -> FeedbackSegment | None:
        """The plan from q on the estimated model; on a finer grid while it would not contract enough.

        The switched law's travel inputs are averaged over holds of dt (unit-size error): the plan
        ends ~dt^2 from the origin in the weight-1 coordinates of (1), which costs ~dt^2 e^(1/3) on
        an error e (a floor ~1e-8 at dt = 1e-2). Near the target the grid is refined by 3 (down to
        DT_MIN) while the model predicts a contraction above REFINE_RATIO and the finer grid halves it.
        """
        model, gains = self.estimator.model(), self.estimator.gains()
        best, dt = None, self.dt
        while True:
            plan = self._plan(model, q, dt)
            if plan.kind == "failed":
                raise RuntimeError(plan.note)
            if not len(plan.u):
                return self._chosen(best)
            # the plant moves as the model under gains * u_cmd = the plan's u: the model's prediction holds
            seg = _segment(plan.t, plan.u / gains, plan.kind, error, plan.predicted, self.estimate, dt)
            ratio = self._distance(plan.predicted, self.q_target) / error
            if best is not None and ratio > 0.5 * best[0]:  # the grid was not what limited it
                return self._chosen(best if best[0] <= ratio else (ratio, seg, plan.reach))
            best = (ratio, seg, plan.reach)
            # a waypoint's or global phase's progress is not the distance to the target: no finer grid
            if plan.kind != "local" or ratio <= REFINE_RATIO or dt / 3 < DT_MIN:
                return self._chosen(best)
            dt /= 3

    def _plan(self, model, q: np.ndarray, dt: float):
        """plan_next's segment; where it would take waypoints, first the local iteration to the target up
        to LOCAL_RETRY x the local radius, taken when the model predicts a contraction by RETRY_CONTRACTION.

        A local segment planned on a model off by eps leaves, of an error of homogeneous size s, a
        weight-3 part ~ eps s, of homogeneous size (eps s)^(1/3): above s itself while s^2 < eps (at
        eps = 5 %, every s below 0.22), so the measured state lands outside the local radius and
        plan_next would take waypoints (a dozen on the trailers) where, once the estimate holds, the
        local iteration contracts again at once.
        """
        if self._waypoints:
            lmap = map_at(model, self.q_target)
            size = math.nan if lmap is None else error_size(model, lmap, q, self.q_target, self.tol)
            local_max = LOCAL_FACTOR * lmap.local_radius if lmap is not None else math.nan
            if local_max < size <= LOCAL_RETRY * local_max:  # within local_max plan_next tries it itself
                seg = local_iteration(model, q, self.q_target, lmap, dt, tol=self.tol,
                                      min_regularity=path_floor(model, q, self.q_target, MIN_REGULARITY))
                if seg is not None and seg.size_after <= RETRY_CONTRACTION * seg.size_before:
                    return seg
        return plan_next(model, q, self.q_target, dt=dt, tol=self.tol, strategy=self.strategy, reach=self._reach)

    def _chosen(self, best) -> FeedbackSegment | None:
        """The segment kept, and the waypoint reach it leaves for the next plan (grown as crosschain.steer does)."""
        if best is None:
            return None
        _, seg, reach = best
        self._reach = None if reach is None else reach * (REACH_GROWTH if seg.kind == "waypoint" else 1.0)
        return seg

    def _stalled(self) -> bool:
        p = self.patience
        if len(self.errors) <= p:
            return False
        # waypoints and global phases advance along their path, not in the distance to the target: while
        # the plant follows them the floor is not judged (max_segments bounds them)
        if any(seg.kind != "local" and seg.followed for seg in self.segments[-p:]):
            return False
        before, recent = min(self.errors[:-p]), min(self.errors[-p:])
        return not recent < STALL_FACTOR * before and math.isfinite(recent)


__all__ = ["FeedbackSegment", "Steering"]
