"""Steering against the best alternative (make steer-compare): IPOPT shortest paths and published figures.

Per set of tools/steer_regions.py, seeded pairs (the sweep's first pairs): the steer plan's
iterations, contraction per iteration, length and time, against ``crosschain.optimal.shortest_path``
on the system's own kinematics from two starts (the plan resampled, seeded random inputs of the
plan's length); the length ratio steer / best found. At unit speed a length is also the time under
|u| <= 1, so the ratio holds for minimum time as well. IPOPT finds local optima: the shortest found
is an upper bound of the true shortest length.

Two published figures: the Ishikawa laboratory's snake moving 5 m sideways, perpendicular to its
body (head (0, 0) -> (0, 5), heading 0); the Zuyev-Grushkovskaya trailer from their aligned start
(-0.2, -0.2, 45, 45, 45 deg) with the TurtleBot3 geometry and limits (0.22 m/s, 2.84 rad/s), whose
controller moves z1 from -0.2000 to -0.19992 in 12 s.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import crosschain
from crosschain.optimal import plan_guess, random_guess, shortest_path
from crosschain.systems import ThreeLinkSnake, TwoTrailer

sys.path.insert(0, str(Path(__file__).resolve().parent))
import steer_regions as regions

TURTLEBOT = {"d0": 0.115, "l1": 0.082, "d1": 0.084, "l2": 0.089}  # m (the thesis code's geometry)
TURTLEBOT_LIMITS = (0.22, 2.84)  # m/s, rad/s


def compare_pair(system, q0, qt, *, grid: int, rng) -> dict:
    t0 = time.perf_counter()
    res = crosschain.steer(system, q0, qt)
    wall = time.perf_counter() - t0
    row = {"reached": res.reached, "iterations": res.iterations, "waypoints": res.phases.count("waypoint"),
           "contraction_median": float(np.nanmedian(res.contraction)) if len(res.contraction) else None,
           "length": res.path_length, "time": res.time, "plan_wall_s": wall}
    if not res.reached:
        return row
    t0 = time.perf_counter()
    ref = crosschain.steer(system, q0, qt, refine=True)  # the law's plan polished by IPOPT, replayed again
    refined = ref.path_length if ref.reached else None
    row.update(length_refined=refined, refine_wall_s=time.perf_counter() - t0)
    t0 = time.perf_counter()
    best = shortest_path(system, q0, qt, n=grid, guesses={"plan": plan_guess(res, grid),
                                                            "random": random_guess(rng, grid, res.path_length)})
    # the yardstick: the shortest of IPOPT's solutions and the refined plan (a reached plan is a path too)
    shortest = min(best.length if best.success else math.inf, refined or math.inf)
    row.update(shortest=shortest, ipopt=best.length, from_plan=best.lengths.get("plan"),
               from_random=best.lengths.get("random"), ipopt_wall_s=time.perf_counter() - t0,
               ratio=res.path_length / shortest if math.isfinite(shortest) else None,
               ratio_refined=refined / shortest if refined and math.isfinite(shortest) else None)
    return row


def snake_sideways() -> dict:
    """Ishikawa's demonstration: the head 5 m sideways at heading 0, the zig-zag shape (1, -1) kept."""
    snake = ThreeLinkSnake()
    q0, qt = np.array([0.0, 0.0, 0.0, 1.0, -1.0]), np.array([0.0, 5.0, 0.0, 1.0, -1.0])
    t0 = time.perf_counter()
    res = crosschain.steer(snake, q0, qt, max_iterations=2000)
    head = res.q[:, :2]
    return {"reached": res.reached, "distance": float(res.distances[-1]), "time": res.time,
            "length": res.path_length, "segments": len(res.u), "waypoints": res.phases.count("waypoint"),
            "local_iterations": res.phases.count("local"), "max_forward_excursion_m": float(np.abs(head[:, 0]).max()),
            "max_heading_excursion_rad": float(np.abs(res.q[:, 2]).max()), "wall_s": time.perf_counter() - t0}


def trailer_zg(budget: float = 0.05) -> dict:
    """From Zuyev-Grushkovskaya's aligned start to the origin (aligned too: on Sigma), TurtleBot geometry."""
    trailer = TwoTrailer(**TURTLEBOT)
    deg = math.pi / 4
    q0, origin = np.array([-0.2, -0.2, deg, deg, deg]), np.zeros(5)
    t0 = time.perf_counter()
    res = crosschain.steer(trailer, q0, origin, near_singular=budget, max_iterations=300)
    scale = max(np.abs(res.u[:, 0]).max() / TURTLEBOT_LIMITS[0], np.abs(res.u[:, 1]).max() / TURTLEBOT_LIMITS[1]) \
        if len(res.u) else math.nan
    return {"reached": res.reached, "goal": res.goal.tolist(), "goal_distance_from_origin": float(
        trailer.distance(res.goal, origin)), "distance_to_goal": [float(res.distances[0]), float(res.distances[-1])],
        "time_at_limits_s": res.time * scale, "length": res.path_length, "phases": {
            p: res.phases.count(p) for p in sorted(set(res.phases))}, "note": res.note,
        "wall_s": time.perf_counter() - t0}


def compare_table(report: dict) -> str:
    """The page's table (docs/steering.md, between its steer-compare markers)."""
    lines = ["| set | pairs (solved) | steer length median | shortest found median | steer / shortest median "
             "(range) | `refine=True` / shortest median (range) | iterations median |", "|---|---|---|---|---|---|---|"]

    def ratio(median, rng) -> str:
        return f"{median:.2f} ({rng[0]:.2f}-{rng[1]:.2f})" if median else "-"

    for name, s in report["sets"].items():
        lines.append(f"| {name} | {s['n']} ({s['solved']}) | {s['length_median']:.3g} | {s['shortest_median']:.3g} | "
                     f"{ratio(s['ratio_median'], s['ratio_range'])} | "
                     f"{ratio(s['refined_median'], s['refined_range'])} | {s['iterations_median']:.0f} |")
    text = "\n".join(lines)
    snake = report.get("snake_sideways_5m")
    if snake:
        text += (f"\n\nThe snake 5 m sideways (head (0, 0) -> (0, 5) at heading 0, shape (1, -1) rad): "
                 f"reached {snake['reached']} to {snake['distance']:.1e} in {snake['local_iterations']} local "
                 f"iterations after {snake['waypoints']} waypoints, path length {snake['length']:.1f} (joint "
                 f"radians), time {snake['time']:.1f}, the head at most {snake['max_forward_excursion_m']:.2f} m "
                 f"along the body and the heading within {snake['max_heading_excursion_rad']:.2f} rad.")
    zg = report.get("trailer_zuyev_grushkovskaya")
    if zg:
        text += (f"\n\nThe trailers from Zuyev-Grushkovskaya's aligned start (-0.2, -0.2, 45, 45, 45 deg, TurtleBot "
                 f"geometry): the origin is on Sigma, the goal the nearest regular point "
                 f"({zg['goal_distance_from_origin']:.3g} from it); reached {zg['reached']}, the distance to the "
                 f"goal {zg['distance_to_goal'][0]:.3g} -> {zg['distance_to_goal'][1]:.3g}, "
                 f"{zg['time_at_limits_s']:.1f} s at the robot's limits; their controller moves z1 from -0.2000 "
                 "to -0.19992 in 12 s.")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="*", default=list(regions.SETS), choices=list(regions.SETS))
    ap.add_argument("--n", type=int, default=5, help="pairs per set")
    ap.add_argument("--seed", type=int, default=18)
    ap.add_argument("--grid", type=int, default=60, help="constant-input intervals of the shortest path")
    ap.add_argument("--published", action="store_true", help="also the snake's 5 m and the trailer's start")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--doc", type=Path, default=None, help="write the table into this page (steer-compare markers)")
    args = ap.parse_args(argv)
    report = {"seed": args.seed, "grid": args.grid, "sets": {}}
    for name in args.sets:
        spec = regions.SETS[name]
        system = spec.system()
        rows = []
        for k in range(args.n):
            q0, qt = spec.draw(np.random.default_rng([args.seed, regions.SET_INDEX[name], k]), system)
            rows.append(compare_pair(system, q0, qt, grid=args.grid, rng=np.random.default_rng([args.seed, 99, k])))
        ratios = [r["ratio"] for r in rows if r.get("ratio")]
        refined = [r["ratio_refined"] for r in rows if r.get("ratio_refined")]
        summary = {"n": len(rows), "solved": len(ratios), "ratio_median": float(np.median(ratios)) if ratios else None,
                   "ratio_range": [float(min(ratios)), float(max(ratios))] if ratios else None,
                   "refined_median": float(np.median(refined)) if refined else None,
                   "refined_range": [float(min(refined)), float(max(refined))] if refined else None,
                   "length_median": float(np.median([r["length"] for r in rows])),
                   "shortest_median": float(np.nanmedian([r.get("shortest", math.nan) for r in rows])),
                   "iterations_median": float(np.median([r["iterations"] for r in rows])), "rows": rows}
        report["sets"][name] = summary
        print(f"{name:14s} steer length median {summary['length_median']:.3g}, shortest found median "
              f"{summary['shortest_median']:.3g}, ratio median {summary['ratio_median']} range "
              f"{summary['ratio_range']}, refined {summary['refined_median']} ({summary['solved']}/{summary['n']} "
              "solved)", flush=True)
    if args.published:
        report["snake_sideways_5m"] = snake_sideways()
        print("snake 5 m sideways:", report["snake_sideways_5m"], flush=True)
        report["trailer_zuyev_grushkovskaya"] = trailer_zg()
        print("trailer (Zuyev-Grushkovskaya start):", report["trailer_zuyev_grushkovskaya"], flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    if args.doc:
        from _pages import write_between

        write_between(args.doc, "steer-compare", compare_table(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
