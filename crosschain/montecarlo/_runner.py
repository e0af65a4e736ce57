"""Running the closed loop from many initial states (in parallel, deterministically)."""

from __future__ import annotations

import math
import multiprocessing
import time
from functools import partial

import numpy as np

from crosschain._core.design import Design
from crosschain._core.validate import positive
from crosschain.montecarlo import _distributed
from crosschain.montecarlo._batch import Progress, run_one, run_states
from crosschain.montecarlo._criteria import check_run, integer_at_least
from crosschain.montecarlo._report import MonteCarloReport, RunResult, summarize


def draw_states(n: int, seed: int, box: float) -> np.ndarray:
    """The n initial states of a run: uniform in [-box, box]^5 from default_rng(seed), shape (n, 5)."""
    n = integer_at_least(n, "n", 1)
    seed = integer_at_least(seed, "seed", 0)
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
    n = integer_at_least(n, "n", 1)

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
    if design.unit_input:
        label += " unit-input"
    bar = Progress(n, label, progress)
    t0 = time.perf_counter()
    work = partial(run_states, design=design, method=method, dt=dt, t_max=t_max)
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
                     d2_point=d2_point, unit_input=design.unit_input)


__all__ = ["draw_states", "run_montecarlo", "run_one"]
