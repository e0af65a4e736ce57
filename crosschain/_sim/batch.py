"""Many closed-loop runs at once, each state in its own phase, vectorised over the states (Monte-Carlo
runs, tuning candidates): the hybrid simulator's event sequence on the batch step. Each state may
carry its own alpha, gamma, theta, plan and tolerances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crosschain._core.modes import Mode
from crosschain._law.feedback import homogeneous_size
from crosschain._model.transform import angle34
from crosschain._sim.closed_form import (
    I_MODE,
    I_MU,
    I_PEAK,
    I_TAU,
    I_XEND,
    SHORT_RTOL,
    STALL_AFTER,
    end_state,
    no_duration,
    step_batch,
)
from crosschain._sim.unit_clock import law_time_within, unit_durations


def prerotation_angles(X: np.ndarray) -> np.ndarray:
    """theta of (34) for each row, by the one-state function itself: NumPy's vectorised arctan2
    can differ from math.atan2 in the last bit, and a state must get the same run alone or in a
    batch."""
    return np.array([angle34(x) for x in X])


def homogeneous_sizes(X: np.ndarray) -> np.ndarray:
    """crosschain._law.feedback.homogeneous_size for each row (the same bits, see prerotation_angles)."""
    return np.array([homogeneous_size(x) for x in X])


@dataclass
class BatchResult:
    """Outcome of ``run_batch`` per state (leading axis n).

    reached, t_final (nan if not), t_end (time the run stopped), x_final (n, 5), n_switches
    (mode changes, as Trajectory.n_switches), n_phases, u_peak (max ||u|| before the origin,
    exact), last_change (n, 2): the (old, new) modes of the last mode change (-1: none),
    error: "" or why the run raised (a phase without finite duration).
    """

    reached: np.ndarray
    t_final: np.ndarray
    t_end: np.ndarray
    x_final: np.ndarray
    n_switches: np.ndarray
    n_phases: np.ndarray
    u_peak: np.ndarray
    last_change: np.ndarray
    error: list[str]


def _per_state(v, n: int, name: str) -> np.ndarray:
    a = np.broadcast_to(np.asarray(v, dtype=float), (n,))
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: must be finite")
    return np.array(a)


def run_batch(X0, *, alpha=1.0, gamma_index=1, theta=None, direction=0, d2_point=0, tol: float = 1e-11,
              scale=None, t_max=100.0, max_phases: int = 10_000, unit_input=False) -> BatchResult:
    """Run the closed loop from every row of X0 at once (the hybrid simulator's event sequence).

    Parameters
    ----------
    X0 : array_like, shape (n, 5)
        Initial states.
    alpha, gamma_index, theta, direction, d2_point : scalar or array_like, shape (n,)
        The law's design per state; gamma_index 0 (gamma = 0) or 1 (gamma = pi); theta None:
        (34) from each state.
    tol, scale : float, or scale array_like (n,)
        The law's tolerances (tol, tol scale, tol scale^3); scale None: 1 + the homogeneous
        size of each state, as ``simulate``.
    t_max : float or array_like (n,)
        Time limit per state.
    max_phases : int
        Bound on the phases of one state.
    unit_input : bool or array_like of bool, shape (n,)
        Run the unit-input law (Design.unit_input) for these states: the same phases, times
        on the unit-input clock (t_max too), u_peak 1.

    Returns
    -------
    BatchResult
    """
    X = np.array(X0, dtype=float)
    if X.ndim != 2 or X.shape[1] != 5 or not np.all(np.isfinite(X)):
        raise ValueError(f"X0: expected finite values of shape (n, 5), got {X.shape}")
    n = X.shape[0]
    a = _per_state(alpha, n, "alpha")
    gis = np.broadcast_to(np.asarray(gamma_index), (n,)).astype(int)
    th = prerotation_angles(X) if theta is None else _per_state(theta, n, "theta")
    sc = 1.0 + homogeneous_sizes(X) if scale is None else _per_state(scale, n, "scale")
    eps = (np.full(n, float(tol)), tol * sc, tol * sc**3)
    dr, d2 = _per_state(direction, n, "direction"), _per_state(d2_point, n, "d2_point")
    tm = _per_state(t_max, n, "t_max")
    unit = np.array(np.broadcast_to(np.asarray(unit_input, dtype=bool), (n,)))
    res = BatchResult(np.zeros(n, bool), np.full(n, math.nan), np.zeros(n), X.copy(), np.zeros(n, int),
                      np.zeros(n, int), np.zeros(n), np.full((n, 2), -1), [""] * n)
    t, t_law, short, last = np.zeros(n), np.zeros(n), np.zeros(n, int), np.full(n, -1)
    last_dir = np.zeros(n)  # sign of the last travel (0: not a travel), as Recorder.switch counts reversals
    for gi in (0, 1):
        act = np.flatnonzero(gis == gi)
        for _ in range(max_phases):
            if act.size == 0:
                break
            x = res.x_final[act]
            S = step_batch(x, gi, (a[act], th[act], eps[0][act], eps[1][act], eps[2][act], dr[act], d2[act]))
            mode, tau = S[:, I_MODE].astype(int), S[:, I_TAU]
            ta = t[act]
            # stall test in law time: a unit-input run stops at the same phase as the paper's
            short[act] = np.where(tau <= SHORT_RTOL * (1.0 + t_law[act]), short[act] + 1, 0)
            go = short[act] <= STALL_AFTER
            d = np.where(mode == Mode.TRAVEL, np.sign(S[:, I_MU + 1]), 0.0)
            reversed_ = (mode == last[act]) & (d != 0) & (last_dir[act] != 0) & (d != last_dir[act])
            changed = go & (last[act] >= 0) & ((mode != last[act]) | reversed_)
            last_dir[act[go]] = d[go]
            res.n_switches[act] += changed
            res.last_change[act[changed]] = np.stack([last[act][changed], mode[changed]], axis=-1)
            last[act[go]] = mode[go]
            res.n_phases[act] += go
            origin = go & (mode == Mode.ORIGIN)
            res.reached[act[origin]] = True
            res.t_final[act[origin]] = ta[origin]
            bad = go & ~origin & ~(np.isfinite(tau) & (tau >= 0))
            for i in act[bad]:
                res.error[i] = f"RuntimeError: {no_duration(last[i], t[i])}"
            move = go & ~origin & ~bad
            ua = unit[act]
            tau_u = tau.copy()  # the phase's duration on each state's clock
            if ua.any():
                iu = np.flatnonzero(ua & move)
                tau_u[iu] = unit_durations(S[iu], gi, a[act][iu])
            tau_uc = np.minimum(tau_u, tm[act] - ta)
            tau_c = tau.copy()  # and in law time, cut at t_max
            xe = S[:, I_XEND:I_XEND + 5].copy()
            for j in np.flatnonzero(move & (tau_uc < tau_u)):  # cut at t_max: rare, one by one
                tau_c[j] = (law_time_within(S[j], gi, a[act][j], tau_uc[j]) if ua[j] else tau_uc[j])
                xe[j] = end_state(x[j], S[j], tau_c[j], gi, a[act][j], th[act][j])
            mv = act[move]
            res.x_final[mv] = xe[move]
            peak = np.where(ua[move], np.where(S[move, I_PEAK] > 0, 1.0, 0.0), S[move, I_PEAK])
            res.u_peak[mv] = np.maximum(res.u_peak[mv], peak)
            t_law[mv] = t_law[mv] + tau_c[move]
            t[mv] = ta[move] + tau_uc[move]
            act = mv[t[mv] < tm[mv]]
    res.t_end = t
    return res


__all__ = ["BatchResult", "homogeneous_sizes", "prerotation_angles", "run_batch"]
