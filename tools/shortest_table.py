"""Write the table of shortest plans of (1) (make shortest-table): crosschain/systems/_data/shortest16.npy.

Seeded states of (1) at homogeneous size 1; for each, the shortest plan of N constant-input pieces
(min 1/2 |d|^2 s.t. the end state is the origin) by IPOPT from the switched law's path under four
designs (the default, gamma = 0, alpha = 1/2, alpha = 2), resampled at equal arc length; the
shortest converged one is kept. Then, in passes, every entry is re-solved (crosschain's SQP) from
the plans of its nearest neighbours, rotated and reflected onto it (crosschain.systems._plan_table),
and replaced when that lands shorter. Each entry depends on the previous pass only, so the table is
the same for any --jobs. Rows: the sides (2N) and the multipliers (5) of each plan, float32 (the
runtime recomputes each start from the sides, so a rounded entry is still an exact plan).
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

import crosschain
from crosschain._backends.casadi import load_function
from crosschain._law.feedback import homogeneous_size
from crosschain.systems._normal_form import WEIGHTS, polygon_map, resample
from crosschain.systems._plan_table import Table, features
from crosschain.systems._sqp import min_energy

DESIGNS = ({}, {"gamma": 0.0}, {"alpha": 0.5}, {"alpha": 2.0})
ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "crosschain" / "systems" / "_data" / "shortest16.npy"


@lru_cache(maxsize=2)
def _nlp(pieces: int):
    problem = polygon_map(pieces)
    xi, d = ca.SX.sym("xi", 5), ca.SX.sym("d", 2 * pieces)
    rhs = load_function("crosschain_f")
    x = xi
    for k in range(pieces):
        x = x + rhs(x, d[2 * k:2 * k + 2])
    solver = ca.nlpsol("shortest", "ipopt", {"x": d, "p": xi, "f": 0.5 * ca.sumsqr(d), "g": x},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12,
                                                       "max_iter": 500}})
    return solver, problem


def states(n: int, seed: int) -> np.ndarray:
    """n seeded states of (1) of homogeneous size 1 (Gaussian directions, dilated)."""
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(n, 5))
    return np.array([x / homogeneous_size(x) ** WEIGHTS for x in g])


def law_seed(unit: np.ndarray, pieces: int, design: dict) -> np.ndarray | None:
    traj = crosschain.simulate(unit, design=crosschain.Design(**design), dt=2e-2)
    if not traj.reached:
        return None
    keep = traj.t <= traj.t_final
    return resample(np.vstack([traj.x[keep, :2], np.zeros((1, 2))]), pieces)


def first_pass(args) -> np.ndarray | None:
    """[sides, multipliers] of the shortest plan IPOPT finds from the law's paths, None if none converged."""
    unit, pieces = args
    solver, problem = _nlp(pieces)
    best = None
    for design in DESIGNS:
        d0 = law_seed(unit, pieces, design)
        if d0 is None:
            continue
        sol = solver(x0=d0, p=unit, lbg=0, ubg=0)
        if not solver.stats()["success"]:
            continue
        d, lam = np.array(sol["x"]).ravel(), np.array(sol["lam_g"]).ravel()
        if np.abs(problem.residual(unit, d)).max() > 1e-10:
            continue
        if best is None or d @ d < best[0] @ best[0]:
            best = (d, lam)
    return None if best is None else np.concatenate(best)


def improve(args) -> np.ndarray:
    """The entry re-solved from its neighbours' plans; the shortest converged kept (else the entry itself)."""
    row, neighbours, pieces = args
    n = 2 * pieces
    table = Table.from_sides(neighbours[:, :n], neighbours[:, n:])
    own = Table.from_sides(row[None, :n], row[None, n:])
    unit = own.X[0]
    best_d, best_lam = own.D[0], own.L[0]
    for d0, lam0 in table.seeds(unit, k=len(neighbours)):
        shot = min_energy(polygon_map(pieces), unit, d0, lam0=lam0, tol=1e-12, max_iter=60)
        if shot.converged and shot.d @ shot.d < (1 - 1e-9) * (best_d @ best_d):
            best_d, best_lam = shot.d, shot.lam
    return np.concatenate([best_d, best_lam])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=21)
    ap.add_argument("--pieces", type=int, default=16)
    ap.add_argument("--passes", type=int, default=2)
    ap.add_argument("--neighbours", type=int, default=6)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    X = states(args.n, args.seed)
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(first_pass, [(x, args.pieces) for x in X], chunksize=16))
        rows = np.array([r for r in rows if r is not None])
        print(f"first pass: {len(rows)}/{args.n} converged, {time.perf_counter() - t0:.0f} s", flush=True)
        n = 2 * args.pieces
        for p in range(args.passes):
            feats = features(Table.from_sides(rows[:, :n], rows[:, n:]).X)[0]
            jobs = []
            for i in range(len(rows)):
                dist = np.linalg.norm(feats - feats[i], axis=1)
                near = [j for j in np.argsort(dist)[:args.neighbours + 1] if j != i][:args.neighbours]
                jobs.append((rows[i], rows[near], args.pieces))
            new = np.array(list(pool.map(improve, jobs, chunksize=16)))
            shorter = int(np.sum(np.sum(new[:, :n] ** 2, 1) < (1 - 1e-9) * np.sum(rows[:, :n] ** 2, 1)))
            rows = new
            print(f"pass {p + 1}: {shorter} entries shorter, {time.perf_counter() - t0:.0f} s", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.save(args.out, rows.astype(np.float32))
    print(f"wrote {args.out} ({len(rows)} plans of {args.pieces} pieces)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
