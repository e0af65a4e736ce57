"""Benchmarks of crosschain, each against a baseline measured in the same run.

``python bench/run.py`` (``make bench``) writes bench/results.json, the figures
docs/figures/bench_*.png and the table between ``<!-- bench:start -->`` and
``<!-- bench:end -->`` in README.md. ``python bench/run.py --quick --out
bench/tmp/results.json`` (``make bench-ci``) runs small sizes in under two minutes
and touches neither README.md nor bench/results.json (its figures go next to --out).

This file is the driver and the registry. Each section is a module bench/<module>.py with
``NAME``, ``run(quick) -> dict`` (JSON-able results, merged into results.json),
``rows(results) -> [(quantity, result, target, vs baseline), ...]`` (its README rows) and,
optionally, ``TARGETS`` (key -> (op, value, unit, what)); bench/report.py writes the outputs.
docs/performance.md says what each section measures and why.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common
import report
from _common import ROOT, log, rel

# section name (--sections) -> module in bench/; the order of the README table
REGISTRY = {
    "derive": "derivation",  # 1. python -m derive, per stage
    "controller": "controller",  # 2. u = K(x): one call and batches, NumPy / CasADi / C vs lambdify
    "onestate": "onestate",  # 2b. one state: the scalar kernels vs the NumPy kernel on a size-1 batch
    "cloop": "cloop",  # 2c. the generated C in a plain C loop vs CFeedback.call_batch
    "simulate": "simulate",  # 3. the paper's case, the 10,000-state Monte-Carlo
    "digital": "digital",  # 3c. the digital controller's step, Python (scalar kernel) and C
    "closed": "closed",  # 3a. closed-form phases vs the spectral hybrid: (51), Monte-Carlo, tune, quality
    "dask": "dask_mc",  # 3b. the streamed Monte-Carlo: Dask LocalCluster vs local processes
    "optimal": "optimal",  # 4./5. reach time over the minimum time; the tuned law
    "scaling": "scaling",  # 6. time per state vs batch size; reach time vs ||x0||
    "steer": "steer",  # 7. the rolling sphere steered: plans against the shortest path, their cost vs the old method
}
SECTIONS = tuple(REGISTRY)


def load(name: str):
    return importlib.import_module(REGISTRY[name])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small sizes (CI); never touches README.md")
    p.add_argument("--out", type=Path, default=None,
                   help="results file; default bench/results.json, with --quick bench/tmp/results.json")
    p.add_argument("--sections", default=",".join(SECTIONS),
                   help=f"comma-separated subset of {','.join(SECTIONS)}; a subset is merged into --out")
    p.add_argument("--skip", default="", help="comma-separated sections left out of --sections")
    p.add_argument("--no-readme", action="store_true", help="do not update README.md")
    args = p.parse_args(argv)
    skip = [s.strip() for s in args.skip.split(",") if s.strip()]
    sections = [s.strip() for s in args.sections.split(",") if s.strip() and s.strip() not in skip]
    for name, given in (("--sections", sections), ("--skip", skip)):
        bad = [s for s in given if s not in SECTIONS]
        if bad:
            p.error(f"{name}: unknown {', '.join(bad)}; choose from {', '.join(SECTIONS)}")
    if args.out is None:
        args.out = ROOT / "bench" / ("tmp/results.json" if args.quick else "results.json")
    out = args.out.resolve()
    if args.quick and out == (ROOT / "bench" / "results.json").resolve():
        p.error("--quick must not overwrite bench/results.json: pass --out")
    _common.FIG_DIR = (out.parent / "figures") if args.quick else ROOT / "docs" / "figures"
    _common.FIG_DIR.mkdir(parents=True, exist_ok=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res: dict = {}
    if set(sections) != set(SECTIONS) and out.is_file():  # a subset updates an earlier run's file
        res = json.loads(out.read_text(encoding="utf-8"))
        if bool(res.get("quick")) != bool(args.quick):
            p.error(f"--sections: {rel(out)} holds a {'quick' if res.get('quick') else 'full'} run; not merging")
    res.update({"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                "quick": bool(args.quick), "machine": report.machine()})
    res.pop("sections", None)
    res["sections_run"] = sections
    mods = {s: load(s) for s in SECTIONS}
    for s in sections:
        log(f"[{s}]")
        res.setdefault("section_loadavg", {})[s] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
        ts = time.perf_counter()
        res.update(mods[s].run(args.quick))
        res.setdefault("section_s", {})[s] = time.perf_counter() - ts
        res.setdefault("section_date", {})[s] = res["date"]
    targets = {k: v for m in mods.values() for k, v in getattr(m, "TARGETS", {}).items()}
    res["targets"] = report.check_targets(res, targets)
    res["total_s"] = time.perf_counter() - t0
    report.write_results(res, out)
    tab = report.table(res, mods.values())
    log("\n" + tab + "\n")
    log(f"results: {rel(out)} ({res['total_s']:.0f} s)")
    if not args.quick and not args.no_readme:
        if report.update_readme(tab, ROOT / "README.md"):
            log("README.md: table updated between the bench markers")
        else:
            log("README.md: markers <!-- bench:start --> / <!-- bench:end --> not found; table printed only")
        laws = report.laws_table(res)
        if laws and report.update_readme(laws, ROOT / "docs" / "performance.md", report.LAWS_START, report.LAWS_END):
            log("docs/performance.md: the four laws' table updated")
    missed = [k for k, v in res["targets"].items() if not v["met"]]
    if missed:
        log("targets missed: " + ", ".join(missed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
