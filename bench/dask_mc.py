"""Section 3b: the streamed Monte-Carlo (crosschain.montecarlo._distributed) on a Dask LocalCluster of 2 worker
processes against the same engine on 2 local processes: states/s, the same report, and the memory
of the merge.

Memory: tracemalloc's peak of the driving process while it merges, for two run sizes with the
reach times kept (n <= EXACT_LIMIT: exact percentiles) and with the histogram only (the regime
above EXACT_LIMIT, forced here by lowering the limit): the histogram regime must not grow with n.
"""

from __future__ import annotations

import dataclasses
import json
import time
import tracemalloc

from _common import BOX, SEED, fmt, log

NAME = "dask"


def _same(a, b) -> bool:
    da, db = dataclasses.asdict(a), dataclasses.asdict(b)
    da.pop("elapsed_s")
    db.pop("elapsed_s")
    return json.dumps(da, sort_keys=True) == json.dumps(db, sort_keys=True)


def _peak(fn) -> tuple[object, int]:
    tracemalloc.start()
    try:
        out = fn()
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def run(quick: bool) -> dict:
    from crosschain.montecarlo import _distributed as D

    try:
        import distributed
    except ImportError:
        log("  dask not installed (crosschain[dask]): section skipped")
        return {"dask": {"skipped": "distributed not installed"}}
    n = 40 if quick else 1_000
    chunk = 10 if quick else 100
    t0 = time.perf_counter()
    local = D.run_streamed(n, SEED, BOX, jobs=2, chunk_size=chunk)
    local_s = time.perf_counter() - t0
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        client.run(lambda: __import__("crosschain.montecarlo"))  # workers import before the clock starts
        t0 = time.perf_counter()
        dk = D.run_streamed(n, SEED, BOX, chunk_size=chunk, scheduler=client)
        dask_s = time.perf_counter() - t0
    same = _same(local.report, dk.report)
    mem = {}
    sizes = (20, 40) if quick else (200, 800)
    limit = D.EXACT_LIMIT
    for regime, lim in (("exact", limit), ("histogram", 0)):
        D.EXACT_LIMIT = lim
        try:
            for m in sizes:
                _, peak = _peak(lambda m=m: D.run_streamed(m, SEED + 1, BOX, jobs=1, chunk_size=chunk))
                mem[f"{regime}_{m}"] = peak
        finally:
            D.EXACT_LIMIT = limit
    rate_l, rate_d = n / local_s, n / dask_s
    out = {"dask": {"n": n, "chunk_size": chunk, "local_2proc_s": local_s, "dask_2workers_s": dask_s,
                    "same_report": same, "merge_peak_bytes": mem,
                    "projection_1e6_s": 1e6 / rate_d, "projection_1e7_s": 1e7 / rate_d,
                    "summary_bytes_above_limit": int(local.histogram.nbytes)},
           "dask_states_per_s": rate_d, "dask_local_states_per_s": rate_l, "dask_over_local": rate_d / rate_l,
           "dask_same_report": same}
    log(f"  {n} states: local 2 processes {rate_l:.0f} states/s, Dask 2 workers {rate_d:.0f} states/s; "
        f"same report: {same}; merge peak {mem} bytes")
    return out


def rows(res: dict) -> list[tuple[str, str, str, str]]:
    if "dask_states_per_s" not in res:
        return []
    d = res["dask"]
    return [(f"Monte-Carlo on Dask (2 workers, {d['n']} states, chunks of {d['chunk_size']})",
             f"{fmt(res['dask_states_per_s'])} states/s", "same report as local",
             f"{fmt(res['dask_over_local'])}x local 2 processes; report identical: {res['dask_same_report']}")]
