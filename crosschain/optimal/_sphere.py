"""Shortest rolling path of the sphere between two states (CasADi Opti + IPOPT): the baseline of steer.

At unit speed the shortest path is also the minimum-time path under |u| <= 1. It is computed as
the minimum-energy path on [0, 1] with N constant-input intervals (for a constant input the flow
of the sphere is exact: a translation and a rotation about a horizontal axis, so the only
discretisation error is the restriction to N pieces, which can only lengthen the path); at the
optimum the speed is constant and the length is sum |u_k| / N. The problem is non-convex: it is
solved from several initial guesses (the steer plan resampled, a straight roll) and the shortest
feasible solution is kept; it is a local optimum, an upper bound of the true shortest length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from crosschain.systems._sphere import RollingSphere

FEASIBILITY_TOL = 1e-7


@dataclass
class ShortestPath:
    """Best path found: length (nan when nothing converged), grid, inputs, states, success."""

    length: float
    t: np.ndarray
    u: np.ndarray
    q: np.ndarray
    success: bool
    guesses_converged: int


def _casadi_flow(rho: float, h: float) -> ca.Function:
    q = ca.SX.sym("q", 6)
    u = ca.SX.sym("u", 2)
    speed = ca.sqrt(u[0] ** 2 + u[1] ** 2 + 1e-18)  # sin(a)/speed stays finite at u = 0
    a = speed * h / (2 * rho)
    sa = ca.sin(a) / speed
    rw, rx, ry = ca.cos(a), -u[1] * sa, u[0] * sa
    w, x, y, z = q[2], q[3], q[4], q[5]
    quat = ca.vertcat(rw * w - rx * x - ry * y, rw * x + rx * w + ry * z, rw * y - rx * z + ry * w,
                      rw * z + rx * y - ry * x)  # (rw, rx, ry, 0) * q
    return ca.Function("flow", [q, u], [ca.vertcat(q[0] + h * u[0], q[1] + h * u[1], quat)])


def shortest_path(system: RollingSphere, q0, q_target, *, n: int = 60, guesses=None,
                  max_iter: int = 500) -> ShortestPath:
    """Shortest path from q0 to q_target (a local optimum from the given guesses).

    guesses: list of (n, 2) input arrays on the grid [0, 1]; default: a straight roll to the target.
    """
    q0 = system.state(q0, "q0")
    qt = system.state(q_target, "q_target")
    rho = system.radius
    flow = _casadi_flow(rho, 1.0 / n)
    if guesses is None:
        guesses = []
    guesses = [*guesses, np.tile(qt[:2] - q0[:2], (n, 1)) + 1e-3]
    best = None
    converged = 0
    for guess in guesses:
        opti = ca.Opti()
        Q = opti.variable(6, n + 1)
        U = opti.variable(2, n)
        opti.subject_to(Q[:, 0] == q0)
        for k in range(n):
            opti.subject_to(Q[:, k + 1] == flow(Q[:, k], U[:, k]))
        qn = Q[2:, n]
        tw, tx, ty, tz = qt[2:]
        # vector part of q_N * conj(q_target) vanishes, its scalar part is positive: R_N = R_target
        opti.subject_to(Q[:2, n] == qt[:2])
        opti.subject_to(ca.vertcat(-qn[0] * tx + qn[1] * tw - qn[2] * tz + qn[3] * ty,
                                   -qn[0] * ty + qn[1] * tz + qn[2] * tw - qn[3] * tx,
                                   -qn[0] * tz - qn[1] * ty + qn[2] * tx + qn[3] * tw) == 0)
        opti.subject_to(qn[0] * tw + qn[1] * tx + qn[2] * ty + qn[3] * tz >= 0)
        opti.minimize(ca.sumsqr(U) / n)
        g = np.asarray(guess, dtype=float)
        states = [q0]
        for k in range(n):
            states.append(system.flow(states[-1], g[k], 1.0 / n))
        opti.set_initial(U, g.T)
        opti.set_initial(Q, np.array(states).T)
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": max_iter, "tol": 1e-10,
                                                     "sb": "yes"})
        try:
            sol = opti.solve()
        except RuntimeError:
            continue
        if not opti.stats().get("success", False):
            continue
        u = np.atleast_2d(sol.value(U)).T
        t = np.linspace(0.0, 1.0, n + 1)
        q = system.rollout(q0, t, u)
        pe, ae = system.errors(q[-1], qt)
        if pe > FEASIBILITY_TOL or ae > FEASIBILITY_TOL:
            continue
        converged += 1
        length = float(np.sum(np.hypot(u[:, 0], u[:, 1])) / n)
        if best is None or length < best.length:
            best = ShortestPath(length=length, t=t, u=u, q=q, success=True, guesses_converged=0)
    if best is None:
        return ShortestPath(math.nan, np.zeros(0), np.zeros((0, 2)), np.zeros((0, 6)), False, 0)
    best.guesses_converged = converged
    return best


def plan_guess(result, n: int) -> np.ndarray:
    """A steer plan resampled as an (n, 2) input on [0, 1] (time scaled by the plan's duration)."""
    T = result.time
    mid = (np.arange(n) + 0.5) / n * T
    idx = np.clip(np.searchsorted(result.t, mid, side="right") - 1, 0, len(result.u) - 1)
    return result.u[idx] * T


__all__ = ["ShortestPath", "plan_guess", "shortest_path"]
