"""Memory and throughput of the streamed Monte-Carlo at 1e5, 1e6 and 1e7 states (``make montecarlo-memory``).

Work is chunked and streamed so that 1e8 states need memory for the summary
statistics only. Each run is one call in a fresh child process, so that its peak resident set is its own: the
merging process's peak (``ru_maxrss``) and the largest worker's (``RUSAGE_CHILDREN``). Two paths:

- ``streamed``: ``crosschain.montecarlo._distributed.run_streamed`` (what ``run_montecarlo`` takes
  above EXACT_LIMIT = 1e6 states and with a Dask scheduler): chunk summaries merged in order; up to
  1e6 states it also keeps the reach times (8 bytes a state) for exact percentiles.
- ``exact``: ``run_montecarlo`` at or below 1e6 states, which keeps one RunResult per state (the
  failures with their rerun commands, exact statistics).

Writes a JSON list, one row per run, and prints it.

    python tools/montecarlo_memory.py [--sizes 100000 1000000 10000000] [--exact-sizes 100000 1000000]
        [--jobs 2] [--seed 20240] [--json out/montecarlo_memory.json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

BOX = 2.0
PATHS = ("streamed", "exact")


def measure(n: int, seed: int, jobs: int, path: str) -> dict:
    """One run in this process: its report's outcome, wall time and peak memory."""
    from crosschain.montecarlo import run_montecarlo
    from crosschain.montecarlo._distributed import EXACT_LIMIT, run_streamed

    if path == "exact" and n > EXACT_LIMIT:
        raise ValueError(f"n: the exact path keeps every run, n <= {EXACT_LIMIT}, got {n}")
    before_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux
    t0 = time.perf_counter()
    if path == "streamed":
        rep = run_streamed(n, seed, BOX, jobs=jobs).report
    else:
        rep = run_montecarlo(n, seed, BOX, jobs=jobs, progress=False)
    wall = time.perf_counter() - t0
    return {
        "path": path, "n": n, "seed": seed, "box": BOX, "jobs": jobs, "wall_s": wall, "states_per_s": n / wall,
        "success_rate": rep.success_rate, "n_reached": round(rep.success_rate * n),
        "reach_time": rep.reach_time, "max_switches": rep.max_switches, "max_final_error": rep.max_final_error,
        "percentiles_exact": n <= EXACT_LIMIT,
        "parent_peak_mb_before_run": before_mb,
        "parent_peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "worker_peak_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024 if jobs > 1 else None,
        "loadavg_at_end": list(os.getloadavg()),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000, 10_000_000])
    p.add_argument("--exact-sizes", type=int, nargs="*", default=[100_000, 1_000_000])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--seed", type=int, default=20240)
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--one", choices=PATHS, help=argparse.SUPPRESS)  # the child: one run, JSON on stdout
    args = p.parse_args(argv)
    if min(args.sizes + args.exact_sizes) < 1 or args.jobs < 1 or args.seed < 0:
        print("montecarlo_memory: sizes and --jobs must be >= 1, --seed >= 0", file=sys.stderr)
        return 2
    if max(args.exact_sizes, default=0) > 1_000_000:
        print("montecarlo_memory: --exact-sizes must be <= 1000000 (EXACT_LIMIT)", file=sys.stderr)
        return 2
    if args.one:
        print(json.dumps(measure(args.sizes[0], args.seed, args.jobs, args.one)))
        return 0
    rows = []
    for path, n in [("exact", n) for n in args.exact_sizes] + [("streamed", n) for n in args.sizes]:
        out = subprocess.run([sys.executable, __file__, "--one", path, "--sizes", str(n), "--jobs", str(args.jobs),
                              "--seed", str(args.seed)], check=True, capture_output=True, text=True).stdout
        rows.append(json.loads(out))
        r = rows[-1]
        print(f"{path:>8} n = {n:>10,}: {r['wall_s']:8.1f} s, {r['states_per_s']:8.0f} states/s, reached "
              f"{r['n_reached']:,}/{n:,}, parent peak {r['parent_peak_mb']:.0f} MB, worker peak "
              f"{r['worker_peak_mb'] or 0:.0f} MB", file=sys.stderr, flush=True)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(rows, indent=1))
    return 0 if all(r["success_rate"] == 1.0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
