"""Sphere sweep (make sphere-sweep): seeded initial states to the identity, random pairs, and near states.

Every plan is replayed on an independent model (rotation matrices, Rodrigues per segment) and
counts as reached only when the replay is within tol. Writes a JSON report (``--out``) and prints a
summary. ``make sphere-sweep`` runs the full sizes (1,000 + 100 + 200); ``--quick`` a small version.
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
from crosschain.systems import RollingSphere


def rotation_matrix(q):
    """R of a quaternion (w, x, y, z), normalised first."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rodrigues(axis, angle):
    """Rotation by angle about the unit vector axis (Rodrigues' formula)."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def replay(q0, t, u, rho):
    """The independent exact model: (position, R) at the end of the plan.

    Each constant-input segment of length h rotates about the horizontal axis (-u2, u1, 0) by
    |u| h / rho and translates by h u; no code shared with crosschain.
    """
    p, R = np.array(q0[:2], dtype=float), rotation_matrix(q0[2:])
    for h, (a, b) in zip(np.diff(t), u, strict=True):
        s = math.hypot(a, b)
        if s > 0:
            R = rodrigues((-b / s, a / s, 0.0), s * h / rho) @ R
        p = p + h * np.array([a, b])
    return p, R


def rotation_angle(R) -> float:
    """The angle of the rotation R."""
    # atan2(sin, cos): acos of the trace alone loses all digits below ~1e-8
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(math.atan2(np.linalg.norm(v) / 2, (np.trace(R) - 1) / 2))


def replay_errors(q0, qt, t, u, rho) -> tuple[float, float]:
    """(position error / rho, angle) of the plan on the independent model."""
    p, R = replay(q0, t, u, rho)
    return float(np.linalg.norm(p - qt[:2]) / rho), rotation_angle(R @ rotation_matrix(qt[2:]).T)


def random_state(rng, disc):
    """A state with its contact point uniform in the disc of radius disc and its orientation uniform on SO(3)."""
    q = rng.normal(size=4)  # uniform on SO(3): a normalised Gaussian quaternion
    r, a = disc * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    return np.concatenate([[r * math.cos(a), r * math.sin(a)], q / np.linalg.norm(q)])


def near_state(rng, qt, pos, angle):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    a = angle * rng.uniform()
    r, b = pos * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    dq = np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * axis])
    from crosschain.systems import quat_mul

    offset = np.array([r * math.cos(b), r * math.sin(b)])
    return np.concatenate([qt[:2] + offset, quat_mul(dq, qt[2:])])


def run_set(name, pairs, rho, tol):
    ball = RollingSphere(radius=rho)
    rows = []
    t0 = time.perf_counter()
    for q0, qt in pairs:
        try:
            res = crosschain.steer(ball, q0, qt, tol=tol)
            pe, ae = replay_errors(q0, qt, res.t, res.u, rho)
            rows.append({"reached": bool(res.reached and pe <= tol and ae <= tol), "replay": [pe, ae],
                         "phases": res.phases, "iterations": res.iterations, "time": res.time,
                         "rolled": res.rolled_distance / rho, "contraction": res.contraction.tolist(),
                         "size0": None if not np.isfinite(res.sizes[0]) else float(res.sizes[0]),
                         "segments": len(res.u)})
        except (RuntimeError, ValueError) as exc:
            rows.append({"reached": False, "error": str(exc)})
    wall = time.perf_counter() - t0
    ok = [r for r in rows if r["reached"]]
    contraction = np.concatenate([r["contraction"] for r in ok if r["contraction"]] or [np.zeros(0)])
    local = [r for r in ok if "local" in r["phases"]]

    def q(vals, p):
        return float(np.percentile(vals, p)) if len(vals) else math.nan

    summary = {
        "name": name, "n": len(rows), "reached": len(ok), "rate": len(ok) / max(1, len(rows)),
        "wall_s": wall, "with_global_phase": sum("global" in r["phases"] for r in ok),
        "with_local_iterations": len(local),
        "local_iterations_median": q([r["iterations"] for r in local], 50),
        "local_iterations_max": max((r["iterations"] for r in local), default=0),
        "contraction_median": q(contraction, 50), "contraction_p90": q(contraction, 90),
        "contraction_max": float(contraction.max()) if contraction.size else math.nan,
        "rolled_median": q([r["rolled"] for r in ok], 50), "rolled_p90": q([r["rolled"] for r in ok], 90),
        "time_median": q([r["time"] for r in ok], 50),
        "replay_pos_max": max((r["replay"][0] for r in ok), default=math.nan),
        "replay_angle_max": max((r["replay"][1] for r in ok), default=math.nan),
        "failures": [r.get("error", "not reached") for r in rows if not r["reached"]][:5],
    }
    return summary, rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 + 5 + 20 states instead of 1000 + 100 + 200")
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    n_id, n_pairs, n_near = (20, 5, 20) if args.quick else (1000, 100, 200)
    rng = np.random.default_rng(args.seed)
    identity = np.array([0, 0, 1, 0, 0, 0.0])
    rho = 1.0
    sets = {
        "to_identity": [(random_state(rng, 5 * rho), identity) for _ in range(n_id)],
        "random_pairs": [(random_state(rng, 5 * rho), random_state(rng, 5 * rho)) for _ in range(n_pairs)],
    }
    targets = [random_state(rng, 5 * rho) for _ in range(n_near)]
    sets["near"] = [(near_state(rng, qt, 0.1 * rho, 0.3), qt) for qt in targets]
    report = {"seed": args.seed, "tol": args.tol, "radius": rho, "sets": {}}
    ok = True
    for name, pairs in sets.items():
        summary, _rows = run_set(name, pairs, rho, args.tol)
        report["sets"][name] = summary
        ok &= summary["rate"] == 1.0
        print(f"{name:13s} {summary['reached']}/{summary['n']} reached (replayed), global phase "
              f"{summary['with_global_phase']}, local {summary['with_local_iterations']} (median "
              f"{summary['local_iterations_median']} iterations, contraction median "
              f"{summary['contraction_median']:.3g} p90 {summary['contraction_p90']:.3g}), rolled median "
              f"{summary['rolled_median']:.2f} rho, time median {summary['time_median']:.2f}, "
              f"{summary['wall_s']:.1f} s", flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
