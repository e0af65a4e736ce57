"""Section 7: steering the rolling sphere, short and fast: plans against the shortest path, and their cost.

Two seeded sets, as ``make sphere-sweep``'s: near (target at random in a disc of 5 rho, the start
within 0.1 rho and 0.3 rad of it) and far (start in a disc of 5 rho, uniform orientation, to the
identity). For every state: ``crosschain.steer`` (the plan), ``steer(..., refine=True)`` (polished by
IPOPT), and the method before the shortest plans (bench/_steer_baseline.py, main at fa283b5), each
replayed on the independent model of tools/sphere_sweep.py. The yardstick of the lengths is the
shortest path IPOPT finds on the exact kinematics (crosschain.optimal.shortest_path, 60 constant
inputs) from the plan, from the baseline's plan and from random starts, and the refined plan (IPOPT
from the plan split exactly into 60 pieces), the shortest kept (a local optimum: an upper bound of
the true shortest). The cost of a plan is the CPU time of the calling
thread (time.thread_time: what the plan costs, whatever else runs on the machine), best of 3 calls;
the baseline's from one call, on the same states in the same run.

The other machines: the pairs of ``make steer-sweep`` (tools/steer_regions.py; the snake's and the
trailers' starts within their local radius of the target, Monge's and the body's anywhere in their
box), the CPU time of a plan (one call after a warm-up on another pair), each plan reached on the
model (the sweep replays them on independent fields).
"""

from __future__ import annotations

import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from types import SimpleNamespace

import numpy as np
from _common import ROOT, fmt, log, stats, target_row

import crosschain
from crosschain.optimal import plan_guess, shortest_path
from crosschain.systems import RollingSphere

sys.path.insert(0, str(ROOT / "tools"))
import _steer_baseline
import steer_regions
from sphere_sweep import near_state, random_state, replay_errors

NAME = "steer"
SEED = 2112
TOL = 1e-8
INTERVALS = 60
IDENTITY = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
TARGETS = {
    "steer_near_ratio_median": ("<=", 1.5, "", "near set: rolled distance / shortest path found, median"),
    "steer_far_ratio_median": ("<=", 1.2, "", "far set: rolled distance / shortest path found, median"),
    "steer_near_cpu_ms_median": ("<=", 20.0, "ms", "near plan: CPU time, median (the baseline's beside it)"),
    "steer_far_cpu_ms_median": ("<=", 5.0, "ms", "far plan: CPU time, median (the baseline's beside it)"),
}
# the other machines' sets: near ones (start within the local radius) against 20 ms, far ones against 5 ms
MACHINE_SETS = {"snake": "near", "snake-unequal": "near", "trailer": "near", "trailer-small": "near",
                "monge": "far", "body": "far"}
TARGETS.update({f"steer_{name.replace('-', '_')}_cpu_ms_median": ("<=", 20.0 if kind == "near" else 5.0, "ms",
                                                                   f"{name}: {kind} plan, CPU time, median")
                for name, kind in MACHINE_SETS.items()})


def _sets(quick: bool) -> dict:
    rng = np.random.default_rng(SEED)
    n_near, n_far = (2, 2) if quick else (40, 40)
    near = []
    for _ in range(n_near):
        qt = random_state(rng, 5.0)
        near.append((near_state(rng, qt, 0.1, 0.3), qt))
    far = [(random_state(rng, 5.0), IDENTITY) for _ in range(n_far)]
    return {"near": near, "far": far}


def _cpu(fn, repeat: int):
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.thread_time()
        out = fn()
        best = min(best, time.thread_time() - t0)
    return best, out


def _replayed(q0, qt, t, u) -> float:
    return max(replay_errors(q0, qt, t, u, 1.0))


def _plans(q0, qt) -> dict:
    """The three plans of one state, their costs, lengths and replay errors."""
    ball = RollingSphere()
    cpu, res = _cpu(lambda: crosschain.steer(ball, q0, qt, tol=TOL), 3)
    t0 = time.perf_counter()
    crosschain.steer(ball, q0, qt, tol=TOL)
    wall = time.perf_counter() - t0
    cpu_r, ref = _cpu(lambda: crosschain.steer(ball, q0, qt, tol=TOL, refine=True), 1)
    cpu_b, (tb, ub, reached_b) = _cpu(lambda: _steer_baseline.steer(ball, q0, qt, tol=TOL), 1)
    length_b = float(np.sum(np.diff(tb) * np.hypot(ub[:, 0], ub[:, 1])))
    return {"cpu_s": cpu, "wall_s": wall, "cpu_refine_s": cpu_r, "cpu_baseline_s": cpu_b,
            "length": res.rolled_distance, "length_refine": ref.rolled_distance, "length_baseline": length_b,
            "phases": res.phases, "reached": bool(res.reached), "reached_refine": bool(ref.reached),
            "reached_baseline": reached_b, "replay": _replayed(q0, qt, res.t, res.u),
            "replay_refine": _replayed(q0, qt, ref.t, ref.u), "replay_baseline": _replayed(q0, qt, tb, ub),
            "refine_status": ref.refinement.status if ref.refinement is not None else "",
            "t": res.t.tolist(), "u": res.u.tolist(), "tb": tb.tolist(), "ub": ub.tolist()}


def _shortest(args) -> dict:
    """The shortest path IPOPT finds from the plan, the baseline's plan and random starts."""
    q0, qt, plan, base, n_random, seed = args
    ball = RollingSphere()
    rng = np.random.default_rng(seed)
    guesses = [_resampled(*plan), _resampled(*base)]
    guesses += [rng.normal(scale=2.0, size=(INTERVALS, 2)) for _ in range(n_random)]
    best = shortest_path(ball, q0, qt, n=INTERVALS, guesses=guesses)
    return {"shortest": best.length, "converged": best.guesses_converged, "guesses": len(guesses) + 1}


def _resampled(t, u) -> np.ndarray:
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    return plan_guess(SimpleNamespace(t=t, u=u, time=float(t[-1] - t[0])), INTERVALS)  # a steer result's fields


def run(quick: bool) -> dict:
    sets = _sets(quick)
    crosschain.steer(RollingSphere(), *sets["near"][0])  # warm up: the table, the CasADi functions
    out: dict = {"steer_states": {k: len(v) for k, v in sets.items()}}
    n_random = 1 if quick else 4
    for name, pairs in sets.items():
        t0 = time.perf_counter()
        rows = [_plans(q0, qt) for q0, qt in pairs]
        log(f"  {name}: {len(rows)} plans ({time.perf_counter() - t0:.0f} s)")
        jobs = [(q0, qt, (r["t"], r["u"]), (r["tb"], r["ub"]), n_random, SEED + k)
                for k, ((q0, qt), r) in enumerate(zip(pairs, rows, strict=True))]
        t0 = time.perf_counter()
        with ProcessPoolExecutor(2) as pool:
            best = list(pool.map(_shortest, jobs))
        log(f"  {name}: shortest paths ({time.perf_counter() - t0:.0f} s)")
        out.update(_summary(name, rows, best))
    out.update(_machines(quick))
    return out


def _machines(quick: bool) -> dict:
    """CPU time a plan (best of 3 calls, as the sphere's rows) on each other machine's sweep pairs; how many reached."""
    n = 3 if quick else 10  # odd: the median is a plan's, not the mean of a one-iteration and a waypoint plan
    out: dict = {}
    for name in MACHINE_SETS:
        spec = steer_regions.SETS[name]
        system = spec.system()
        rng = np.random.default_rng([SEED, steer_regions.SET_INDEX[name]])
        pairs = [spec.draw(rng, system) for _ in range(n + 1)]
        crosschain.steer(system, *pairs[0], tol=TOL)  # warm up: the jets' and the landing's CasADi functions
        cpu, reached = [], 0
        t0 = time.perf_counter()
        for q0, qt in pairs[1:]:
            c, res = _cpu(lambda s=system, q0=q0, qt=qt: crosschain.steer(s, q0, qt, tol=TOL), 3)
            cpu.append(c)
            reached += bool(res.reached)
        log(f"  {name}: {n} plans ({time.perf_counter() - t0:.0f} s)")
        key = f"steer_{name.replace('-', '_')}"
        out[f"{key}_cpu_ms_median"] = float(1e3 * np.median(cpu))
        out[f"{key}_cpu_ms"] = stats(1e3 * np.array(cpu))
        out[f"{key}_reached"], out[f"{key}_n"] = reached, n
    return out


def _summary(name: str, rows: list, best: list) -> dict:
    # the yardstick: the shortest of IPOPT's solutions, the refined plan's among them (IPOPT on the exact
    # kinematics from the plan split exactly into 60 pieces, where the resampled guesses may stray)
    s = np.fmin(np.array([b["shortest"] for b in best]), np.array([r["length_refine"] for r in rows]))
    col = {k: np.array([r[k] for r in rows], dtype=float) for k in
           ("cpu_s", "wall_s", "cpu_refine_s", "cpu_baseline_s", "length", "length_refine", "length_baseline",
            "replay", "replay_refine", "replay_baseline")}
    ok = np.array([r["reached"] and r["replay"] <= TOL for r in rows])
    ok_r = np.array([r["reached_refine"] and r["replay_refine"] <= TOL for r in rows])
    ok_b = np.array([r["reached_baseline"] and r["replay_baseline"] <= TOL for r in rows])
    p = f"steer_{name}"
    return {
        f"{p}_reached": int(ok.sum()), f"{p}_reached_refine": int(ok_r.sum()), f"{p}_reached_baseline": int(ok_b.sum()),
        f"{p}_ratio_median": float(np.median(col["length"] / s)),
        f"{p}_ratio": stats(col["length"] / s), f"{p}_ratio_refine": stats(col["length_refine"] / s),
        f"{p}_ratio_baseline": stats(col["length_baseline"] / s), f"{p}_shortest": stats(s),
        f"{p}_shortest_converged": [b["converged"] for b in best],
        f"{p}_cpu_ms": stats(1e3 * col["cpu_s"]), f"{p}_wall_ms": stats(1e3 * col["wall_s"]),
        f"{p}_cpu_refine_ms": stats(1e3 * col["cpu_refine_s"]),
        f"{p}_cpu_baseline_ms": stats(1e3 * col["cpu_baseline_s"]),
        f"{p}_cpu_ms_median": float(1e3 * np.median(col["cpu_s"])),
        f"{p}_cpu_over_baseline": float(np.median(col["cpu_s"]) / np.median(col["cpu_baseline_s"])),
        f"{p}_replay_max": float(col["replay"].max()), f"{p}_replay_refine_max": float(col["replay_refine"].max()),
        f"{p}_phases": sorted({"+".join(r["phases"]) for r in rows}),
        f"{p}_refine_accepted": int(sum(r["refine_status"] != "" and r["length_refine"] < r["length"] for r in rows)),
    }


def rows(res: dict) -> list[tuple[str, str, str, str]]:
    out = []
    for name, what in (("near", "near the target (0.1 rho, 0.3 rad)"), ("far", "far (disc of 5 rho, any orientation)")):
        p = f"steer_{name}"
        if f"{p}_ratio_median" not in res:
            continue
        n = res["steer_states"][name]
        rb, rr = res[f"{p}_ratio_baseline"], res[f"{p}_ratio_refine"]
        out += target_row(res, f"steer, {what}: rolled / shortest path, median of {n}", f"{p}_ratio_median", "",
                          f"baseline {fmt(rb.get('median', math.nan))}; `refine=True` "
                          f"{fmt(rr.get('median', math.nan))}; reached (replayed) {res[f'{p}_reached']}/{n}, "
                          f"refined {res[f'{p}_reached_refine']}/{n}")
        c, cb = res[f"{p}_cpu_ms"], res[f"{p}_cpu_baseline_ms"]
        wall, refine = res[f"{p}_wall_ms"].get("median", math.nan), res[f"{p}_cpu_refine_ms"].get("median", math.nan)
        out += target_row(res, f"steer, {what}: CPU time a plan, median", f"{p}_cpu_ms_median", "ms",
                          f"baseline {fmt(cb.get('median', math.nan))} ms ({fmt(1 / res[f'{p}_cpu_over_baseline'])}x); "
                          f"p90 {fmt(c.get('p90', math.nan))} ms; wall {fmt(wall)} ms; `refine=True` {fmt(refine)} ms")
    for name, kind in MACHINE_SETS.items():
        key = f"steer_{name.replace('-', '_')}"
        if f"{key}_cpu_ms_median" in res:
            c = res[f"{key}_cpu_ms"]
            out += target_row(res, f"steer, {name} ({kind} pairs of `make steer-sweep`): CPU time a plan, median",
                              f"{key}_cpu_ms_median", "ms", f"p90 {fmt(c.get('p90', math.nan))} ms; reached "
                              f"{res[f'{key}_reached']}/{res[f'{key}_n']}")
    return out
