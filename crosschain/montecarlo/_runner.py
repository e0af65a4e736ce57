"""Running the closed loop from many initial states (in parallel, deterministically)."""

from __future__ import annotations

import math
import multiprocessing
import sys
import time
from functools import partial

import numpy as np

from crosschain._closed import run_batch
from crosschain._design import Design, design_from
from crosschain._modes import event_name
from crosschain._simulate import REACH_TOL, SWITCHING_TOL, simulate
from crosschain._validate import positive, steerable_state
from crosschain.montecarlo._criteria import _int, check_run, final_tolerance, succeeded
from crosschain.montecarlo._report import MonteCarloReport, RunResult, summarize


def run_one(x0, *, design: Design | None = None, alpha: float = 1.0, gamma: float = math.pi,
            method: str = "hybrid", dt: float = 1e-3, t_max: float = 100.0, direction: int = 0,
            d2_point: int = 0) -> RunResult:
    """Simulate one state and judge it; never raises for a failing law (the failure is recorded).

    The design (``design=``, or alpha, gamma, direction, d2_point) has theta None: every state
    gets its own angle (34).
    """
    design = design_from(design, alpha=alpha, gamma=gamma, direction=direction, d2_point=d2_point)
    x0 = np.asarray(x0, dtype=float)
    xl = [float(v) for v in x0]
    try:
        tol = final_tolerance(x0)
        # simulate judges reached by the criterion's own tolerance (at the origin x0, any tol > 0)
        traj = simulate(x0, design=design, method=method, dt=dt, t_max=t_max, dense=False,
                        tol=tol if tol > 0 else REACH_TOL)
    except Exception as exc:  # the failure is the result, with its rerun command
        return RunResult(xl, False, False, math.nan, -1, math.nan, f"{type(exc).__name__}: {exc}")
    err = float(np.max(np.abs(traj.x_final)))
    last = traj.events[-1][1] if traj.events else ""
    ok = traj.reached and succeeded(x0, traj.x_final)  # the same verdict: simulate judged by tol
    reason = ""
    if not ok:
        reason = (f"origin not reached (max|x| <= {tol:.3g}): stopped at t = {float(traj.t[-1]):.6g} of "
                  f"t_max = {t_max:.6g} after {traj.n_switches} mode changes, max|x| = {err:.3g}")
    return RunResult(xl, bool(ok), bool(traj.reached), float(traj.t_final), int(traj.n_switches), err,
                     reason, last)


def _run_batch(states: np.ndarray, design: Design, method: str, dt: float, t_max: float) -> list[RunResult]:
    if method == "hybrid":
        return _run_closed(states, design, dt, t_max)
    return [run_one(x, design=design, method=method, dt=dt, t_max=t_max) for x in states]


def _run_closed(states: np.ndarray, design: Design, dt: float, t_max: float) -> list[RunResult]:
    """``run_one`` of every state (hybrid), all at once on the closed-form batch engine.

    The same results field for field: ``simulate`` runs the same closed forms one state at a
    time, and a state's run is the same to the bit alone or in a batch (tests/test_montecarlo.py).
    States that ``simulate`` rejects (beyond what double precision can steer) go through
    ``run_one``, which records the rejection as the failure.
    """
    out: list[RunResult | None] = [None] * len(states)
    valid = []
    for i, x0 in enumerate(states):
        try:
            steerable_state(x0)
        except ValueError:
            out[i] = run_one(x0, design=design, method="hybrid", dt=dt, t_max=t_max)
            continue
        valid.append(i)
    if valid:
        B = run_batch(states[valid], alpha=design.alpha, gamma_index=design.gamma.index,
                      direction=design.direction, d2_point=design.d2_point, tol=SWITCHING_TOL, t_max=t_max)
    for j, i in enumerate(valid):
        x0 = states[i]
        xl = [float(v) for v in x0]
        if B.error[j]:
            out[i] = RunResult(xl, False, False, math.nan, -1, math.nan, B.error[j])
            continue
        xf = B.x_final[j]
        err = float(np.max(np.abs(xf)))
        old, new = (int(m) for m in B.last_change[j])
        last = event_name(old, new) if old >= 0 else ""
        tol = final_tolerance(x0)
        # simulate's verdict with the criterion's tolerance, as run_one asks for it
        reached = bool(B.reached[j]) and err <= (tol if tol > 0 else REACH_TOL)
        ok = reached and succeeded(x0, xf)
        n_sw = int(B.n_switches[j])
        reason = ""
        if not ok:
            reason = (f"origin not reached (max|x| <= {tol:.3g}): stopped at t = {float(B.t_end[j]):.6g} of "
                      f"t_max = {t_max:.6g} after {n_sw} mode changes, max|x| = {err:.3g}")
        out[i] = RunResult(xl, bool(ok), reached, float(B.t_final[j]) if reached else math.nan, n_sw, err,
                           reason, last)
    return out  # type: ignore[return-value]


class _Progress:
    """A plain-text progress bar on stderr (carriage return, no dependency)."""

    def __init__(self, total: int, label: str, enabled: bool, width: int = 30) -> None:
        self.total, self.label, self.enabled, self.width = total, label, enabled, width
        self.t0 = time.perf_counter()
        self.last = -1.0

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < self.total and now - self.last < 0.2:
            return
        self.last = now
        frac = done / self.total if self.total else 1.0
        fill = round(self.width * frac)
        el = now - self.t0
        eta = el / frac - el if frac > 0 else math.nan
        sys.stderr.write(f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total} "
                         f"{100 * frac:5.1f}%  {el:6.1f} s" + (f", ~{eta:.0f} s left " if done < self.total else "  "))
        if done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def draw_states(n: int, seed: int, box: float) -> np.ndarray:
    """The n initial states of a run: uniform in [-box, box]^5 from default_rng(seed), shape (n, 5)."""
    n = _int(n, "n", 1)
    seed = _int(seed, "seed", 0)
    box = positive(box, "box")
    return np.random.default_rng(seed).uniform(-box, box, size=(n, 5))


def run_montecarlo(n: int, seed: int, box: float, *, design: Design | None = None, alpha: float = 1.0,
                   gamma: float = math.pi, method: str = "hybrid", jobs: int = 1, progress: bool = True,
                   t_max: float | None = None, dt: float = 1e-3, direction: int = 0,
                   d2_point: int = 0, scheduler=None) -> MonteCarloReport:
    """Simulate n random initial states and report how many reach the origin.

    Parameters
    ----------
    n : int
        Number of initial states, >= 1.
    seed : int
        Seed of ``numpy.random.default_rng``, >= 0.
    box : float
        Half width B > 0 of the box [-B, B]^5 the states are drawn from.
    design : Design, optional
        The law's design with theta None (each state gets the angle (34)); exclusive with
        alpha, gamma, direction, d2_point.
    alpha : float
        Aspect ratio of the loop (14), in [0.01, 50] (crosschain.ALPHA_RANGE).
    gamma : {0, pi}
        Final reference of phi (43).
    method : {"hybrid", "sampled"}
        Simulator (see :func:`crosschain.simulate`).
    jobs : int
        Worker processes, >= 1 (1 runs in this process). The result does not
        depend on it.
    progress : bool
        Show a progress bar on stderr.
    t_max : float or None
        Time limit of each run, > 0; None uses :func:`default_t_max`.
    dt : float
        Sampling period (sampled) > 0; unused by the hybrid runs except in the rerun command.
    direction, d2_point : {0, 1, -1}
        The law's plan inputs (see ``crosschain.SwitchedFeedback``); 0 leaves the choice to
        the law's cost.
    scheduler : str or distributed.Client, optional
        Run on Dask (``crosschain[dask]``): a scheduler address or a client. The states are
        drawn and simulated in chunks on the workers and the report is merged from per-chunk
        summaries (crosschain.montecarlo._distributed): the same report as locally, bit for bit.
        Above 1e6 states the local run takes the same chunked engine: memory for the summary
        statistics only.

    Returns
    -------
    MonteCarloReport
    """
    n = _int(n, "n", 1)
    from crosschain.montecarlo import _distributed

    if scheduler is not None or n > _distributed.EXACT_LIMIT:  # chunked and streamed
        return _distributed.run_streamed(n, seed, box, design=design, alpha=alpha, gamma=gamma, method=method,
                                         jobs=jobs, t_max=t_max, dt=dt, direction=direction, d2_point=d2_point,
                                         scheduler=scheduler, progress=progress).report
    seed, box, design, method, jobs, progress, dt, t_max = check_run(
        seed, box, design=design, alpha=alpha, gamma=gamma, direction=direction, d2_point=d2_point, method=method,
        jobs=jobs, progress=progress, dt=dt, t_max=t_max)
    alpha, gamma, (direction, d2_point) = design.alpha, design.gamma, design.plan
    states = draw_states(n, seed, box)
    label = f"montecarlo {method} B={box:g} alpha={alpha:g} gamma={'pi' if gamma else '0'}"
    if direction or d2_point:
        label += f" plan=({direction:+d},{d2_point:+d})"
    bar = _Progress(n, label, progress)
    t0 = time.perf_counter()
    work = partial(_run_batch, design=design, method=method, dt=dt, t_max=t_max)
    # hybrid runs go through the batch engine, where bigger chunks are cheaper per state
    chunk = max(1, min(2_000 if method == "hybrid" else 50, n // (8 * jobs) or 1))
    batches = [states[i:i + chunk] for i in range(0, n, chunk)]
    results: list[RunResult] = []
    bar.update(0)
    if jobs == 1:
        for b in batches:
            results += work(b)
            bar.update(len(results))
    else:
        with multiprocessing.get_context().Pool(min(jobs, len(batches))) as pool:
            for res in pool.imap(work, batches):  # imap keeps the order of the states
                results += res
                bar.update(len(results))
    return summarize(results, n=n, seed=seed, box=box, alpha=alpha, gamma=gamma, method=method,
                     t_max=t_max, dt=dt, elapsed_s=time.perf_counter() - t0, direction=direction,
                     d2_point=d2_point)


__all__ = ["draw_states", "run_montecarlo", "run_one"]
