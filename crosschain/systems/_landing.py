"""A plan that lands: a seed plan re-aimed and shortened on the true system, verified by its own rollout.

The normal form's shortest plan steers the nilpotent approximation exactly; on the true system it
ends off the target by the approximation error (of higher homogeneous order). Instead of a further
iteration from there (a further plan, a further length), the same plan is re-aimed: its N sides are
the unknowns of the shortest-plan problem on the true system's own motion,

    min 1/2 |d|^2   s.t.   the error of the end state = 0,

solved by the SQP of crosschain.systems._sqp from the seed (a few Newton steps: the seed is a
shortest plan of a close system). The result is a local shortest plan of N pieces of the true
system; it is accepted only when the system's own ``rollout`` of it ends within tol of the target.

The rolling sphere's motion under a constant input is exact (a translation and a rotation about a
horizontal axis), so its end map is exact too: the error state (x - x_t, y - y_t) / rho and
e = q * conj(q_t) obeys the same equations as the state (R -> R R_t^T commutes with
R_dot = [omega]x R), and the end error is ((x - x_t, y - y_t) / rho, the vector part of e), zero
exactly when the ball is on the target (e = +-1 are the same rotation).

The momentum-wheel body's and Monge's end maps are exact in the same way (crosschain.systems.
_exact_maps): both land by the same SQP, from the seed and from the seed landed by least change,
the shorter kept (the second start stops where it joins the first's converged plan).

Any other system of the contract (crosschain.systems.System) lands by Gauss-Newton steps of least
change of the sides: the residual is the chart of the end of the system's own rollout at the aim
(``to_chart``), the Jacobian that of a model, RK4 on the fields in that chart (``casadi_fields``,
SUBSTEPS steps a piece). A model's error only slows the steps (linear convergence at the rate of
that error); the plan is accepted by ``distance`` on the rollout, never by the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from crosschain._model.rotation import quat_conj, quat_mul
from crosschain.systems._chart_model import chart_jacobian, chart_model
from crosschain.systems._exact_maps import body_end_map, body_error_state, monge_end_map
from crosschain.systems._machines import MomentumWheelBody, MongeSystem
from crosschain.systems._normal_form import PIECES, plan_of
from crosschain.systems._sphere import RollingSphere
from crosschain.systems._sphere_hessian import end_hessian, turn
from crosschain.systems._sqp import Bound, EndMap, min_energy

LAND_TOL = 1e-3  # the SQP's tolerance on the end error (radii, radians) relative to tol: the rollout well inside it
LAND_TOL_MIN = 1e-15  # ... and no finer than the rounding of 16 rotations
STATIONARITY = 1e-5  # the length is then within ~1e-10 / kappa (relative) of the local minimum's
MAX_ITER = 60
GN_STEPS = 10  # Gauss-Newton steps of the generic landing (each one rollout and one model Jacobian)
HALVINGS = 4  # a landing step (model or rollout) that does not reduce the end error is halved at most this often
LAND_MARGIN = 1e-3  # the generic landing stops at distance <= LAND_MARGIN tol (else at its best within tol)
MODEL_TOL = 1e-13  # the model's own landing (chart units) before the first rollout
MODEL_TOL_STOP = 1e-6  # ... or where it stops improving, when below this (rounding of the model)
LONGER_MAX = 1.25  # a landed plan longer than this times its seed is refused (a stalled SQP far from the seed)
LONGER_MAX_ROLLS = 2.0  # the same for straight rolls that leave the orientation they change (the SQP's energy cap)


def roll(q, a, b):
    """The sphere's state (error state, radius 1) after rolling by the displacement (a, b): SX, exact.

    A translation by (a, b) and the rotation by |(a, b)| about the horizontal axis (-b, a, 0) / |(a, b)|,
    left-multiplied: (cos(|d|/2), sin(|d|/2) (-b, a, 0) / |d|) * q (RollingSphere.flow at u h = (a, b)).
    """
    r = turn(a, b)
    rw, rx, ry = r[0], r[1], r[2]
    w, x, y, z = q[2], q[3], q[4], q[5]
    return ca.vertcat(q[0] + a, q[1] + b, rw * w - rx * x - ry * y, rw * x + rx * w + ry * z,
                      rw * y - rx * z + ry * w, rw * z + rx * y - ry * x)


@lru_cache(maxsize=8)
def sphere_end_map(pieces: int) -> EndMap:
    """The end error of the sphere (radius 1) after ``pieces`` rolls, from the error state e0 (6,)."""
    e0 = ca.SX.sym("e0", 6)
    d = ca.SX.sym("d", 2 * pieces)
    q = e0
    for k in range(pieces):
        q = roll(q, d[2 * k], d[2 * k + 1])
    return EndMap(e0, d, ca.vertcat(q[0], q[1], q[3], q[4], q[5]), hessian=lambda lam: end_hessian(e0, d, lam))


def error_state(system: RollingSphere, q, q_target) -> np.ndarray:
    """((x - x_t) / rho, (y - y_t) / rho, q * conj(q_t)): the start of the sphere's end map."""
    q, qt = np.asarray(q, dtype=float), np.asarray(q_target, dtype=float)
    return np.concatenate([(q[:2] - qt[:2]) / system.radius, quat_mul(q[2:], quat_conj(qt[2:]))])


def sides(holds, inputs, pieces: int) -> np.ndarray:
    """The plan's displacements h_k u_k as ``pieces`` sides (2 pieces,).

    A plan of at most ``pieces`` pieces is split exactly: each piece into a whole number of equal
    parts, in proportion to its length (largest remainders), so that the seed's motion is unchanged.
    A longer plan is resampled at equal arc length (chords: a seed, no longer exact).
    """
    disp = np.asarray(holds, dtype=float)[:, None] * np.asarray(inputs, dtype=float)
    length = np.hypot(disp[:, 0], disp[:, 1])
    if len(disp) > pieces:
        pts = np.vstack([np.zeros((1, 2)), np.cumsum(disp, axis=0)])
        s = np.concatenate([[0.0], np.cumsum(length)])
        g = np.linspace(0.0, s[-1], pieces + 1)
        verts = np.column_stack([np.interp(g, s, pts[:, 0]), np.interp(g, s, pts[:, 1])])
        return np.diff(verts, axis=0).ravel()
    share = length / length.sum() * pieces
    parts = np.maximum(np.floor(share).astype(int), 1)
    while parts.sum() < pieces:  # largest remainders first
        parts[np.argmax(share - parts)] += 1
    while parts.sum() > pieces:
        parts[np.argmax(np.where(parts > 1, parts - share, -np.inf))] -= 1
    return np.repeat(disp / parts[:, None], parts, axis=0).ravel()


def sides_length(d: np.ndarray) -> float:
    """The length sum_k |d_k| of sides d (2 pieces,): what a landed plan's length is compared with."""
    return float(np.sum(np.hypot(d[0::2], d[1::2])))


@dataclass
class Landing:
    """A landed plan: unit-speed inputs held for ``holds``, its rollout, and how it was found.

    Attributes
    ----------
    holds, inputs : numpy.ndarray, shapes (n,), (n, 2)
    states : numpy.ndarray, shape (n + 1, len(state))
        The system's rollout at the plan's grid; its end is within tol of the aim.
    iterations : int
        SQP iterations (the sphere) or Gauss-Newton steps (other systems).
    shortest : bool
        The plan is a local shortest plan of the system (the SQP converged); else it landed
        from a stall of the SQP or by Gauss-Newton steps from the seed (near it: a shortest plan of
        the nilpotent approximation, changed by the least amount that lands it).
    """

    holds: np.ndarray
    inputs: np.ndarray
    states: np.ndarray
    iterations: int
    shortest: bool

    @property
    def length(self) -> float:
        return plan_length(self.holds, self.inputs)


def plan_length(holds, inputs) -> float:
    """sum_k h_k |u_k|: the length of a plan."""
    return float(np.sum(holds * np.hypot(inputs[:, 0], inputs[:, 1])))


def land_plan(system, q0, aim, holds, inputs, *, tol: float, pieces: int = PIECES,
              longer_max: float = LONGER_MAX) -> Landing | None:
    """The seed plan (holds, inputs) re-aimed on the system (and shortened: the sphere); None when it does not land.

    Parameters
    ----------
    system : RollingSphere or crosschain.systems.System
    q0, aim : numpy.ndarray
        Validated states: the start and where the plan must end.
    holds, inputs : numpy.ndarray, shapes (n,), (n, 2)
        The seed, in the system's input units (its displacements h u are what counts).
    tol : float
        The plan is accepted only when the system's rollout of it ends within tol of the aim (the
        sphere: position error <= tol rho and angle <= tol; others: ``distance`` <= tol), and
        when it is at most ``longer_max`` times as long as the seed.
    pieces : int
        Pieces of the landed plan.
    longer_max : float
        LONGER_MAX for a seed that nearly lands (the normal form's plan); a seed that does not
        (straight rolls that ignore the orientation they change) may need more.

    Returns
    -------
    Landing or None
    """
    d0 = sides(holds, inputs, pieces)
    if not np.all(np.isfinite(d0)) or not d0.any():
        return None
    seed_length = sides_length(d0)
    if isinstance(system, RollingSphere):
        landing = _land_sphere(system, q0, aim, d0, tol)
    elif isinstance(system, MomentumWheelBody):  # exact too, else the generic landing
        landing = _land_body(system, q0, aim, d0, tol) or land_chart(system, q0, aim, d0, tol)
    elif isinstance(system, MongeSystem):
        landing = _land_monge(system, q0, aim, d0, tol) or land_chart(system, q0, aim, d0, tol)
    else:
        landing = land_chart(system, q0, aim, d0, tol)
    if landing is None or not landing.length <= longer_max * seed_length:
        return None
    return landing


def _land_exact(system, q0, end_map: EndMap, start, d0, scale: float, within) -> Landing | None:
    """The SQP on an exact end map from d0 / scale; the plan when its rollout from q0 is ``within`` tol."""
    plan = _exact_plan(end_map, start, d0, scale, within)
    return None if plan is None else _verified(system, q0, plan, within)


def _exact_plan(end_map: EndMap, start, d0, scale: float, within, join=None):
    """(holds, inputs, shot) of the SQP from d0 / scale when it lands on the end map, else None (no rollout yet;
    None too when it joins ``join``, another start's converged sides)."""
    shot = min_energy(end_map, start, d0 / scale, tol=within.land_tol, max_iter=MAX_ITER, stationarity=STATIONARITY,
                      join=join)
    if not shot.landed:
        return None
    h, u = plan_of(shot.d, scale)
    return h, u, shot


def _verified(system, q0, plan, within) -> Landing | None:
    """The landing of an ``_exact_plan`` when the system's own rollout of it ends ``within`` tol, else None."""
    h, u, shot = plan
    states = system.rollout(q0, np.concatenate([[0.0], np.cumsum(h)]), u)
    if not within(states[-1]):
        return None
    return Landing(h, u, states, shot.iterations, shot.converged)


class _Within:
    """Whether an end state is within tol of the aim (``distance``, or the sphere's two errors)."""

    def __init__(self, system, aim, tol: float) -> None:
        self.system, self.aim, self.tol = system, aim, tol
        self.land_tol = max(LAND_TOL * tol, LAND_TOL_MIN)

    def __call__(self, end) -> bool:
        if isinstance(self.system, RollingSphere):
            pos, ang = self.system.errors(end, self.aim)
            return bool(pos <= self.tol and ang <= self.tol and math.isfinite(pos))
        return bool(float(self.system.distance(end, self.aim)) <= self.tol)


def _land_sphere(system: RollingSphere, q0, aim, d0, tol: float) -> Landing | None:
    return _land_exact(system, q0, sphere_end_map(len(d0) // 2), error_state(system, q0, aim), d0, system.radius,
                       _Within(system, aim, tol))


def _land_body(system, q0, aim, d0, tol: float) -> Landing | None:
    return _land_two_starts(system, q0, body_end_map(system, len(d0) // 2), body_error_state(q0, aim), d0,
                            _Within(system, aim, tol))


def _land_monge(system, q0, aim, d0, tol: float) -> Landing | None:
    start = np.concatenate([np.asarray(q0, dtype=float), np.asarray(aim, dtype=float)])
    return _land_two_starts(system, q0, monge_end_map(system, len(d0) // 2), start, d0, _Within(system, aim, tol))


def _land_two_starts(system, q0, end_map: EndMap, start, d0, within) -> Landing | None:
    """The SQP from the seed and from the seed first landed by least change (the generic landing's basin),
    the shorter kept: from a far seed either may end in the longer local minimum (on 200 seeded pairs of the
    body's sweep, each alone is > 1 % longer than the other on ~1 in 6). The second start stops where it joins
    the first's converged plan (``min_energy``'s ``join``): the same local minimum, its length to ~1e-8."""
    first = _exact_plan(end_map, start, d0, 1.0, within)
    least = _land_model(lambda _s0, _aim, d: end_map.jacobian(start, d), None, None, np.array(d0, dtype=float))
    if least is None:
        return _shortest_verified(system, q0, [first], within)
    join = first[2].d if first is not None and first[2].converged else None
    landing = _shortest_verified(system, q0, [first, _exact_plan(end_map, start, least[0], 1.0, within, join)],
                                 within)
    if landing is None and join is not None:  # the first's rollout missed tol: the second start on its own
        landing = _shortest_verified(system, q0, [_exact_plan(end_map, start, least[0], 1.0, within)], within)
    return landing


def _shortest_verified(system, q0, plans, within) -> Landing | None:
    """The shortest of the ``_exact_plan``s (None: not landed) whose rollout ends within tol (shortest rolled first)."""
    for plan in sorted((p for p in plans if p is not None), key=lambda p: plan_length(p[0], p[1])):
        landing = _verified(system, q0, plan, within)
        if landing is not None:
            return landing
    return None


def land_chart(system, q0, aim, d0, tol: float) -> Landing | None:
    """Gauss-Newton on the system's rollout, with the Jacobian of the RK4 model in the chart at the aim.

    The model lands the plan first (CasADi only: a rollout may cost far more than the model), then
    each step is one rollout: its chart residual corrected with the model's Jacobian (the model's
    error sets the rate); a step that does not bring the rollout nearer is halved (HALVINGS times).
    """
    jac = _bound_jacobian(system, len(d0) // 2)
    s0 = np.asarray(system.to_chart(q0, aim), dtype=float)
    landed = _land_model(jac, s0, aim, np.array(d0, dtype=float))
    if landed is None:
        return None
    d, J = landed  # the model's Jacobian at d: the first Gauss-Newton step's
    best, kept, d_kept, step, halved = math.inf, None, d, None, 0
    for k in range(GN_STEPS + 1 + HALVINGS):
        h, u = plan_of(d)
        try:
            states = system.rollout(q0, np.concatenate([[0.0], np.cumsum(h)]), u)
            dist = float(system.distance(states[-1], aim))
        except ValueError:  # the plan runs into the singular set
            dist = math.inf
        if not math.isfinite(dist) or dist >= best:  # no progress: the step overshoots, or at the model's rounding
            if step is None or halved >= HALVINGS or best <= tol:  # within tol already: no rollouts to spare
                break
            step, halved = 0.5 * step, halved + 1
            d = d_kept + step
            continue
        best, kept, d_kept, halved = dist, Landing(h, u, states, k, False), d, 0
        if dist <= LAND_MARGIN * tol:
            break
        F = np.asarray(system.to_chart(states[-1], aim), dtype=float)
        d = _gauss_newton(d, jac(s0, aim, d)[1] if J is None else J, F)
        J = None
        if d is None:
            break
        step = d - d_kept
    # the nearest rollout, when within tol: near a weak direction (an ill-conditioned Hall frame) the
    # steps stall at the model's rounding (~2e-11 at the trailer's regularity 5e-3) above LAND_MARGIN tol
    return kept if best <= tol else None


def _gauss_newton(d, J, F) -> np.ndarray | None:
    """The least-change step d - J^T (J J^T)^-1 F, None where the model's Jacobian or the step is not finite."""
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(F))):
        return None
    with np.errstate(all="ignore"):
        JJ = J @ J.T  # overflows where the model blows up (a plan through the singular set)
        if not np.all(np.isfinite(JJ)):
            return None
        try:
            step = J.T @ np.linalg.lstsq(JJ, F, rcond=None)[0]
        except np.linalg.LinAlgError:  # an ill-conditioned model far from the aim
            return None
    return d - step if np.all(np.isfinite(step)) else None


def _bound_jacobian(system, pieces: int):
    """``chart_jacobian`` called into NumPy buffers (half the cost of a call on small models): (s_end, J), fresh."""
    fn = chart_jacobian(system, pieces)
    bound = Bound(fn, [np.zeros(fn.numel_in(i)) for i in range(3)])

    def jac(s0, aim, d) -> tuple[np.ndarray, np.ndarray]:
        s_end, Jt = bound(s0, np.ravel(aim), d)
        return s_end.ravel().copy(), Jt.T.copy()  # column-major buffers: Jt is J^T

    return jac


def _land_model(jac, s0, aim, d) -> tuple[np.ndarray, np.ndarray | None] | None:
    """Gauss-Newton steps on the model alone until its end is on the aim to MODEL_TOL (None: it diverges).

    A step that does not reduce the end error is halved (up to HALVINGS times) before the steps stop:
    near a weak direction (J's smallest singular value ~1e-9) a full step overshoots. Returns d and
    the model's Jacobian there (None when it was not kept).
    """
    best, kept, J_kept, step, halved = math.inf, d, None, None, 0
    for _ in range(GN_STEPS + HALVINGS):
        s_end, J = jac(s0, aim, d)
        r = float(np.abs(s_end).max())
        if not math.isfinite(r) or r >= best:
            if step is None or halved >= HALVINGS:
                return (kept, J_kept) if best < MODEL_TOL_STOP else None
            step, halved = 0.5 * step, halved + 1
            d = kept + step
            continue
        if r <= MODEL_TOL:
            return d, J
        best, kept, J_kept, halved = r, d, J, 0
        d = _gauss_newton(d, J, s_end.ravel())
        if d is None:
            return (kept, J_kept) if best < MODEL_TOL_STOP else None
        step = d - kept
    return kept, J_kept


__all__ = ["LONGER_MAX", "LONGER_MAX_ROLLS", "Landing", "chart_jacobian", "chart_model", "error_state", "land_chart",
           "land_plan", "roll", "sides", "sides_length", "sphere_end_map"]
