"""The digital controller's targets (make digital-sweep), measured on a user's exact ZOH loop.

Every state of a batch runs its own DigitalController (the generated NumPy step, one
vectorised call per sample for the whole batch) in the loop a user writes:
``x <- flow_constant_input(x, u, dt)`` (exact for the held u, (1) being affine in t for
constant u). Per state: the first sample at which the controller is done (max|x_i| <=
tol, measured), the final error, the mode changes, whether any mode was held for a
single sample, the cycles and the size of each cycle's residual. The hybrid reach time
of the same design is the reference for the time criterion (3 T_hybrid + 50 dt).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from crosschain import flow_constant_input
from crosschain._law.digital import MEMORY_FIELDS, N_MEMORY, step_batch

_I = {name: i for i, name in enumerate(MEMORY_FIELDS)}
TOL = 1e-6


@dataclass
class BatchResult:
    """Per-state outcomes of one batch (arrays of shape (n,))."""

    x0: np.ndarray
    t_done: np.ndarray  # nan where not done by t_max
    err_final: np.ndarray  # max|x_i| at t_done (or at t_max)
    n_changes: np.ndarray
    single_sample_mode: np.ndarray  # bool: a mode change in two successive samples
    cycles: np.ndarray
    cycle_sizes: list = field(default_factory=list)  # per state: size of x at each cycle start
    u_peak: np.ndarray | None = None
    terminal_short: np.ndarray | None = None  # bool: the last phase lasted one sample (done reached in it)


def run_zoh_batch(x0s, *, dt: float, alpha: float = 1.0, gamma: float = math.pi, tol: float = TOL,
                  t_max: float = 200.0, u_max: float = 0.0, noise: float = 0.0, seed: int = 0) -> BatchResult:
    """Run one DigitalController per state on the exact ZOH plant until done or t_max.

    noise > 0 adds N(0, noise^2) to every measured component (the plant state is exact).
    """
    X = np.array(x0s, dtype=float)
    n = X.shape[0]
    M = np.zeros((n, N_MEMORY))
    t_done = np.full(n, np.nan)
    changed_prev = np.zeros(n, dtype=bool)
    single = np.zeros(n, dtype=bool)
    terminal_short = np.zeros(n, dtype=bool)
    u_peak = np.zeros(n)
    sizes: list[list[float]] = [[] for _ in range(n)]
    cyc_seen = np.zeros(n)
    rng = np.random.default_rng(seed)
    active = np.arange(n)
    for k in range(math.ceil(t_max / dt) + 1):
        if active.size == 0:
            break
        xa = X[active]
        meas = xa + rng.normal(0.0, noise, xa.shape) if noise > 0 else xa
        U, Mn = step_batch(meas, M[active], dt=dt, alpha=alpha, gamma=gamma, tol=tol, u_max=u_max)
        started = M[active, _I["started"]] > 0.5
        done_now = Mn[:, _I["status"]] > 0.5
        changed = started & (Mn[:, _I["mode"]] != M[active, _I["mode"]])
        # the switch into Case 0 (done: u = 0 for good) ends the run; it is counted apart
        single[active] |= changed & changed_prev[active] & ~done_now
        terminal_short[active] |= changed & changed_prev[active] & done_now
        changed_prev[active] = changed
        new_cycle = Mn[:, _I["cycle"]] != cyc_seen[active]
        for j in np.nonzero(new_cycle)[0]:
            sizes[active[j]].append(residual_size(xa[j], Mn[j, _I["theta"]]))
        cyc_seen[active] = Mn[:, _I["cycle"]]
        M[active] = Mn
        u_peak[active] = np.maximum(u_peak[active], np.abs(U).max(axis=1))
        done = Mn[:, _I["status"]] > 0.5  # ended: reached, or a status that says why not
        t_done[active[done & (Mn[:, _I["status"]] < 1.5)]] = k * dt
        X[active] = flow_constant_input(xa, U, dt)
        active = active[~done]
    err = np.abs(X).max(axis=1)
    return BatchResult(x0=np.array(x0s, dtype=float), t_done=t_done, err_final=err,
                       n_changes=M[:, _I["n_changes"]].astype(int), single_sample_mode=single,
                       cycles=M[:, _I["cycle"]].astype(int), cycle_sizes=sizes, u_peak=u_peak,
                       terminal_short=terminal_short)


def residual_size(x, theta: float) -> float:
    """Homogeneous size of what a cycle steers: max(|x1_bar|, |x3|^(1/2), |x4_bar|^(1/3), |x5_bar|^(1/3)).

    The offset x2_bar = d is left out: no travel changes it and Case 1 removes it exactly.
    """
    c, s = math.cos(theta), math.sin(theta)
    x1, x2, x3, x4, x5 = (float(v) for v in x)
    return max(abs(c * x1 + s * x2), abs(x3) ** 0.5, abs(c * x4 + s * x5) ** (1 / 3), abs(-s * x4 + c * x5) ** (1 / 3))


def _flow(x, u, dt):
    """flow_constant_input for one state in plain floats: x + dt f(x, u), exact for constant u."""
    x1, x2, x3, x4, x5 = x
    a, b = u
    return [x1 + dt * a, x2 + dt * b, x3 + dt * (b * x1 - a * x2), x4 + dt * (b * x1 * x1 - a * (x3 + x1 * x2)),
            x5 + dt * (b * (x1 * x2 - x3) - a * x2 * x2)]


def run_zoh_scalar(x0s, *, dt: float, alpha: float = 1.0, gamma: float = math.pi, tol: float = TOL,
                   t_max: float = 200.0, u_max: float | None = None) -> BatchResult:
    """As run_zoh_batch, one state at a time with the scalar controller (few states, long runs)."""
    from crosschain._law.digital import DigitalController

    rows = []
    for x0 in np.asarray(x0s, dtype=float):
        ctrl = DigitalController(dt, alpha=alpha, gamma=gamma, tol=tol, u_max=u_max)
        x = [float(v) for v in x0]
        t_done, single, prev_changed, last, sizes, cyc, peak = math.nan, False, False, None, [], 0, 0.0
        short = False
        for k in range(math.ceil(t_max / dt) + 1):
            u = ctrl(x)
            mode = ctrl.mode
            changed = last is not None and mode != last
            single |= changed and prev_changed and not ctrl.done
            short |= changed and prev_changed and ctrl.done
            prev_changed, last = changed, mode
            if ctrl.cycle != cyc:
                sizes.append(residual_size(x, ctrl.memory[_I["theta"]]))
                cyc = ctrl.cycle
            if ctrl.done:  # ended: t_done only where it reached tol
                t_done = k * dt if ctrl.reached else math.nan
                break
            peak = max(peak, abs(u[0]), abs(u[1]))
            x = _flow(x, (float(u[0]), float(u[1])), dt)
        rows.append((t_done, max(abs(v) for v in x), ctrl.n_mode_changes, single, ctrl.cycle, sizes, peak, short))
    return BatchResult(x0=np.asarray(x0s, dtype=float), t_done=np.array([r[0] for r in rows]),
                       err_final=np.array([r[1] for r in rows]), n_changes=np.array([r[2] for r in rows]),
                       single_sample_mode=np.array([r[3] for r in rows]), cycles=np.array([r[4] for r in rows]),
                       cycle_sizes=[r[5] for r in rows], u_peak=np.array([r[6] for r in rows]),
                       terminal_short=np.array([r[7] for r in rows]))


def hybrid_times(x0s, *, alpha: float, gamma: float, t_max: float = 5000.0) -> np.ndarray:
    """Reach time of the event-driven (hybrid) closed loop from each state (nan if not reached)."""
    from crosschain._sim.simulate import simulate

    out = np.full(len(x0s), np.nan)
    for i, x0 in enumerate(x0s):
        # the reference is the time the hybrid law reaches its origin; judged at the loosest tolerance
        # simulate allows (1e-3 of the state), since large states end ~1e-14 |x|^3 from the origin
        tol = 1e-3 * max(1.0, float(np.max(np.abs(x0))))
        tr = simulate(x0, alpha=alpha, gamma=gamma, dense=False, t_max=t_max, tol=tol)
        if tr.reached:
            out[i] = tr.t_final
    return out


def contraction(sizes: list[list[float]]) -> np.ndarray:
    """Ratios of residual_size at the start of cycle c+1 over cycle c, for c >= 2 (the residual cycles)."""
    ratios = []
    for s in sizes:
        ratios += [b / a for a, b in itertools.pairwise(s[1:]) if a > 0]
    return np.array(ratios)


def judge(res: BatchResult, t_hybrid: np.ndarray, dt: float, tol: float = TOL) -> dict:
    """The digital controller's criteria for one batch, with the distributions behind them."""
    done = np.isfinite(res.t_done) & (res.err_final <= tol)
    budget = 3.0 * t_hybrid + 50.0 * dt
    in_time = done & np.isfinite(t_hybrid) & (res.t_done <= budget)
    ratio = res.t_done / budget
    fin = np.isfinite(ratio)
    c = contraction(res.cycle_sizes)
    pos = fin & (t_hybrid > 0)
    over_h = res.t_done[pos] / t_hybrid[pos]

    def q(a, p):
        return float(np.quantile(a, p)) if a.size else math.nan

    return {
        "n": int(res.x0.shape[0]),
        "done": int(done.sum()),
        "in_time": int(in_time.sum()),
        "single_sample_mode": int(res.single_sample_mode.sum()),
        "terminal_one_sample_phase": int(res.terminal_short.sum()),
        "max_mode_changes": int(res.n_changes.max()),
        "max_cycles": int(res.cycles.max()),
        "t_ratio_budget": {"median": q(ratio[fin], 0.5), "p99": q(ratio[fin], 0.99),
                           "max": float(ratio[fin].max()) if fin.any() else math.nan},
        "t_over_hybrid": {"median": q(over_h, 0.5), "max": float(over_h.max()) if over_h.size else math.nan},
        "err_final_max_done": float(res.err_final[done].max()) if done.any() else math.nan,
        "contraction_per_cycle": {"n": int(c.size), "median": q(c, 0.5), "p90": q(c, 0.9),
                                  "max": float(c.max()) if c.size else math.nan},
        "failures": [{"x0": res.x0[i].tolist(), "t_done": float(res.t_done[i]), "err": float(res.err_final[i]),
                      "t_hybrid": float(t_hybrid[i])}
                     for i in np.nonzero(~in_time | res.single_sample_mode)[0][:20]],
    }


__all__ = ["BatchResult", "contraction", "hybrid_times", "judge", "run_zoh_batch", "run_zoh_scalar"]
_ = asdict
