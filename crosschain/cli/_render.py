"""Rendering: the tables and JSON documents the commands print (no computation of their own)."""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np

from crosschain._sim.trajectory import Trajectory
from crosschain.paper import NOTE_KEYS, PAPER_EVENT_NAMES, PAPER_EVENT_TIMES, Timeline


def _fmt(v: float | None, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def _header(traj: Trajectory, dt: float) -> list[str]:
    x0 = ", ".join(f"{v:g}" for v in traj.x0)
    err = float(np.linalg.norm(traj.x_final))
    status = (f"origin reached at t = {traj.t_final:.3f} s" if traj.reached
              else f"origin NOT reached (stopped at t = {traj.t[-1]:.3f} s)")
    return [
        f"x(0) = ({x0}), alpha = {traj.alpha:g}, gamma = {traj.gamma}",
        f"method = {traj.method} (dt = {dt:g} s), pre-rotation theta = {traj.theta:.4f} rad",
        f"{status}, |x_final| = {err:.2e}, {traj.n_switches} switches",
    ]


def timeline_text(traj: Trajectory, timeline: Timeline, dt: float) -> str:
    """The table of the run's events beside the paper's, and the notes."""
    lines = ["Section IV of the paper, reproduced", *_header(traj, dt), ""]
    head = (f"  {'event':<22} {'paper says':<22} {'t run':>7} {'t paper':>8} {'diff':>7} "
            f"{'phase run':>10} {'phase paper':>12}  note")
    lines += [head, "  " + "-" * (len(head) - 2)]
    for row in timeline.rows:
        lines.append(
            f"  {row.name:<22} {row.paper_says:<22} {_fmt(row.t):>7} {_fmt(row.t_paper, '.1f'):>8} "
            f"{_fmt(row.diff, '+.3f'):>7} {_fmt(row.phase):>10} {_fmt(row.phase_paper, '.1f'):>12}  "
            f"{'(' + row.note + ')' if row.note else ''}")
    lines += ["", "times in s; phase = time since the previous event", "", "Notes"]
    for key in NOTE_KEYS:
        lines += textwrap.wrap(f"({key}) {timeline.notes[key]}", width=110, subsequent_indent="    ")
    return "\n".join(lines)


def events_text(traj: Trajectory, dt: float) -> str:
    """The table of a run's events."""
    lines = [*_header(traj, dt), "", f"  {'t [s]':>9} {'phase [s]':>10}  event", "  " + "-" * 40]
    prev = 0.0
    for t, name in traj.events:
        lines.append(f"  {t:9.4f} {t - prev:10.4f}  {name}")
        prev = t
    if not traj.events:
        lines.append("  (no switching)")
    x = ", ".join(f"{v:.3e}" for v in traj.x_final)
    lines += ["", f"t_final = {_fmt(traj.t_final if traj.reached else None, '.6f')} s, x_final = ({x})"]
    return "\n".join(lines)


def _json_number(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def trajectory_json(traj: Trajectory) -> dict:
    """JSON-able summary of a run."""
    return {
        "x0": [float(v) for v in traj.x0],
        "alpha": traj.alpha,
        "gamma": float(traj.gamma),
        "method": traj.method,
        "theta": traj.theta,
        "direction": traj.direction,
        "d2_point": traj.d2_point,
        "unit_input": traj.design.unit_input,
        "reached": bool(traj.reached),
        "t_final": _json_number(traj.t_final),
        "x_final": [float(v) for v in traj.x_final],
        "final_error": float(np.linalg.norm(traj.x_final)),
        "n_switches": int(traj.n_switches),
        "u_peak": traj.u_peak,
        "events": [{"t": float(t), "name": n} for t, n in traj.events],
    }


def timeline_json(traj: Trajectory, timeline: Timeline, figures) -> dict:
    """The run, the paper's events, the comparison row by row, the notes and the figures written."""
    out = trajectory_json(traj)
    out["paper_events"] = [{"t": t, "name": n} for t, n in zip(PAPER_EVENT_TIMES, PAPER_EVENT_NAMES, strict=True)]
    out["comparison"] = [{"name": r.name, "t": r.t, "t_paper": r.t_paper, "diff": r.diff, "note": r.note}
                         for r in timeline.rows]
    out["notes"] = timeline.notes
    out["figures"] = [str(p) for p in figures]
    return out


def steer_json(result) -> dict:
    """JSON-able summary of a SteerResult."""
    return {"reached": result.reached, "radius": result.radius, "tol": result.tol,
            "position_error": result.position_error, "angle_error": result.angle_error,
            "iterations": result.iterations, "phases": list(result.phases),
            "errors": result.errors.tolist(), "sizes": [None if not np.isfinite(s) else float(s)
                                                        for s in result.sizes],
            "contraction": result.contraction.tolist(), "time": result.time,
            "rolled_distance": result.rolled_distance, "segments": len(result.u),
            "q0": result.q0.tolist(), "q_target": result.q_target.tolist(), "q_final": result.q[-1].tolist()}


def steer_text(result) -> str:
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


def print_json(obj) -> None:
    print(json.dumps(obj, indent=2, allow_nan=False))


__all__ = ["events_text", "print_json", "timeline_json", "timeline_text", "trajectory_json"]
