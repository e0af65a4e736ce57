"""Reach-time distribution of the default law over many states of [-2, 2]^5 (``make reach-time-1e6``).

The default law (alpha = 1, gamma = pi, theta of (34), the law's own plan, simulate's
tolerances) from N states drawn by ``crosschain.montecarlo.draw_states(N, seed, 2)`` (the
Monte-Carlo suite's seed: its first 10,000 states are the suite's box-2 states), each run by
the closed-form event engine (crosschain._sim.batch.run_batch) in chunks over worker processes.
Success is the criterion of crosschain.montecarlo: the simulator reports the origin and
max|x_final_i| <= final_tolerance(x0) = min(1e-6 max(1, s)^3, 1e-3 s), s = max|x0_i|. Writes a
JSON summary and the histogram figure; prints the percentiles.

    python tools/reach_time_1e6.py [--n 1000000] [--seed 20240] [--jobs 2] [--json out/reach_time_1e6.json]
        [--figure docs/figures/montecarlo_reach_time_1e6.png]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from crosschain._sim.batch import run_batch  # noqa: E402
from crosschain.montecarlo import ABS_TOL, REL_TOL, default_t_max, draw_states  # noqa: E402

BOX = 2.0
CHUNK = 20_000
PERCENTILES = (0.0, 1.0, 5.0, 25.0, 50.0, 75.0, 95.0, 99.0, 99.9, 99.99, 100.0)



def _chunk(X: np.ndarray) -> dict:
    B = run_batch(X, alpha=1.0, gamma_index=1, t_max=default_t_max(BOX))
    err = np.max(np.abs(B.x_final), axis=1)
    s = np.max(np.abs(X), axis=1)  # final_tolerance(x0) of crosschain.montecarlo, for the whole chunk at once
    tol = np.minimum(ABS_TOL * np.maximum(1.0, s) ** 3, REL_TOL * s)
    ok = B.reached & (err <= tol) & np.array([not e for e in B.error])
    return {"ok": ok, "t": B.t_final, "sw": B.n_switches, "ph": B.n_phases, "err": err}


def run(n: int, seed: int, jobs: int) -> tuple[dict, np.ndarray]:
    """The summary and the reach times of the successful runs."""
    X = draw_states(n, seed, BOX)
    chunks = [X[i:i + CHUNK] for i in range(0, n, CHUNK)]
    t0 = time.perf_counter()
    if jobs == 1:
        parts = [_chunk(c) for c in chunks]
    else:
        with multiprocessing.get_context().Pool(jobs) as pool:
            parts = pool.map(_chunk, chunks)
    wall = time.perf_counter() - t0
    ok = np.concatenate([p["ok"] for p in parts])
    t = np.concatenate([p["t"] for p in parts])[ok]
    sw = np.concatenate([p["sw"] for p in parts])
    ph = np.concatenate([p["ph"] for p in parts])
    err = np.concatenate([p["err"] for p in parts])[ok]
    pct = {f"p{q:g}": float(np.percentile(t, q)) for q in PERCENTILES}
    failures = [X[i].tolist() for i in np.flatnonzero(~ok)[:20]]
    return {"n": n, "seed": seed, "box": BOX, "alpha": 1.0, "gamma": "pi", "t_max": default_t_max(BOX),
            "n_success": int(ok.sum()), "success_rate": float(ok.mean()), "reach_time_percentiles": pct,
            "reach_time_mean": float(t.mean()), "reach_time_std": float(t.std()),
            "max_switches": int(sw.max()), "switches_hist": np.bincount(sw).tolist(),
            "max_phases": int(ph.max()), "max_final_error": float(err.max()), "failures_first_20": failures,
            "wall_s": wall, "jobs": jobs, "states_per_s": n / wall}, t


def figure(res: dict, t: np.ndarray | None, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crosschain._plotting.style import save
    from crosschain.plots import use_style

    use_style()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.0), layout="constrained")
    a1.hist(t, bins=200, color="C0")
    a1.set_yscale("log")
    pct = res["reach_time_percentiles"]
    for k, ls in (("p50", "-"), ("p95", "--"), ("p99", ":"), ("p99.9", "-.")):
        a1.axvline(pct[k], color="k", ls=ls, lw=0.8, label=f"{k} = {pct[k]:.2f} s")
    a1.set_xlabel("reach time [s]")
    a1.set_ylabel("states")
    a1.set_title(rf"default law, {res['n']:,} states of $[-2, 2]^5$")
    a1.legend(fontsize=8)
    sw = np.array(res["switches_hist"])
    a2.bar(np.arange(sw.size), sw, color="C1")
    a2.set_yscale("log")
    a2.set_xlabel("mode changes")
    a2.set_ylabel("states")
    a2.set_title("mode changes per run")
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path, dpi=110)
    plt.close(fig)


def doc_text(res: dict) -> str:
    """The numbers of docs/montecarlo.md's section on this run."""
    pct = res["reach_time_percentiles"]
    keys = ("p0", "p1", "p5", "p25", "p50", "p75", "p95", "p99", "p99.9", "p99.99", "p100")
    names = ("min", "p1", "p5", "p25", "median", "p75", "p95", "p99", "p99.9", "p99.99", "max")
    hist = {k: v for k, v in enumerate(res["switches_hist"]) if v}
    return "\n".join([
        f"- reached the origin: {res['n_success']:,}/{res['n']:,}; largest final max|x_i| "
        f"{res['max_final_error']:.2g}; {res['wall_s']:.0f} s wall on {res['jobs']} processes "
        f"({res['states_per_s']:,.0f} states/s)",
        f"- reach time [s]: mean {res['reach_time_mean']:.3f}, standard deviation {res['reach_time_std']:.3f}",
        "", "| " + " | ".join(names) + " |", "|---" * len(names) + "|",
        "| " + " | ".join(f"{pct[k]:.3f}" for k in keys) + " |", "",
        "- mode changes: " + ", ".join(f"{v:,} runs with {k}" for k, v in hist.items())
        + f"; at most {res['max_phases']} phases a run"])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=1_000_000)
    p.add_argument("--seed", type=int, default=20240)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--json", type=Path, default=ROOT / "out" / "reach_time_1e6.json")
    p.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "montecarlo_reach_time_1e6.png")
    p.add_argument("--doc", type=Path, default=None, help="Markdown page whose numbers (between markers) are rewritten")
    args = p.parse_args(argv)
    if args.n < 1 or args.jobs < 1 or args.seed < 0:
        print("reach_time_1e6: --n and --jobs must be >= 1, --seed >= 0", file=sys.stderr)
        return 2
    res, t = run(args.n, args.seed, args.jobs)
    figure(res, t, args.figure)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=1) + "\n", encoding="utf-8")
    print(json.dumps({k: v for k, v in res.items() if k not in ("failures_first_20",)}, indent=1))
    if args.doc:
        from tools._pages import write_between

        write_between(args.doc, "reach-time-1e6", doc_text(res))
    return 0 if res["success_rate"] == 1.0 else 1


if __name__ == "__main__":
    sys.exit(main())
