"""The tables of docs/montecarlo_suite.md from the JSON of ``crosschain montecarlo --suite full --json``.

``make montecarlo`` writes out/montecarlo.json and then runs

    python tools/montecarlo_tables.py out/montecarlo.json --doc docs/montecarlo_suite.md

which rewrites the text between the page's markers: one table for the law's own plan (box,
gamma, alpha), one for the forced plans (direction, d2_point, gamma), and every failure with
its rerun command. Without --doc the tables are printed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # run as a script: tools/ is not a package on the path
    sys.path.insert(0, str(ROOT))
from tools._pages import write_between  # noqa: E402

STATS = "| reached | T min | T median | T p95 | T max | max mode changes | max final max\\|x_i\\| | wall [s] |"


def _gamma(g: float) -> str:
    return "pi" if g else "0"


def _stats(r: dict) -> str:
    rt, n_ok = r["reach_time"], round(r["success_rate"] * r["n"])
    return (f"| {n_ok}/{r['n']} | {rt['min']:.2f} | {rt['median']:.2f} | {rt['p95']:.2f} | {rt['max']:.2f} "
            f"| {r['max_switches']} | {r['max_final_error']:.1e} | {r['elapsed_s']:.0f} |")


def tables(reports: list[dict]) -> str:
    """The Markdown of the suite: own-plan table, forced-plan table, failures."""
    own = [r for r in reports if not (r["direction"] or r["d2_point"])]
    forced = [r for r in reports if r["direction"] or r["d2_point"]]
    lines = ["The law's own plan (`direction = d2_point = 0`), hybrid simulator, times in seconds:", "",
             "| box | N | gamma | alpha " + STATS, "|---" * 12 + "|"]
    lines += [f"| {r['box']:g} | {r['n']} | {_gamma(r['gamma'])} | {r['alpha']:g} " + _stats(r) for r in own]
    lines += ["", "The forced plans, alpha = 1, on the first states of the box-2 draw:", "",
              "| direction | d2_point | gamma " + STATS, "|---" * 11 + "|"]
    lines += [f"| {r['direction']:+d} | {r['d2_point']:+d} | {_gamma(r['gamma'])} " + _stats(r) for r in forced]
    total = sum(r["n"] for r in reports)
    ok = sum(round(r["success_rate"] * r["n"]) for r in reports)
    lines += ["", f"{ok:,} of {total:,} runs reach the origin, each within its `final_tolerance(x0)`."]
    failures = [(r, f) for r in reports for f in r["failures"]]
    for r, f in failures:
        lines += ["", f"- plan ({r['direction']:+d}, {r['d2_point']:+d}), gamma = {_gamma(r['gamma'])}, "
                      f"alpha = {r['alpha']:g}: {f['reason']}", f"  rerun: `{f['rerun']}`"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("json", type=Path, help="the output of crosschain montecarlo --suite full --json")
    p.add_argument("--doc", type=Path, default=None, help="Markdown page whose tables are rewritten")
    a = p.parse_args(argv)
    try:
        reports = json.loads(a.json.read_text())["reports"]
    except (OSError, ValueError, KeyError) as exc:
        print(f"montecarlo_tables: {a.json}: {exc}", file=sys.stderr)
        return 2
    text = tables(reports)
    print(text)
    if a.doc:
        write_between(a.doc, "montecarlo-suite", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
