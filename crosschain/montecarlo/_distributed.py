"""The Monte-Carlo in chunks, streamed: local worker processes or a Dask cluster, the same bits.

A run of n states is cut into chunks of ``chunk_size`` consecutive states. Chunk k draws its own
states: a fresh ``PCG64`` of the run's seed advanced by ``5 * start`` (one 64-bit output per
uniform double, five per state) gives exactly rows ``start:stop`` of today's up-front draw
``default_rng(seed).uniform(-box, box, (n, 5))`` (tested), so no state is ever shipped and no
worker holds more than one chunk. Each chunk is reduced where it ran to a :class:`ChunkSummary`
(counts, maxima, a reach-time histogram, its first failures, and the reach times themselves
while the run is small enough for exact percentiles), and the summaries are merged in chunk
order, whatever order they finish in: the report depends on (n, seed, box, design, chunk_size
) only, never on the scheduler or the number of workers.

Memory: the summaries in flight (at most ``window`` chunks) and the merged statistics; the
reach times are kept only when ``n <= EXACT_LIMIT`` (exact median and p95, the same report
as ``run_montecarlo``), above it the percentiles come from the histogram (log-spaced bins,
relative resolution ``10 ** (1 / BINS_PER_DECADE) - 1`` ~ 0.1 %).

Dask (``crosschain[dask]``) is imported only when a scheduler is given: an address
("tcp://host:8786") or a ``distributed.Client``.
"""

from __future__ import annotations

import math
import multiprocessing
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from crosschain._core.design import Design
from crosschain.montecarlo._batch import Progress, run_states  # what run_montecarlo runs on its batches
from crosschain.montecarlo._criteria import check_run, integer_at_least
from crosschain.montecarlo._report import MonteCarloReport, rerun_command

EXACT_LIMIT = 1_000_000  # up to this n the reach times are kept: exact percentiles
MAX_FAILURES = 100  # failures listed in the report (the first ones, in state order); all are counted
BINS_PER_DECADE = 1000
HIST_LO, HIST_HI = 1e-3, 1e7  # reach-time histogram range [s]; below / above go to the end bins
N_BINS = round(math.log10(HIST_HI / HIST_LO) * BINS_PER_DECADE)
DEFAULT_CHUNK = 2_000
DEFAULT_WINDOW = 16  # chunks in flight on Dask: the memory bound of the merge
CONNECT_TIMEOUT = "10s"


def hist_edges() -> np.ndarray:
    """Edges of the reach-time histogram: N_BINS log-spaced bins from HIST_LO to HIST_HI."""
    return HIST_LO * 10.0 ** (np.arange(N_BINS + 1) / BINS_PER_DECADE)


def draw_chunk(seed: int, box: float, start: int, stop: int) -> np.ndarray:
    """Rows start:stop of ``default_rng(seed).uniform(-box, box, (n, 5))``, without drawing the others."""
    bg = np.random.PCG64(np.random.SeedSequence(seed))
    bg.advance(5 * start)  # PCG64 draws one 64-bit output per double
    return np.random.Generator(bg).uniform(-box, box, size=(stop - start, 5))


@dataclass(frozen=True)
class RunConfig:
    """What every chunk needs to run its states (picklable, small)."""

    n: int
    seed: int
    box: float
    design: Design  # theta None: every state gets its angle (34)
    method: str
    dt: float
    t_max: float
    chunk_size: int
    keep_times: bool

    def chunks(self) -> Iterator[tuple[int, int, int]]:
        for k, start in enumerate(range(0, self.n, self.chunk_size)):
            yield k, start, min(start + self.chunk_size, self.n)


@dataclass
class ChunkSummary:
    """The statistics of one chunk (or of several merged, in order)."""

    n: int = 0
    n_ok: int = 0
    n_failed: int = 0
    max_switches: int = -1
    max_final_error: float = -math.inf  # over the successful runs
    t_min: float = math.inf
    t_max: float = -math.inf
    hist: np.ndarray = field(default_factory=lambda: np.zeros(N_BINS + 2, dtype=np.int64))  # +under, +over
    failures: list[dict] = field(default_factory=list)
    times: list[np.ndarray] = field(default_factory=list)  # reach times of the ok runs, when kept

    def merge(self, other: ChunkSummary) -> None:
        """Append other (the next chunk in state order)."""
        self.n += other.n
        self.n_ok += other.n_ok
        self.n_failed += other.n_failed
        self.max_switches = max(self.max_switches, other.max_switches)
        self.max_final_error = max(self.max_final_error, other.max_final_error)
        self.t_min = min(self.t_min, other.t_min)
        self.t_max = max(self.t_max, other.t_max)
        self.hist += other.hist
        self.failures += other.failures[: max(0, MAX_FAILURES - len(self.failures))]
        self.times += other.times


def _bin(times: np.ndarray) -> np.ndarray:
    """Histogram counts (under, N_BINS bins, over) of positive reach times."""
    idx = np.floor(np.log10(np.maximum(times, 1e-300) / HIST_LO) * BINS_PER_DECADE).astype(np.int64) + 1
    return np.bincount(np.clip(idx, 0, N_BINS + 1), minlength=N_BINS + 2)


def run_chunk(cfg: RunConfig, start: int, stop: int) -> ChunkSummary:
    """Simulate states start:stop of the run and reduce them to a ChunkSummary (runs on a worker)."""

    states = draw_chunk(cfg.seed, cfg.box, start, stop)
    s = ChunkSummary(n=stop - start)
    times = []
    d = cfg.design
    for r in run_states(states, d, cfg.method, cfg.dt, cfg.t_max):
        if r.n_switches >= 0:
            s.max_switches = max(s.max_switches, r.n_switches)
        if r.ok:
            s.n_ok += 1
            times.append(r.t_final)
            s.max_final_error = max(s.max_final_error, r.final_error)
        else:
            s.n_failed += 1
            if len(s.failures) < MAX_FAILURES:
                s.failures.append({"x0": r.x0, "reason": r.reason, "last_event": r.last_event,
                                   "rerun": rerun_command(r.x0, d.alpha, d.gamma, cfg.method, cfg.t_max, cfg.dt,
                                                          *d.plan, d.unit_input)})
    t = np.array(times, dtype=float)
    if t.size:
        s.t_min, s.t_max = float(t.min()), float(t.max())
        s.hist = _bin(t)
        if cfg.keep_times:
            s.times = [t]
    return s


def _quantile_from_hist(hist: np.ndarray, q: float, lo: float, hi: float) -> float:
    """The q-quantile (numpy's 'linear' rank, as np.percentile) located in the histogram, at its bin's
    geometric centre, clipped to the exact [min, max]."""
    total = int(hist.sum())
    rank = q * (total - 1)  # 0-based rank of the order statistic
    k = int(np.searchsorted(np.cumsum(hist), math.floor(rank) + 1))
    edges = hist_edges()
    if k == 0:
        return lo
    if k == N_BINS + 1:
        return hi
    return float(min(max(math.sqrt(edges[k - 1] * edges[k]), lo), hi))


def summary_stats(s: ChunkSummary) -> tuple[dict[str, float], bool]:
    """(reach_time dict as MonteCarloReport's, exact?) of a merged summary."""
    if s.n_ok == 0:
        return dict.fromkeys(("min", "median", "p95", "max"), math.nan), True
    if s.times:
        t = np.concatenate(s.times)
        return {"min": float(t.min()), "median": float(np.median(t)), "p95": float(np.percentile(t, 95)),
                "max": float(t.max())}, True
    return {"min": s.t_min, "median": _quantile_from_hist(s.hist, 0.5, s.t_min, s.t_max),
            "p95": _quantile_from_hist(s.hist, 0.95, s.t_min, s.t_max), "max": s.t_max}, False


def _client(scheduler):
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - the optional extra
        raise RuntimeError("scheduler: Dask is not installed; pip install 'crosschain[dask]'") from None
    if isinstance(scheduler, Client):
        return scheduler, False
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ValueError(f"scheduler: expected a Dask scheduler address or a distributed.Client, got {scheduler!r}")
    # the address is checked before a Client starts its IO loop: a malformed one is bad input, never a hang
    # or a timeout of the loop's start on a busy machine
    from distributed.comm import parse_address
    from distributed.comm.registry import get_backend

    try:
        scheme, location = parse_address(scheduler)
        get_backend(scheme)
    except ValueError as exc:
        raise ValueError(f"scheduler: {scheduler!r} is not a Dask address: {exc}") from None
    if any(c.isspace() for c in location) or not location:
        raise ValueError(f"scheduler: {scheduler!r} is not a Dask address (expected e.g. tcp://host:8786)")
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT), True
    except (OSError, TimeoutError, ValueError) as exc:  # a bad or unreachable address is bad input
        raise ValueError(f"scheduler: cannot connect to {scheduler!r}: {exc}") from None


def _stream_dask(run, cfg, scheduler, window: int) -> Iterator:
    """Submit the chunks (at most `window` in flight) and yield the summaries in chunk order."""
    from distributed import as_completed

    client, owned = _client(scheduler)
    try:
        chunks = list(cfg.chunks())  # (k, start, stop): three ints a chunk
        futures = {}
        for k, start, stop in chunks[:window]:
            futures[client.submit(run, cfg, start, stop, pure=False)] = k
        nxt = len(futures)
        pending: dict[int, object] = {}
        done = 0
        ac = as_completed(list(futures))
        for fut in ac:
            k = futures.pop(fut)
            pending[k] = fut.result()
            fut.release()
            while done in pending:  # in chunk order: the merge does not depend on completion order
                yield pending.pop(done)
                done += 1
            if nxt < len(chunks):
                k2, start, stop = chunks[nxt]
                f2 = client.submit(run, cfg, start, stop, pure=False)
                futures[f2] = k2
                ac.add(f2)
                nxt += 1
    finally:
        if owned:
            client.close()


def _call(args):
    run, cfg, start, stop = args
    return run(cfg, start, stop)


def _stream_local(run, cfg, jobs: int) -> Iterator:
    tasks = ((run, cfg, start, stop) for _k, start, stop in cfg.chunks())
    if jobs == 1:
        yield from map(_call, tasks)
        return
    with multiprocessing.get_context().Pool(jobs) as pool:
        yield from pool.imap(_call, tasks)  # imap returns the chunks in order


def stream_chunks(run, cfg, *, jobs: int = 1, scheduler=None, window: int = DEFAULT_WINDOW) -> Iterator:
    """``run(cfg, start, stop)`` on every chunk of ``cfg.chunks()``, the results in chunk order.

    The engine of every streamed sweep (this module's Monte-Carlo, the steering sweeps): local
    worker processes (``scheduler=None``) or a Dask cluster; ``run`` and ``cfg`` must pickle, and a
    chunk's result may depend on (cfg, start, stop) only, so the merged report is the same bits
    whatever the scheduler, the number of workers or the order in which the chunks finish.
    """
    if scheduler is None:
        return _stream_local(run, cfg, jobs)
    return _stream_dask(run, cfg, scheduler, window)


@dataclass
class StreamedReport:
    """The report of a streamed run: a ``MonteCarloReport`` plus what streaming adds.

    Attributes
    ----------
    report : MonteCarloReport
        As ``run_montecarlo`` returns it; ``failures`` lists the first MAX_FAILURES failed runs.
    n_failures : int
        All failed runs.
    percentiles_exact : bool
        The reach-time median and p95 are exact (n <= EXACT_LIMIT) or located in the histogram.
    histogram : numpy.ndarray, shape (N_BINS + 2,)
        Reach-time counts: below HIST_LO, the bins of :func:`hist_edges`, above HIST_HI.
    chunk_size : int
        States per chunk.
    """

    report: object
    n_failures: int
    percentiles_exact: bool
    histogram: np.ndarray
    chunk_size: int


def run_streamed(n: int, seed: int, box: float, *, design: Design | None = None, alpha: float = 1.0,
                 gamma: float = math.pi, method: str = "hybrid", jobs: int = 1, t_max: float | None = None,
                 dt: float = 1e-3, direction: int = 0, d2_point: int = 0, scheduler=None,
                 chunk_size: int = DEFAULT_CHUNK, window: int | None = None, progress: bool = False) -> StreamedReport:
    """The Monte-Carlo of ``run_montecarlo`` in chunks: local processes (``scheduler=None``) or Dask.

    Parameters
    ----------
    n, seed, box, design, alpha, gamma, method, t_max, dt, direction, d2_point
        As ``crosschain.montecarlo.run_montecarlo``.
    jobs : int
        Local worker processes (unused with a scheduler).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address or client; None runs locally.
    chunk_size : int
        States per chunk, >= 1. The report does not depend on it.
    window : int, optional
        Chunks in flight on Dask (the memory bound of the merge); default DEFAULT_WINDOW.
    progress : bool
        Progress bar on stderr.

    Returns
    -------
    StreamedReport
    """

    n = integer_at_least(n, "n", 1)
    seed, box, design, method, jobs, progress, dt, t_max = check_run(
        seed, box, design=design, alpha=alpha, gamma=gamma, direction=direction, d2_point=d2_point, method=method,
        jobs=jobs, progress=progress, dt=dt, t_max=t_max)
    chunk_size = integer_at_least(chunk_size, "chunk_size", 1)
    cfg = RunConfig(n=n, seed=seed, box=box, design=design, method=method, dt=dt, t_max=t_max,
                    chunk_size=chunk_size, keep_times=n <= EXACT_LIMIT)
    bar = Progress(cfg.n, f"montecarlo (chunks of {cfg.chunk_size})", progress)
    t0 = time.perf_counter()
    window = DEFAULT_WINDOW if window is None else integer_at_least(window, "window", 1)
    total = ChunkSummary()
    for part in stream_chunks(run_chunk, cfg, jobs=jobs, scheduler=scheduler, window=window):
        total.merge(part)
        bar.update(total.n)
    rt, exact = summary_stats(total)
    direction, d2_point = design.plan
    rep = MonteCarloReport(
        n=cfg.n, seed=cfg.seed, box=cfg.box, alpha=design.alpha, gamma=design.gamma, method=cfg.method,
        success_rate=total.n_ok / cfg.n, reach_time=rt, max_switches=total.max_switches,
        max_final_error=total.max_final_error if total.n_ok else math.nan, failures=total.failures,
        elapsed_s=time.perf_counter() - t0, t_max=cfg.t_max, dt=cfg.dt, direction=direction,
        d2_point=d2_point, unit_input=design.unit_input)
    return StreamedReport(rep, total.n_failed, exact, total.hist, cfg.chunk_size)


__all__ = ["EXACT_LIMIT", "MAX_FAILURES", "ChunkSummary", "RunConfig", "StreamedReport", "draw_chunk", "hist_edges",
           "run_chunk", "run_streamed", "stream_chunks"]
