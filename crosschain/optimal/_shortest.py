"""Shortest path of any (2, 3, 5) system between two states (CasADi Opti + IPOPT): the baseline of steer.

The length of a plan is sum |u_k| h_k, the length in the metric that makes the system's two fields
orthonormal; at unit speed it is also the time under |u| <= 1, so one problem serves both. It is
solved as the minimum-energy path on [0, 1] with N constant-input intervals (at the optimum the speed
is constant and the length is sum |u_k| / N), by direct multiple shooting in the chart at the target:
s_dot = F(s, q_target) u with ``system.casadi_fields()``, ``substeps`` RK4 steps an interval, s_0 the
chart of q0 and s_N = 0. The problem is non-convex: it is solved from each initial guess (the steer
plan resampled, seeded random inputs) and every converged solution is replayed on the system's own
flow; the shortest whose replay ends within ``feasibility`` of the target is kept. A local optimum:
an upper bound of the true shortest length. The sphere keeps its exact-flow problem
(crosschain.optimal._sphere).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from crosschain._core.validate import positive, positive_int
from crosschain.optimal import _sphere
from crosschain.systems._sphere import RollingSphere

FEASIBILITY = 1e-6  # replay on the system's flow within this of the target (RK4 on 60 x 4 steps: ~1e-8)


@dataclass
class Shortest:
    """The shortest path found from each guess and the best of them.

    Attributes
    ----------
    length : float
        The best length (nan when no guess gave a feasible path).
    t : numpy.ndarray, shape (n + 1,)
        Grid on [0, 1]; at unit speed scale it by ``length``.
    u : numpy.ndarray, shape (n, 2)
        Inputs held on the grid.
    q : numpy.ndarray
        The system's own rollout of the best path.
    success : bool
    lengths : dict
        Length reached from each guess by name (nan where IPOPT failed or the replay missed).
    residuals : dict
        ``system.distance`` of each replayed end from the target.
    """

    length: float
    t: np.ndarray
    u: np.ndarray
    q: np.ndarray
    success: bool
    lengths: dict = field(default_factory=dict)
    residuals: dict = field(default_factory=dict)

    @property
    def guesses_converged(self) -> int:
        """Guesses that gave a feasible path."""
        return sum(math.isfinite(v) for v in self.lengths.values())


def _rk4(F, s, u, h, q_ref):
    def f(x):
        return F(x, q_ref) @ u

    k1 = f(s)
    k2 = f(s + 0.5 * h * k1)
    k3 = f(s + 0.5 * h * k2)
    k4 = f(s + h * k3)
    return s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)


def _solve(system, s0, qt, guess, n: int, substeps: int, max_iter: int):
    """IPOPT from one guess: the inputs (n, 2) or None."""
    F = system.casadi_fields()
    opti = ca.Opti()
    S = opti.variable(5, n + 1)
    U = opti.variable(2, n)
    h = 1.0 / (n * substeps)
    opti.subject_to(S[:, 0] == s0)
    for k in range(n):
        s = S[:, k]
        for _ in range(substeps):
            s = _rk4(F, s, U[:, k], h, qt)
        opti.subject_to(S[:, k + 1] == s)
    opti.subject_to(S[:, n] == 0)
    opti.minimize(ca.sumsqr(U) / n)
    states = [s0]
    x, v = ca.SX.sym("s", 5), ca.SX.sym("u", 2)
    fields = ca.Function("f", [x, v], [_rk4(F, x, v, 1.0 / n, qt)])
    for k in range(n):  # the guess's own chart path (one RK4 step an interval: only a starting point)
        states.append(np.array(fields(states[-1], guess[k])).ravel())
    start = np.array(states).T
    opti.set_initial(U, guess.T)
    opti.set_initial(S, np.where(np.isfinite(start), start, 0.0))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": max_iter, "tol": 1e-10, "sb": "yes"})
    try:
        sol = opti.solve()
    except RuntimeError:
        return None
    if not opti.stats().get("success", False):
        return None
    return np.atleast_2d(sol.value(U)).T


def shortest_path(system, q0, q_target, *, n: int = 60, guesses=None, substeps: int = 4, max_iter: int = 500,
                  feasibility: float = FEASIBILITY) -> Shortest:
    """The shortest path from q0 to q_target found by IPOPT from each guess (a local optimum).

    Parameters
    ----------
    system : crosschain.systems.System
        Any system of the contract (the sphere uses its exact flow).
    q0, q_target : array_like
        States.
    n : int
        Constant-input intervals on [0, 1].
    guesses : dict of str to array_like (n, 2), or a list of them, optional
        Initial inputs on the grid by name (e.g. ``{"plan": plan_guess(res, n), "random": ...}``);
        default: the constant input that moves the chart point straight to the target, to first order.
    substeps : int
        RK4 steps per interval of the chart model (not used by the sphere).
    max_iter : int
        IPOPT iterations per guess.
    feasibility : float
        A solution counts when the system's own rollout ends within this ``distance`` of q_target.

    Returns
    -------
    Shortest
    """
    q0, qt = system.state(q0, "q0"), system.state(q_target, "q_target")
    n = positive_int(n, "n")
    substeps = positive_int(substeps, "substeps")
    feasibility = positive(feasibility, "feasibility")
    s0 = np.asarray(system.to_chart(q0, qt), dtype=float)
    if guesses is None:  # the constant input that moves the chart point straight to 0, to first order
        F0 = np.array(system.casadi_fields()(s0, qt)).reshape(5, 2) if not isinstance(system, RollingSphere) else None
        u0 = np.linalg.lstsq(F0, -s0, rcond=None)[0] if F0 is not None else qt[:2] - q0[:2]
        guesses = {"line": np.tile(u0, (n, 1)) + 1e-3}
    elif not isinstance(guesses, dict):
        guesses = {f"guess{k}": g for k, g in enumerate(guesses)}
    t = np.linspace(0.0, 1.0, n + 1)
    best, lengths, residuals = None, {}, {}
    for name, guess in guesses.items():
        g = np.asarray(guess, dtype=float).reshape(n, 2)
        if isinstance(system, RollingSphere):
            one = _sphere.shortest_path(system, q0, qt, n=n, guesses=[g], max_iter=max_iter)
            u = one.u if one.success else None
        else:
            u = _solve(system, s0, qt, g, n, substeps, max_iter)
        if u is None:
            lengths[name], residuals[name] = math.nan, math.nan
            continue
        try:
            q = system.rollout(q0, t, u)
        except ValueError:  # the optimum runs through the singular set on the true flow
            lengths[name], residuals[name] = math.nan, math.nan
            continue
        residuals[name] = float(system.distance(q[-1], qt))
        length = float(np.sum(np.hypot(u[:, 0], u[:, 1])) / n)
        lengths[name] = length if residuals[name] <= feasibility else math.nan
        if residuals[name] <= feasibility and (best is None or length < best.length):
            best = Shortest(length, t, u, q, True)
    if best is None:
        return Shortest(math.nan, np.zeros(0), np.zeros((0, 2)), np.zeros((0, len(qt))), False, lengths, residuals)
    best.lengths, best.residuals = lengths, residuals
    return best


def random_guess(rng: np.random.Generator, n: int, length: float) -> np.ndarray:
    """Seeded random inputs on the grid, scaled to a path of about ``length`` (a start unrelated to the plan)."""
    g = rng.normal(size=(n, 2))
    return g * (length / max(float(np.mean(np.hypot(g[:, 0], g[:, 1]))), 1e-300))


__all__ = ["FEASIBILITY", "Shortest", "random_guess", "shortest_path"]
