"""``make digital-sweep``: the targets of DigitalController (docs/digital.md), measured.

Suites (as crosschain.montecarlo): 10,000 states of [-2, 2]^5 (seed 0), 1,000 of
[-10, 10]^5 (seed 1), the special states; both gamma; alpha in {0.5, 1, 2}; dt in
{1e-2, 1e-3}; each state on a user's exact ZOH loop. Writes out/digital_sweep.json and, with
--doc, the table of docs/digital_sweep.md (between its markers; --from-json redraws it).

    python tools/digital_sweep.py [--n2 10000] [--n10 1000] [--dts 1e-2,1e-3] [--jobs 2] [--out FILE]
                                  [--doc docs/digital_sweep.md] [--from-json FILE ...]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from crosschain.montecarlo import draw_states, special_states  # noqa: E402
from tools._pages import write_between  # noqa: E402
from tools.digital_study import hybrid_times, judge, run_zoh_scalar  # noqa: E402


def _states(suite: str, n2: int, n10: int, alpha: float, gamma: float) -> np.ndarray:
    if suite == "box2":
        return draw_states(10_000, 0, 2.0)[:n2]
    if suite == "box10":
        return draw_states(1_000, 1, 10.0)[:n10]
    return np.array([x for _, x in special_states(alpha=alpha, gamma=gamma)])


def _one(job):
    suite, alpha, gamma, dt, n2, n10 = job
    x0s = _states(suite, n2, n10, alpha, gamma)
    t0 = time.perf_counter()
    th = hybrid_times(x0s, alpha=alpha, gamma=gamma)
    t_max = float(np.nanmax(3 * th + 50 * dt)) * 1.5 + 10.0 if np.isfinite(th).any() else 1000.0
    # one scalar controller per state: each run stops when it is done, and the scalar step runs only
    # its own path, where the NumPy batch evaluates every branch for every state until the last is done
    res = run_zoh_scalar(x0s, dt=dt, alpha=alpha, gamma=gamma, t_max=t_max)
    out = judge(res, th, dt)
    out.update(suite=suite, alpha=alpha, gamma="pi" if gamma else "0", dt=dt, seconds=time.perf_counter() - t0,
               t_max=t_max)
    print(f"{suite:6s} alpha={alpha:<4} gamma={out['gamma']:<3} dt={dt:g}: done {out['done']}/{out['n']}, "
          f"in time {out['in_time']}, single-sample modes {out['single_sample_mode']}, "
          f"max changes {out['max_mode_changes']}, t/budget max {out['t_ratio_budget']['max']:.3f}, "
          f"contraction median {out['contraction_per_cycle']['median']:.3g} ({out['seconds']:.0f} s)", flush=True)
    return out


# the states a row ran are its "done" column's count: the first n of each seeded draw
SUITE_NAMES = {"special": "special", "box10": "[-10, 10]^5 (seed 1)", "box2": "[-2, 2]^5 (seed 0)"}


def table(results: list[dict]) -> str:
    """The Markdown table of docs/digital_sweep.md: one row per configuration of the sweep."""
    lines = ["| suite | dt | alpha | gamma | done (<= 1e-6) | in time | one-sample modes | max changes "
             "| t/budget max | contraction |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {SUITE_NAMES.get(r['suite'], r['suite'])} | {r['dt']:g} | {r['alpha']:g} | {r['gamma']} "
                     f"| {r['done']}/{r['n']} | {r['in_time']} | {r['single_sample_mode']} | {r['max_mode_changes']} "
                     f"| {r['t_ratio_budget']['max']:.3f} | {r['contraction_per_cycle']['median']:.3g} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n2", type=int, default=10_000)
    p.add_argument("--n10", type=int, default=1_000)
    p.add_argument("--dts", default="1e-2,1e-3")
    p.add_argument("--alphas", default="0.5,1,2")
    p.add_argument("--suites", default="special,box10,box2")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "out" / "digital_sweep.json")
    p.add_argument("--doc", type=Path, default=None, help="Markdown page whose table is rewritten")
    p.add_argument("--from-json", type=Path, nargs="+", default=None,
                   help="render the table of earlier runs (their rows in the order given), run nothing")
    a = p.parse_args(argv)
    if a.from_json is not None:
        results = [r for f in a.from_json for r in json.loads(f.read_text())["runs"]]
        print(table(results))
        if a.doc:
            write_between(a.doc, "digital-sweep", table(results))
        return 0
    jobs = [(s, float(al), g, float(dt), a.n2, a.n10) for dt in a.dts.split(",") for s in a.suites.split(",")
            for al in a.alphas.split(",") for g in (0.0, math.pi)]
    a.out.parent.mkdir(parents=True, exist_ok=True)
    results = []
    with ProcessPoolExecutor(a.jobs) as ex:
        for r in ex.map(_one, jobs):  # the file is rewritten after every configuration: a long
            results.append(r)  # sweep that is stopped keeps what it measured
            ok = all(q["in_time"] == q["n"] and q["single_sample_mode"] == 0 for q in results)
            a.out.write_text(json.dumps({"criteria_met": ok, "complete": len(results) == len(jobs),
                                         "runs": results}, indent=1) + "\n")
    print(f"criteria met: {ok}; wrote {a.out}")
    if a.doc:
        write_between(a.doc, "digital-sweep", table(results))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
