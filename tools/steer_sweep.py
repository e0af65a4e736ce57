"""Steering sweeps (make steer-sweep): seeded (q0, q_target) pairs per built-in system, each plan replayed.

Every plan of ``crosschain.steer`` is replayed on an independent model: the system's two fields
written here from their published form (not crosschain's generated code), integrated segment by
segment with DOP853 (scipy's Fortran code, rtol 1e-12, atol 1e-14), another integrator than the
one that planned (closed forms, the extrapolation integrator); a pair counts as reached only when
the replay ends within ``tol`` of the goal by the distance written here too (the chart's max-norm,
angles wrapped; the sphere: max(position / rho, rotation angle)).

The pairs run on the Monte-Carlo engine (``crosschain.montecarlo.stream_chunks``): chunks of
consecutive pair indices, locally (``--jobs``) or on Dask (``--scheduler``). Pair k of a set is
drawn from ``numpy.random.default_rng([seed, set_index, k])``, so a chunk's rows depend on
(seed, set, k) only and the report is the same bits whatever the chunking or the scheduler.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import crosschain
from crosschain.montecarlo import stream_chunks

sys.path.insert(0, str(Path(__file__).resolve().parent))
import steer_regions as regions

RTOL, ATOL = 1e-12, 1e-14  # DOP853 per segment: ~1e-12 a segment, ~1e-10 over the longest plans, << tol


def _dop853(rhs, q0, t, u):
    """The end state of u held on the grid t, by DOP853 on q_dot = rhs(q, u), one call per segment."""
    from scipy.integrate import ode

    r = ode(lambda _t, q, uk: rhs(q, uk)).set_integrator("dop853", rtol=RTOL, atol=ATOL, nsteps=100_000)
    q = np.array(q0, dtype=float)
    for h, uk in zip(np.diff(t), u, strict=True):
        if h <= 0:
            continue
        r.set_initial_value(q, 0.0).set_f_params(uk.tolist())
        q = r.integrate(h)
        if not r.successful():
            return np.full_like(q, math.nan)
    return q


def replay_distance(set_name: str, q0, goal, t, u) -> float:
    """The distance of the replayed end state from the goal (nan when the integrator failed)."""
    model = regions.REPLAY[regions.SETS[set_name].model]
    end = _dop853(model.rhs_of(regions.SETS[set_name].params), q0, t, u)
    return float(model.distance(end, goal, regions.SETS[set_name].params)) if np.all(np.isfinite(end)) else math.nan


@dataclass(frozen=True)
class SweepConfig:
    """One set's sweep (picklable: what every chunk needs)."""

    set_name: str
    n: int
    seed: int
    tol: float
    dt: float
    chunk_size: int

    def chunks(self):
        for k, start in enumerate(range(0, self.n, self.chunk_size)):
            yield k, start, min(start + self.chunk_size, self.n)


def run_pair(cfg: SweepConfig, k: int) -> dict:
    """Steer pair k of the set and replay it; one row of the report."""
    spec = regions.SETS[cfg.set_name]
    system = spec.system()
    rng = np.random.default_rng([cfg.seed, regions.SET_INDEX[cfg.set_name], k])
    q0, qt = spec.draw(rng, system)
    row = {"k": k, "q0": q0.tolist(), "q_target": qt.tolist()}
    t0 = time.perf_counter()
    try:
        res = crosschain.steer(system, q0, qt, dt=cfg.dt, tol=cfg.tol)
    except (RuntimeError, ValueError) as exc:
        row.update(reached=False, error=str(exc), wall=time.perf_counter() - t0)
        return row
    wall = time.perf_counter() - t0
    replay = replay_distance(cfg.set_name, q0, res.goal, res.t, res.u)
    contraction = res.contraction
    row.update(
        reached=bool(res.reached and replay <= cfg.tol), model_reached=res.reached, replay=replay,
        model_distance=float(res.distances[-1]), kinds={p: res.phases.count(p) for p in sorted(set(res.phases))},
        iterations=res.iterations, local_iterations=res.phases.count("local"), time=res.time,
        length=res.path_length, segments=len(res.u), size0=float(res.sizes[0]) if np.isfinite(res.sizes[0]) else None,
        contraction=[float(c) for c in contraction if np.isfinite(c)],
        local_contraction=[float(s.contraction) for s in res.segments
                           if s.kind == "local" and np.isfinite(s.contraction)],
        moved=float(res.distances[0]), wall=wall,
        note=res.note)
    return row


def run_chunk(cfg: SweepConfig, start: int, stop: int) -> list[dict]:
    return [run_pair(cfg, k) for k in range(start, stop)]


def _q(vals, p):
    return float(np.percentile(vals, p)) if len(vals) else math.nan


def summarize(cfg: SweepConfig, rows: list[dict]) -> dict:
    ok = [r for r in rows if r["reached"]]
    contraction = np.concatenate([r["local_contraction"] for r in ok if r.get("local_contraction")] or [np.zeros(0)])
    return {
        "set": cfg.set_name, "region": regions.SETS[cfg.set_name].region, "n": len(rows), "reached": len(ok),
        "rate": len(ok) / max(1, len(rows)), "seed": cfg.seed, "tol": cfg.tol, "dt": cfg.dt,
        "iterations_median": _q([r["iterations"] for r in ok], 50), "iterations_max": max(
            (r["iterations"] for r in ok), default=0),
        "waypoints_median": _q([r["kinds"].get("waypoint", 0) for r in ok], 50),
        "contraction_median": _q(contraction, 50), "contraction_p90": _q(contraction, 90),
        "length_median": _q([r["length"] for r in ok], 50), "length_p90": _q([r["length"] for r in ok], 90),
        "time_median": _q([r["time"] for r in ok], 50), "distance0_median": _q([r["moved"] for r in ok], 50),
        "replay_max": max((r["replay"] for r in ok), default=math.nan),
        "wall_median_s": _q([r["wall"] for r in rows], 50), "wall_total_s": float(sum(r["wall"] for r in rows)),
        "failures": [{"k": r["k"], "why": r.get("error") or r.get("note") or "not reached",
                      "replay": r.get("replay"), "model_distance": r.get("model_distance")}
                     for r in rows if not r["reached"]][:10],
    }


def run_set(cfg: SweepConfig, *, jobs: int = 1, scheduler=None) -> tuple[dict, list[dict]]:
    """Every pair of one set on the Monte-Carlo engine; (summary, rows in pair order)."""
    if scheduler is not None:  # the workers import this module by value: tools/ is not installed
        import cloudpickle

        cloudpickle.register_pickle_by_value(sys.modules[__name__])
        cloudpickle.register_pickle_by_value(regions)
    rows = [row for part in stream_chunks(run_chunk, cfg, jobs=jobs, scheduler=scheduler) for row in part]
    return summarize(cfg, rows), rows


def sweep_table(report: dict) -> str:
    """The page's table (docs/steering.md, between its steer-sweep markers) of a sweep report."""
    lines = ["| set | region | reached (replayed) | iterations median / max (waypoints) | local contraction median / "
             "p90 | length median / p90 | plan time median | replay max | plan wall median |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, entry in report["sets"].items():
        s = entry["summary"]
        lines.append(f"| {name} | {s['region']} | {s['reached']}/{s['n']} | {s['iterations_median']:.0f} / "
                     f"{s['iterations_max']} ({s['waypoints_median']:.0f}) | {s['contraction_median']:.3g} / "
                     f"{s['contraction_p90']:.3g} | {s['length_median']:.3g} / {s['length_p90']:.3g} | "
                     f"{s['time_median']:.3g} | {s['replay_max']:.1e} | {s['wall_median_s']:.2f} s |")
    return "\n".join(lines) + f"\n\nseed {report['seed']}, tol {report['tol']:g}, dt {report['dt']:g}."


def _commit() -> str:
    """The git commit the sweep ran (what its numbers describe), or "" outside a repository."""
    import subprocess

    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="*", default=list(regions.SETS), choices=list(regions.SETS))
    ap.add_argument("--n", type=int, default=1000, help="pairs per set (default 1000)")
    ap.add_argument("--seed", type=int, default=18)
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--dt", type=float, default=1e-2)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--chunk", type=int, default=10, help="pairs per chunk")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address (default: local processes)")
    ap.add_argument("--out", type=Path, default=None, help="JSON report (summaries and rows)")
    ap.add_argument("--doc", type=Path, default=None, help="write the table into this page (its steer-sweep markers)")
    ap.add_argument("--from-json", type=Path, default=None, help="only write --doc from a saved report")
    ap.add_argument("--pairs", type=int, nargs="+", default=None,
                    help="only these pair indices of each set (a miss reproduced; one line a pair, no --doc)")
    args = ap.parse_args(argv)
    if args.pairs is not None:
        if args.doc or args.from_json:
            ap.error("--pairs: a subset of pairs writes no table (drop --doc, --from-json)")
        return _run_pairs(args)
    if args.from_json:
        from _pages import write_between

        write_between(args.doc, "steer-sweep", sweep_table(json.loads(args.from_json.read_text())))
        return 0
    report = {"seed": args.seed, "tol": args.tol, "dt": args.dt, "commit": _commit(), "sets": {}}
    ok = True
    for name in args.sets:
        cfg = SweepConfig(name, args.n, args.seed, args.tol, args.dt, args.chunk)
        t0 = time.perf_counter()
        summary, rows = run_set(cfg, jobs=args.jobs, scheduler=args.scheduler)
        summary["wall_s"] = time.perf_counter() - t0
        report["sets"][name] = {"summary": summary, "rows": rows}
        ok &= summary["rate"] == 1.0
        print(f"{name:15s} {summary['reached']}/{summary['n']} reached (replayed, max {summary['replay_max']:.2g}); "
              f"iterations median {summary['iterations_median']:.0f} (waypoints {summary['waypoints_median']:.0f}), "
              f"contraction median {summary['contraction_median']:.3g}, length median {summary['length_median']:.3g}, "
              f"time median {summary['time_median']:.3g}, plan wall median {summary['wall_median_s']:.2f} s, "
              f"{summary['wall_s']:.0f} s", flush=True)
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    if args.doc:
        from _pages import write_between

        write_between(args.doc, "steer-sweep", sweep_table(report))
    return 0 if ok else 1


def _run_pairs(args) -> int:
    """--pairs: the given pairs of each set, one line each; 0 when every one is reached on replay."""
    ok, report = True, {"seed": args.seed, "tol": args.tol, "dt": args.dt, "commit": _commit(), "sets": {}}
    for name in args.sets:
        cfg = SweepConfig(name, max(args.pairs) + 1, args.seed, args.tol, args.dt, args.chunk)
        rows = [run_pair(cfg, k) for k in args.pairs]
        report["sets"][name] = {"rows": rows}
        for r in rows:
            ok &= r["reached"]
            why = " ".join(filter(None, [r.get("note"), r.get("error")]))
            state = "reached" if r["reached"] else "MISSED"
            print(f"{name} {r['k']}: {state} (replay {r.get('replay', math.nan):.2g}, {r.get('kinds', {})}, "
                  f"{r['wall']:.1f} s) {why}".rstrip(), flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
