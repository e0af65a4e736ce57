"""Steer plans against the shortest rolling path (IPOPT, crosschain.optimal._sphere) on seeded states.

Prints and writes (``--out``) the ratio rolled distance of steer / shortest length found, for states
to the identity (contact point in a disc of 5 rho, random orientation) and for near states.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from sphere_sweep import near_state, random_state

import crosschain
from crosschain.optimal._sphere import plan_guess, shortest_path
from crosschain.systems import RollingSphere


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--grid", type=int, default=60)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    ball = RollingSphere()
    identity = np.array([0, 0, 1, 0, 0, 0.0])
    report = {}
    for name, make in (("to_identity", lambda: (random_state(rng, 5.0), identity)),
                       ("near", lambda: (near_state(rng, identity, 0.1, 0.3), identity))):
        rows = []
        for _ in range(args.n):
            q0, qt = make()
            res = crosschain.steer(ball, q0, qt)
            guesses = [plan_guess(res, args.grid), rng.normal(scale=2.0, size=(args.grid, 2))]
            best = shortest_path(ball, q0, qt, n=args.grid, guesses=guesses)
            rows.append({"steer": res.rolled_distance, "time": res.time, "shortest": best.length,
                         "phases": res.phases})
        ratios = np.array([r["steer"] / r["shortest"] for r in rows if np.isfinite(r["shortest"])])
        summary = {"n": len(rows), "solved": int(ratios.size), "ratio_median": float(np.median(ratios)),
                   "ratio_min": float(ratios.min()), "ratio_max": float(ratios.max()),
                   "steer_median": float(np.median([r["steer"] for r in rows])),
                   "shortest_median": float(np.nanmedian([r["shortest"] for r in rows])), "rows": rows}
        report[name] = summary
        print(f"{name:12s} steer rolled median {summary['steer_median']:.2f} rho, shortest found median "
              f"{summary['shortest_median']:.2f} rho, ratio median {summary['ratio_median']:.2f} "
              f"[{summary['ratio_min']:.2f}, {summary['ratio_max']:.2f}] ({summary['solved']}/{summary['n']} "
              "solved)", flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
