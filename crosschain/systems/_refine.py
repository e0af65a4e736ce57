"""steer(..., refine=True): a plan polished by IPOPT on the true system, verified by its own rollout.

The plan is split into ``intervals`` pieces (exactly: each piece into whole parts, so the start is
the plan itself), and IPOPT solves min 1/2 |d|^2 s.t. the end error = 0 from there: on the sphere's
and the body's exact motion (crosschain.systems._landing, _exact_maps); for any other system on the
RK4 model in the chart at the goal (limited-memory Hessian), then landed on the system's own rollout
by Gauss-Newton steps (``land_chart``). The polished plan replaces the plan only when the system's
own rollout of it ends within tol of the goal and it is shorter: a refined plan is never longer than
the plan it started from and is verified like it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from crosschain.systems._exact_maps import body_end_function, body_error_state
from crosschain.systems._landing import chart_model, error_state, land_chart, roll, sides
from crosschain.systems._machines import MomentumWheelBody
from crosschain.systems._normal_form import plan_of
from crosschain.systems._sphere import RollingSphere
from crosschain.systems._system import model_of

INTERVALS = 60  # as the shortest-path baseline (crosschain.optimal.shortest_path): ~1 % above the limit
MAX_ITER = 200
IPOPT_TOL = 1e-12
_OPTIONS = {"print_time": False, "error_on_fail": False,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": IPOPT_TOL, "max_iter": MAX_ITER}}  # exact Hessian


@dataclass
class Refined:
    """The outcome of ``refine_plan``.

    Attributes
    ----------
    holds, inputs : numpy.ndarray
        The plan kept (the polished one when accepted, else the original).
    states : numpy.ndarray
        The system's rollout of the plan kept, at its grid.
    accepted : bool
        The polished plan replaced the original.
    length_before, length_after : float
        Rolled distance of the original plan and of the plan kept.
    status : str
        IPOPT's return status, or why the polished plan was refused.
    holds_before, inputs_before : numpy.ndarray
        The original plan.
    """

    holds: np.ndarray
    inputs: np.ndarray
    states: np.ndarray
    accepted: bool
    length_before: float
    length_after: float
    status: str
    holds_before: np.ndarray
    inputs_before: np.ndarray


@lru_cache(maxsize=4)
def _sphere_solver(intervals: int) -> ca.Function:
    e0 = ca.SX.sym("e0", 6)
    d = ca.SX.sym("d", 2 * intervals)
    q = e0
    for k in range(intervals):
        q = roll(q, d[2 * k], d[2 * k + 1])
    g = ca.vertcat(q[0], q[1], q[3], q[4], q[5])
    return ca.nlpsol("refine", "ipopt", {"x": d, "p": e0, "f": 0.5 * ca.sumsqr(d), "g": g}, _OPTIONS)


def _body_solver(system, intervals: int) -> ca.Function:
    def build() -> ca.Function:
        p, d = ca.SX.sym("p", 6), ca.SX.sym("d", 2 * intervals)
        return ca.nlpsol("refine", "ipopt", {"x": d, "p": p, "f": 0.5 * ca.sumsqr(d),
                                             "g": body_end_function(system, intervals)(p, d)}, _OPTIONS)

    return model_of(system, (intervals, "refine"), build)


def _chart_solver(system, intervals: int) -> ca.Function:
    model = chart_model(system, intervals)
    s0, aim, d = (ca.SX.sym(n, *model.size_in(i)) for i, n in enumerate(("s0", "aim", "d")))
    return ca.nlpsol("refine", "ipopt", {"x": d, "p": ca.vertcat(s0, ca.vec(aim)), "f": 0.5 * ca.sumsqr(d),
                                         "g": model(s0, aim, d)},
                     {"print_time": False, "error_on_fail": False,
                      "ipopt": {"print_level": 0, "sb": "yes", "tol": IPOPT_TOL, "max_iter": MAX_ITER,
                                "hessian_approximation": "limited-memory"}})


def _distance(system, q, goal) -> float:
    return max(system.errors(q, goal)) if isinstance(system, RollingSphere) else float(system.distance(q, goal))


def _length(holds, inputs) -> float:
    return float(np.sum(np.asarray(holds) * np.hypot(*np.asarray(inputs, dtype=float).T)))


def refine_plan(system: RollingSphere, q0, q_target, holds, inputs, *, tol: float,
                intervals: int = INTERVALS) -> Refined:
    """The plan (holds, inputs) from q0 to q_target polished by IPOPT, kept when it replays within tol and is shorter.

    Parameters
    ----------
    system : RollingSphere or crosschain.systems.System
    q0, q_target : numpy.ndarray
        Validated states.
    holds, inputs : numpy.ndarray, shapes (n,), (n, 2)
        A plan (inputs[k] held for holds[k]).
    tol : float
        For the polished plan's rollout: position error <= tol rho and angle <= tol (the sphere),
        ``distance`` <= tol (other systems).
    intervals : int
        Pieces of the polished plan (the plan is split into them exactly when n <= intervals).

    Returns
    -------
    Refined
    """
    holds, inputs = np.asarray(holds, dtype=float), np.asarray(inputs, dtype=float)
    before = _length(holds, inputs)
    t = np.concatenate([[0.0], np.cumsum(holds)])

    def keep(status: str) -> Refined:
        return Refined(holds, inputs, system.rollout(q0, t, inputs), False, before, before, status, holds, inputs)

    if not len(holds):
        return keep("empty plan")
    n = int(intervals)
    exact = isinstance(system, (RollingSphere, MomentumWheelBody))  # the end map is the system's own motion
    if isinstance(system, RollingSphere):
        solver, scale = _sphere_solver(n), system.radius
        p = error_state(system, q0, q_target)
    elif isinstance(system, MomentumWheelBody):
        solver, scale = _body_solver(system, n), 1.0
        p = body_error_state(q0, q_target)
    else:
        solver, scale = _chart_solver(system, n), 1.0
        p = np.concatenate([system.to_chart(q0, q_target), np.ravel(q_target, order="F")])
    sol = solver(x0=sides(holds, inputs, n) / scale, p=p, lbg=0, ubg=0)
    status = str(solver.stats().get("return_status", ""))
    d = np.array(sol["x"]).ravel() * scale
    if not np.all(np.isfinite(d)):
        return keep(f"{status}: not finite")
    if not exact:  # the model's solution, landed on the system's own rollout
        landing = land_chart(system, q0, q_target, d, tol)
        if landing is None:
            return keep(f"{status}: the polished plan does not land on the system's rollout")
        h, u, states = landing.holds, landing.inputs, landing.states
    else:
        h, u = plan_of(d)
        states = system.rollout(q0, np.concatenate([[0.0], np.cumsum(h)]), u)
    dist = _distance(system, states[-1], q_target)
    if not (math.isfinite(dist) and dist <= tol):
        return keep(f"{status}: the replay ends {dist:.1e} from the target")
    after = _length(h, u)
    if after >= before:
        return keep(f"{status}: not shorter ({after:.6g} >= {before:.6g})")
    return Refined(h, u, states, True, before, after, status, holds, inputs)


__all__ = ["INTERVALS", "Refined", "refine_plan"]
