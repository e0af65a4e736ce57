"""Steering as a feedback, measured on the MuJoCo ball-plate and on perturbed kinematic models (docs/physics.md).

MuJoCo (``crosschain.physics.BallPlate``, radius 0.05 m): N seeded starts (contact point uniform in a
disc of 5 radii, orientation uniform on SO(3)) steered to the identity by ``crosschain.Steering``,
measured at each segment's end, for SEGMENTS + STAY calls of ``next``. A start counts as reached when
the true error (MuJoCo's state: contact point / radius and rotation angle) is <= 1e-4 from some segment
<= SEGMENTS on and stays there through the STAY calls after (rests once the feedback is done). Cases:
the planner's radius exact and off by +-5 %, measurement noise 1e-5 and 1e-4 (position in radii,
orientation in rad), re-planning without the estimate (naive), the open-loop plan of crosschain.steer
run in MuJoCo at once, and the floor: the smallest error reached with tol = 1e-11.

Kinematic (``crosschain.physics.KinematicPlant``): every built-in system (KIN_SETS) on the pairs of the
steering sweeps' regions (tools/steer_regions.py), the plant with the planner's parameters each off by
+-5 % (seeded signs), actuator gains uniform in [0.9, 1.1], and measurement noise 1e-6, 1e-5; the same
feedback, re-planning without the estimate, and the open-loop plan of crosschain.steer on that plant.
``--only kinematic`` runs these alone (``--kin-n`` pairs a system and case).

Usage: ``python tools/physics_sweep.py [--quick] [--jobs 2] [--json out/physics_sweep.jsonl]
[--doc docs/physics.md] [--from-json out/physics_sweep.jsonl]`` (``make physics-sweep``). The tables are
printed and written between the markers of the doc; ``--json`` gets one line per run as it ends, and
``--from-json`` tabulates such a file (a sweep cut short included: the tables count the starts run).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

import crosschain
from crosschain.physics import BallPlate, KinematicPlant, run_closed_loop
from crosschain.systems import RollingSphere

RADIUS = 0.05  # m, the ball of the MuJoCo model
TARGET = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
REACH = 1e-4  # radii and rad: the MuJoCo target
SEGMENTS = 40  # the segments allowed to get there
STAY = 10  # calls after them that must stay within REACH
TOL = 1e-6  # the feedback's own tol in the reach cases: it goes on below REACH
FLOOR_TOL = 1e-11  # the floor case: as far as it goes
SEED = 19
MARKS = {"mujoco": ("<!-- physics-mujoco: begin -->", "<!-- physics-mujoco: end -->"),
         "kinematic": ("<!-- physics-kinematic: begin -->", "<!-- physics-kinematic: end -->")}

MUJOCO_CASES = [  # (name, radius factor of the planner, noise, estimate, tol)
    ("radius exact", 1.00, 0.0, True, TOL),
    ("radius +5 %", 1.05, 0.0, True, TOL),
    ("radius -5 %", 0.95, 0.0, True, TOL),
    ("noise 1e-5", 1.00, 1e-5, True, TOL),
    ("noise 1e-4 (its floor)", 1.00, 1e-4, True, TOL),
    ("naive, radius exact", 1.00, 0.0, False, TOL),
    ("naive, radius +5 %", 1.05, 0.0, False, TOL),
    ("floor (tol 1e-11)", 1.00, 0.0, True, FLOOR_TOL),
]


def sphere_starts(n: int, seed: int, radius: float) -> np.ndarray:
    """n states: contact point uniform in the disc of 5 radii, orientation uniform on SO(3)."""
    rng = np.random.default_rng(seed)
    r = 5.0 * radius * np.sqrt(rng.uniform(size=n))
    a = rng.uniform(0.0, 2.0 * np.pi, size=n)
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return np.column_stack([r * np.cos(a), r * np.sin(a), quat])


def _plant() -> BallPlate:
    global _PLANT
    if "_PLANT" not in globals():
        _PLANT = BallPlate()
    return _PLANT


def mujoco_feedback(job: dict) -> dict:
    """One closed-loop run in MuJoCo; what the tables need."""
    plant = _plant()
    planner = RollingSphere(radius=RADIUS * job["factor"])
    ctl = crosschain.Steering(planner, TARGET, tol=job["tol"], max_segments=SEGMENTS,
                              estimate=None if job["estimate"] else (), gains=job["estimate"])
    rng = np.random.default_rng([SEED, job["index"]])
    start = time.perf_counter()
    run = run_closed_loop(ctl, plant, job["q0"], segments=SEGMENTS + STAY, noise=job["noise"], rng=rng)
    k = run.settled_within(REACH)
    reached = k is not None and k <= SEGMENTS
    return {"case": job["case"], "index": job["index"], "reached": bool(reached), "segments": k,
            "rolled": float(np.sum(run.rolled[:k]) / RADIUS) if reached else None,
            "floor": run.floor, "final": float(run.errors[-1]), "status": run.status,
            "estimate": run.estimate, "wall": time.perf_counter() - start}


def mujoco_open_loop(job: dict) -> dict:
    """The open-loop plan of crosschain.steer (exact radius) run in MuJoCo at once."""
    plant = _plant()
    ball = RollingSphere(radius=RADIUS)
    res = crosschain.steer(ball, job["q0"], TARGET)
    plant.reset(job["q0"])
    plant.apply(res.t, res.u)
    pos, ang = ball.errors(plant.state(), TARGET)
    return {"case": "open loop", "index": job["index"], "reached": bool(max(pos, ang) <= REACH), "segments": 1,
            "rolled": res.rolled_distance / RADIUS, "floor": max(pos, ang), "final": max(pos, ang),
            "status": "reached" if res.reached else "not reached (plan)", "estimate": {}, "wall": 0.0}


def _run(job: dict) -> dict:
    if "system" in job:
        return kinematic_run(job)
    return mujoco_open_loop(job) if job["case"] == "open loop" else mujoco_feedback(job)


def mujoco_jobs(n: int, floor_n: int) -> list[dict]:
    starts = sphere_starts(n, SEED, RADIUS)
    jobs = [{"case": "open loop", "index": i, "q0": q0} for i, q0 in enumerate(starts)]
    for name, factor, noise, estimate, tol in MUJOCO_CASES:
        count = floor_n if tol == FLOOR_TOL or name.startswith("naive") or noise > 1e-5 else n
        jobs += [{"case": name, "index": i, "q0": q0, "factor": factor, "noise": noise, "estimate": estimate,
                  "tol": tol} for i, q0 in enumerate(starts[:count])]
    return jobs


KIN_REACH = 1e-6  # the kinematic target without noise, in the system's distance (lengths and rad)
NOISE_REACH = 10.0  # with measurement noise sigma the target is 10 sigma (the floor is 1-5 sigma)
KIN_SEGMENTS = 80  # Monge's waypoint phase alone takes ~40 segments from the far pairs
KIN_CASES = [  # (name, relative parameter error, gain spread, noise, estimate)
    ("parameters +-5 %", 0.05, 0.0, 0.0, True),
    ("gains in [0.9, 1.1]", 0.0, 0.1, 0.0, True),
    ("both", 0.05, 0.1, 0.0, True),
    ("both, noise 1e-6", 0.05, 0.1, 1e-6, True),
    ("both, noise 1e-5", 0.05, 0.1, 1e-5, True),
    ("both, naive (no estimate)", 0.05, 0.1, 0.0, False),
    ("both, open loop", 0.05, 0.1, 0.0, False),
]
# the regions of tools/steer_regions.py (the steering sweeps'): sphere and body pairs anywhere, Monge in
# its box, the snakes and the trailer near a regular target
KIN_SETS = ("sphere", "snake", "snake-unequal", "trailer", "body", "monge")


def _regions():
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import steer_regions

    return steer_regions


def kinematic_case(job: dict):
    """(planner, q0, q_target, true plant, gains, rng) of a job: seeded, the same pair for every case."""
    from crosschain.systems._estimate import with_params

    regions = _regions()
    spec = regions.SETS[job["system"]]
    planner = spec.system()
    q0, qt = spec.draw(np.random.default_rng([SEED, regions.SET_INDEX[job["system"]], job["index"]]), planner)
    rng = np.random.default_rng([SEED, job["index"], job["case_index"], regions.SET_INDEX[job["system"]]])
    params = planner.params
    signs = rng.choice([-1.0, 1.0], size=len(params))
    off = {k: v * (1 + job["param_error"] * sg) for (k, v), sg in zip(params.items(), signs, strict=True)}
    true = with_params(planner, off) if off else planner
    spread = job["gain_spread"]
    gains = tuple(float(g) for g in 1.0 + rng.uniform(-spread, spread, 2)) if spread else (1.0, 1.0)
    return planner, q0, qt, true, gains, rng


def kinematic_reach(noise: float) -> float:
    return max(KIN_REACH, NOISE_REACH * noise)


def kinematic_run(job: dict) -> dict:
    """One closed loop of a system's planner against its own kinematics, perturbed (or its open-loop plan)."""
    planner, q0, qt, true, gains, rng = kinematic_case(job)
    reach = kinematic_reach(job["noise"])
    row = {"system": job["system"], "case": job["case"], "index": job["index"]}
    start = time.perf_counter()
    if job["case"].endswith("open loop"):
        res = crosschain.steer(planner, q0, qt, tol=reach / 10)
        plant = KinematicPlant(true, gains)
        plant.reset(q0)
        plant.apply(res.t, res.u)
        final = float(planner.distance(plant.state(), qt))
        return {**row, "reached": bool(res.reached and final <= reach), "segments": res.iterations,
                "floor": final, "final": final, "wall": time.perf_counter() - start}
    ctl = crosschain.Steering(planner, qt, tol=reach / 10, max_segments=KIN_SEGMENTS,
                              estimate=None if job["estimate"] else (), gains=job["estimate"])
    run = run_closed_loop(ctl, KinematicPlant(true, gains), q0, segments=KIN_SEGMENTS + STAY,
                          noise=job["noise"], rng=rng)
    k = run.settled_within(reach)
    return {**row, "reached": k is not None and k <= KIN_SEGMENTS, "segments": k, "floor": run.floor,
            "final": float(run.errors[-1]), "status": run.status, "wall": time.perf_counter() - start}


def kinematic_jobs(n: int) -> list[dict]:
    jobs = []
    for name in KIN_SETS:
        for c, (case, perr, spread, noise, estimate) in enumerate(KIN_CASES):
            if perr and not spread and not _regions().SETS[name].params:
                continue  # Monge has no parameters
            jobs += [{"system": name, "case": case, "case_index": c, "index": i, "param_error": perr,
                      "gain_spread": spread, "noise": noise, "estimate": estimate} for i in range(n)]
    return jobs


def kinematic_table(rows: list[dict]) -> str:
    out = [f"| system | case | reach | starts | reached (by segment {KIN_SEGMENTS}, staying) "
           "| segments to it (median / max) | smallest error (median / max) | final error (median / max) |",
           "|---|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["system"] for r in rows):
        for case, _, _, noise, _ in KIN_CASES:
            sel = [r for r in rows if r["system"] == name and r["case"] == case]
            if not sel:
                continue
            reached = sum(r["reached"] for r in sel)
            out.append(f"| {name} | {case} | {kinematic_reach(noise):.0e} | {len(sel)} | {reached}/{len(sel)} "
                       f"| {_stat([r['segments'] for r in sel if r['reached']], '{:.0f}')} "
                       f"| {_stat([r['floor'] for r in sel], '{:.1e}')} "
                       f"| {_stat([r['final'] for r in sel], '{:.1e}')} |")
    return "\n".join(out)


def _stat(values, fmt: str = "{:.3g}") -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "-"
    return f"{fmt.format(float(np.median(values)))} / {fmt.format(float(np.max(values)))}"


def mujoco_table(rows: list[dict]) -> str:
    names = ["open loop"] + [c[0] for c in MUJOCO_CASES]
    out = ["| case | starts | reached (<= 1e-4 by segment 40, staying) | segments to it (median / max) "
           "| rolled to it / radius (median / max) | smallest error (median / max) | final error (median / max) |",
           "|---|---|---|---|---|---|---|"]
    for name in names:
        sel = [r for r in rows if r["case"] == name]
        if not sel:
            continue
        reached = sum(r["reached"] for r in sel)
        out.append(f"| {name} | {len(sel)} | {reached}/{len(sel)} "
                   f"| {_stat([r['segments'] for r in sel if r['reached']], '{:.0f}')} "
                   f"| {_stat([r['rolled'] for r in sel if r['reached'] or name == 'open loop'], '{:.1f}')} "
                   f"| {_stat([r['floor'] for r in sel], '{:.1e}')} | {_stat([r['final'] for r in sel], '{:.1e}')} |")
    return "\n".join(out)


def rounded_driver(n: int = 3, replans: int = 12) -> list[list[float]]:
    """Re-planning with a naive driver: crosschain.steer's whole plan from each measured state, run in real
    time with each hold rounded to whole MuJoCo steps (what BallPlate's re-timing avoids)."""
    import mujoco

    plant, ball = _plant(), RollingSphere(radius=RADIUS)
    m, d = plant.mj_model, plant.mj_data
    out = []
    for q0 in sphere_starts(n, 1, RADIUS):
        plant.reset(q0)
        errors = []
        for _ in range(replans):
            res = crosschain.steer(ball, plant.state(), TARGET)
            for h, u in zip(np.diff(res.t), res.u, strict=True):
                d.ctrl[:] = 2.0 * u
                mujoco.mj_step(m, d, round(h / m.opt.timestep))
            d.ctrl[:] = 0.0
            mujoco.mj_step(m, d, round(plant.settle / m.opt.timestep))
            errors.append(max(ball.errors(plant.state(), TARGET)))
        out.append(errors)
    return out


PAIRS = [("radius exact", "naive, radius exact"), ("radius +5 %", "naive, radius +5 %")]


def paired_table(rows: list[dict]) -> str:
    """The estimate against the naive re-planning on the same starts: segments to 1e-4, their sum and median."""
    out = ["| planner's radius | starts (both run) | segments with the estimate (sum / median / max) "
           "| segments without (sum / median / max) |", "|---|---|---|---|"]
    for est, naive in PAIRS:
        a = {r["index"]: r["segments"] for r in rows if r["case"] == est and r["reached"]}
        b = {r["index"]: r["segments"] for r in rows if r["case"] == naive and r["reached"]}
        both = sorted(set(a) & set(b))
        if not both:
            continue
        cells = [f"{sum(d[i] for i in both)} / {np.median([d[i] for i in both]):.1f} / {max(d[i] for i in both)}"
                 for d in (a, b)]
        out.append(f"| {est.removeprefix('radius ')} | {len(both)} | {cells[0]} | {cells[1]} |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a few starts per case (what make test runs)")
    p.add_argument("--n", type=int, default=100, help="starts per MuJoCo case")
    p.add_argument("--floor-n", type=int, default=20, help="starts of the floor and the naive cases")
    p.add_argument("--kin-n", type=int, default=20, help="pairs per kinematic case and system")
    p.add_argument("--only", choices=["mujoco", "kinematic"], default=None, help="run one of the two sweeps")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--doc", type=Path, default=None)
    p.add_argument("--from-json", type=Path, default=None)
    p.add_argument("--rounded-driver", action="store_true",
                   help="only the naive driver (real time, holds rounded to MuJoCo steps): its errors per re-plan")
    a = p.parse_args(argv)
    if a.rounded_driver:
        for errors in rounded_driver():
            print(" ".join(f"{e:.1e}" for e in errors))
        return 0
    if a.from_json:
        rows = [json.loads(line) for line in a.from_json.read_text().splitlines() if line.strip()]
    else:
        n, floor_n = (3, 1) if a.quick else (a.n, a.floor_n)
        # start by start, every case: a sweep cut short has every case on its first starts
        jobs = (mujoco_jobs(n, floor_n) if a.only != "kinematic" else []) + \
            (kinematic_jobs(a.kin_n if not a.quick else 1) if a.only != "mujoco" else [])
        jobs.sort(key=lambda job: job["index"])
        rows = []
        if a.json:
            a.json.parent.mkdir(parents=True, exist_ok=True)
            a.json.write_text("")
        with multiprocessing.Pool(a.jobs) as pool:  # one JSON line per run as it ends: a long sweep keeps its part
            for row in pool.imap(_run, jobs, chunksize=1):
                rows.append(row)
                if a.json:
                    with a.json.open("a") as fh:
                        fh.write(json.dumps(row, default=float) + "\n")
    data = {"mujoco": [r for r in rows if "system" not in r], "kinematic": [r for r in rows if "system" in r]}
    tables = {"mujoco": mujoco_table(data["mujoco"]) + "\n\n" + paired_table(data["mujoco"]),
              "kinematic": kinematic_table(data["kinematic"])}
    for key, text in tables.items():
        if not data[key]:  # a sweep not run (--only) leaves its table on the page as it is
            continue
        print(text)
        if a.doc:
            write_doc(a.doc, key, text)
    return 0


def write_doc(doc: Path, key: str, text: str) -> None:
    begin, end = MARKS[key]
    src = doc.read_text()
    if begin not in src or end not in src:
        raise SystemExit(f"{doc}: markers {begin} / {end} not found")
    pre, rest = src.split(begin, 1)
    post = rest.split(end, 1)[1]
    doc.write_text(f"{pre}{begin}\n{text}\n{end}{post}")


if __name__ == "__main__":
    sys.exit(main())
