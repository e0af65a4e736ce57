"""``crosschain sphere --plant mujoco``: the feedback against the MuJoCo ball-plate, segment by segment."""

from __future__ import annotations

import json

import numpy as np


def cmd_ballplate(args) -> int:
    """Steer the MuJoCo ball (radius --radius) with crosschain.Steering; 0 reached, 1 not reached."""
    from crosschain.physics import BallPlate, BallPlateModel, run_closed_loop
    from crosschain.systems import RollingSphere
    from crosschain.systems._feedback import Steering

    plant = BallPlate(BallPlateModel(radius=args.radius), record_every=20 if args.gif or args.plot else None)
    ball = RollingSphere(radius=args.radius)
    ctl = Steering(ball, args.target, dt=args.dt, tol=args.tol, max_segments=args.segments)
    rng = np.random.default_rng(args.seed)
    run = run_closed_loop(ctl, plant, args.q0, segments=args.segments, noise=args.noise, rng=rng,
                          stop_when_done=True)
    reached = run.errors[-1] <= args.tol
    if args.plot:
        from crosschain._plotting.ballplate import plot_ballplate

        plot_ballplate(run, plant.record, args.radius, path=args.plot)
    if args.gif:
        from crosschain._plotting.ballplate import animate_ballplate

        animate_ballplate(plant.record, args.radius, args.gif)
    summary = {"plant": "mujoco", "status": run.status, "reason": run.reason, "reached": bool(reached),
               "segments": run.planned, "errors": run.errors.tolist(), "measured": run.measured.tolist(),
               "kinds": run.kinds, "rolled_over_radius": float(run.rolled.sum() / args.radius),
               "estimate": run.estimate, "tol": args.tol, "noise": args.noise,
               "reached_means": "MuJoCo's ball within tol: position / radius and rotation angle (rad)"}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"MuJoCo ball-plate, radius {args.radius:g} m: {run.status} ({run.reason})")
        print(f"{'segment':>7}  {'kind':>6}  {'measured':>10}  {'true after':>10}")
        for k, (kind, m, e) in enumerate(zip(run.kinds, run.measured, run.errors[1:], strict=True), 1):
            print(f"{k:>7}  {kind:>6}  {m:10.3e}  {e:10.3e}")
        est = ", ".join(f"{k} {v:.7g}" for k, v in run.estimate.items())
        print(f"estimate: {est}; rolled {summary['rolled_over_radius']:.2f} radii")
    return 0 if reached else 1


__all__ = ["cmd_ballplate"]
