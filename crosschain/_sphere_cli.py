"""``crosschain sphere``: steer the rolling sphere from --q0 to --target and report the plan.

Exit status 0 when the target is reached within --tol, 1 when not, 2 on bad input (one line on
stderr, printed by crosschain.cli.main).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from crosschain._argtypes import finite_float, vector

IDENTITY = "0,0,1,0,0,0"


_state = vector(6, "x,y,qw,qx,qy,qz")  # contact point and unit quaternion


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``sphere`` subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        "sphere", help="steer the rolling sphere (position and orientation) through the normal form (1)",
        description="Iterative steering of a sphere rolling without slipping or spinning: the error in the "
        "coordinates of (1) of its nilpotent approximation, steered by the switched law, applied exactly, "
        "repeated until under --tol. State: x,y,qw,qx,qy,qz (contact point, unit quaternion body -> space).")
    p.add_argument("--q0", type=_state, required=True, metavar="X,Y,QW,QX,QY,QZ", help="initial state")
    p.add_argument("--target", type=_state, default=_state(IDENTITY), metavar="X,Y,QW,QX,QY,QZ",
                   help=f"target state (default {IDENTITY}: identity at the origin)")
    p.add_argument("--radius", type=finite_float, default=1.0, help="radius rho > 0 (default 1)")
    p.add_argument("--dt", type=finite_float, default=1e-2, help="hold length of the law's inputs on the unit-size "
                   "error (default 1e-2)")
    p.add_argument("--tol", type=finite_float, default=1e-8, help="position / rho and angle tolerance (default 1e-8)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of the table")
    p.add_argument("--plot", metavar="FILE", help="write path, inputs and error against iteration (PNG)")
    p.add_argument("--gif", metavar="FILE", help="write an animation of the ball rolling (GIF)")
    return p


def summary(result) -> dict:
    """JSON-able summary of a SteerResult."""
    return {"reached": result.reached, "radius": result.radius, "tol": result.tol,
            "position_error": result.position_error, "angle_error": result.angle_error,
            "iterations": result.iterations, "phases": list(result.phases),
            "errors": result.errors.tolist(), "sizes": [None if not np.isfinite(s) else float(s)
                                                        for s in result.sizes],
            "contraction": result.contraction.tolist(), "time": result.time,
            "rolled_distance": result.rolled_distance, "segments": len(result.u),
            "q0": result.q0.tolist(), "q_target": result.q_target.tolist(), "q_final": result.q[-1].tolist()}


def render(result) -> str:
    """The human-readable report."""
    lines = [f"sphere of radius {result.radius:g}: {'reached' if result.reached else 'NOT reached'} "
             f"(tol {result.tol:g})",
             f"  time {result.time:.3f}, rolled distance {result.rolled_distance:.3f}, "
             f"{len(result.u)} constant-input segments",
             f"  final position error {result.position_error:.3e}, angle {result.angle_error:.3e} rad",
             "  iter  phase    pos/rho      angle        size in (1)"]
    lines.append(f"  {0:4d}  {'start':7s}  {result.errors[0, 0]:.3e}  {result.errors[0, 1]:.3e}  "
                 f"{result.sizes[0]:.3e}")
    for k, phase in enumerate(result.phases, start=1):
        lines.append(f"  {k:4d}  {phase:7s}  {result.errors[k, 0]:.3e}  {result.errors[k, 1]:.3e}  "
                     f"{result.sizes[k]:.3e}")
    return "\n".join(lines)


def run(args) -> int:
    """Run ``crosschain sphere``; 0 reached, 1 not reached (ValueError: bad input, exit 2 in main)."""
    from crosschain import steer
    from crosschain.systems import RollingSphere

    ball = RollingSphere(radius=args.radius)
    result = steer(ball, args.q0, args.target, dt=args.dt, tol=args.tol)
    if args.plot:
        result.plot(path=args.plot)
    if args.gif:
        from crosschain._sphere_plots import animate_steer

        animate_steer(result, args.gif)
    print(json.dumps(summary(result), indent=2) if args.json else render(result))
    return 0 if result.reached else 1


__all__ = ["add_parser", "render", "run", "summary"]
