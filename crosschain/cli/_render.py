"""Rendering: the tables and JSON documents the commands print (no computation of their own)."""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np

from crosschain._core.modes import Mode
from crosschain._sim.trajectory import Trajectory
from crosschain.paper import NOTE_KEYS, PAPER_EVENT_NAMES, PAPER_EVENT_TIMES, Timeline


def _fmt(v: float | None, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def stop_reason(traj: Trajectory, t_max: float | None) -> str:
    """What ended a run that did not reach the origin: the limit that stopped it, by name."""
    err = float(np.max(np.abs(traj.x_final)))
    t_end = float(traj.t[-1]) if traj.t.size else 0.0
    if traj.mode.size and int(traj.mode[-1]) == Mode.ORIGIN:  # the law's origin, outside the user's tol
        return (f"the law ended at t = {t_end:.3f} s with max|x_i| = {err:.3g} > tol = {traj.tol:g} "
                "(a larger --tol, or a smaller state)")
    if t_max is not None and t_end >= t_max * (1 - 1e-12):
        return f"stopped by the time limit --t-max = {t_max:g} s at max|x_i| = {err:.3g} (a larger --t-max)"
    return (f"stopped at t = {t_end:.3f} s at max|x_i| = {err:.3g}: the law asked for vanishing phases "
            "or reached the phase bound (10,000 phases)")


def status_line(traj: Trajectory, t_max: float | None = None) -> str:
    """Reached (with the tolerance it was judged by) or not (with the limit that stopped it)."""
    err = float(np.max(np.abs(traj.x_final)))
    changes = _plural(traj.n_switches, "mode change")
    if traj.reached:
        return f"origin reached at t = {traj.t_final:.3f} s: max|x_i| = {err:.2e} <= tol = {traj.tol:g}, {changes}"
    return f"origin NOT reached: {stop_reason(traj, t_max)}; {changes}"


def _header(traj: Trajectory, dt: float, t_max: float | None = None) -> list[str]:
    x0 = ", ".join(f"{v:g}" for v in traj.x0)
    return [
        f"x(0) = ({x0}), alpha = {traj.alpha:g}, gamma = {traj.gamma}",
        f"method = {traj.method} (dt = {dt:g} s), pre-rotation theta = {traj.theta:.4f} rad"
        + ("" if t_max is None else f", t_max = {t_max:g} s"),
        status_line(traj, t_max),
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


def events_text(traj: Trajectory, dt: float, t_max: float | None = None) -> str:
    """The table of a run's events."""
    lines = [*_header(traj, dt, t_max), "", f"  {'t [s]':>9} {'phase [s]':>10}  event", "  " + "-" * 40]
    prev = 0.0
    for t, name in traj.events:
        lines.append(f"  {t:9.4f} {t - prev:10.4f}  {name}")
        prev = t
    if not traj.events:
        lines.append("  (no switching)")
    x = ", ".join(f"{v:.3e}" for v in traj.x_final)
    end = f"t_final = {traj.t_final:.6f} s" if traj.reached else f"not reached, stopped at t = {traj.t[-1]:.6f} s"
    lines += ["", f"{end}, x_final = ({x})"]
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
        "tol": traj.tol,  # reached: max_i |x_final_i| <= tol
        "t_final": _json_number(traj.t_final),
        "t_end": _json_number(traj.t[-1]) if traj.t.size else 0.0,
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


def trajectory_series(traj: Trajectory) -> tuple[dict, dict]:
    """The columns (t, x, u, mode) and metadata of a run, for ``--out``."""
    columns = {"t": traj.t, "x": traj.x, "u": traj.u, "mode": np.asarray(traj.mode, dtype=int)}
    meta = {"what": "closed-loop run of (1): x and u at t; u is applied from t on",
            "reached": bool(traj.reached), "tol": traj.tol, "reached_means": "max_i |x_final_i| <= tol",
            "t_final": _json_number(traj.t_final), "method": traj.method, "alpha": traj.alpha,
            "gamma": str(traj.gamma), "theta": traj.theta, "direction": traj.direction, "d2_point": traj.d2_point,
            "unit_input": traj.design.unit_input, "x0": [float(v) for v in traj.x0],
            "mode_names": {int(m): m.name for m in Mode}}
    return columns, meta


def plan_series(result) -> tuple[dict, dict]:
    """The columns (t, u, q) and metadata of a steering plan, for ``--out``: u[k] is held on
    [t[k], t[k+1]); the last row, the end of the plan, has u = 0 (the ball stops there)."""
    u = np.vstack([result.u, np.zeros((1, 2))])
    columns = {"t": result.t, "u": u, "q": result.q}
    meta = {"what": "steering plan: u[k] held on [t[k], t[k+1]) (u = 0 in the last row: the end), "
            "q = (x, y, qw, qx, qy, qz) of the exact model at t",
            "reached": bool(result.reached), "tol": result.tol,
            "reached_means": "position error <= tol * radius and rotation angle <= tol [rad]",
            "radius": result.radius, "position_error": result.position_error, "angle_error": result.angle_error,
            "q0": result.q0.tolist(), "q_target": result.q_target.tolist()}
    return columns, meta


def steer_json(result) -> dict:
    """JSON-able summary of a SteerResult."""
    return {"reached": result.reached, "radius": result.radius, "tol": result.tol,
            "position_error": result.position_error, "angle_error": result.angle_error,
            "iterations": result.iterations, "phases": list(result.phases),
            "errors": result.errors.tolist(), "sizes": [None if not np.isfinite(s) else float(s)
                                                        for s in result.sizes],
            "contraction": result.contraction.tolist(), "time": result.time,
            "rolled_distance": result.rolled_distance, "segments": len(result.u),
            "q0": result.q0.tolist(), "q_target": result.q_target.tolist(), "q_final": result.q[-1].tolist(),
            "plan": {"t": result.t.tolist(), "u": result.u.tolist()}}  # u[k] held on [t[k], t[k+1])


def steer_text(result) -> str:
    """The human-readable report; its local iterations are counted as ``SteerResult.iterations``."""
    verdict = "reached" if result.reached else "NOT reached"
    n_global = sum(p != "local" for p in result.phases)
    lines = [f"sphere of radius {result.radius:g}: {verdict} (position error <= tol * radius and angle <= tol, "
             f"tol = {result.tol:g})",
             f"  time {result.time:.3f} s, rolled distance {result.rolled_distance:.3f}, "
             f"{_plural(len(result.u), 'constant-input segment')}",
             f"  final position error {result.position_error:.3e}, angle {result.angle_error:.3e} rad",
             f"  {_plural(n_global, 'global phase')}, {_plural(result.iterations, 'local iteration')}",
             f"  {'step':<16} {'pos/rho':>10} {'angle [rad]':>12} {'size in (1)':>12}"]

    def row(name: str, k: int) -> str:
        return f"  {name:<16} {result.errors[k, 0]:10.3e} {result.errors[k, 1]:12.3e} {result.sizes[k]:12.3e}"

    lines.append(row("start", 0))
    local = 0
    for k, phase in enumerate(result.phases, start=1):
        local += phase == "local"
        lines.append(row(f"local {local}" if phase == "local" else f"{phase} phase", k))
    return "\n".join(lines)


def print_json(obj) -> None:
    print(json.dumps(obj, indent=2, allow_nan=False))



def _states(system, result) -> np.ndarray:
    """The plan's states at its grid: the result's own, else the system's rollout of the plan."""
    q = getattr(result, "q", None)
    return np.asarray(q) if q is not None and len(q) == len(result.t) else system.rollout(result.q0, result.t, result.u)


def _sizes(result) -> list:
    return [None if not np.isfinite(s) else float(s) for s in np.asarray(getattr(result, "sizes", []), dtype=float)]


def system_steer_json(system, result) -> dict:
    """JSON-able summary of a steering result on any System (the plan t, u included)."""
    q = _states(system, result)
    return {"system": system.name, "params": system.params, "reached": bool(result.reached), "tol": result.tol,
            "distance": system.distance(q[-1], result.q_target),
            "iterations": int(getattr(result, "iterations", 0)), "sizes": _sizes(result),
            "segments": len(result.u), "time": float(result.t[-1] - result.t[0]),
            "q0": np.asarray(result.q0).tolist(), "q_target": np.asarray(result.q_target).tolist(),
            "q_final": q[-1].tolist(), "plan": {"t": np.asarray(result.t).tolist(), "u": np.asarray(result.u).tolist()}}


def system_steer_text(system, result) -> str:
    """The human-readable report of a steering result on any System."""
    q = _states(system, result)
    sizes = _sizes(result)
    lines = [f"{system!r}: {'reached' if result.reached else 'NOT reached'} (distance <= tol = {result.tol:g})",
             f"  final distance {system.distance(q[-1], result.q_target):.3e}, time {result.t[-1] - result.t[0]:.3f}, "
             f"{_plural(len(result.u), 'constant-input segment')}, "
             f"{_plural(int(getattr(result, 'iterations', 0)), 'local iteration')}"]
    if sizes:
        lines.append("  size per iteration: " + ", ".join("-" if s is None else f"{s:.2e}" for s in sizes))
    return "\n".join(lines)


def system_plan_series(system, result) -> tuple[dict, dict]:
    """The columns (t, u, q) and metadata of a plan on any System, for ``--out`` (u = 0 in the last row)."""
    u = np.vstack([np.asarray(result.u).reshape(-1, 2), np.zeros((1, 2))])
    columns = {"t": np.asarray(result.t), "u": u, "q": _states(system, result)}
    meta = {"what": f"steering plan of the {system.name}: u[k] held on [t[k], t[k+1]) (u = 0 in the last row), "
            f"q = ({', '.join(system.state_names)}) at t", "system": system.name, "params": system.params,
            "inputs": list(system.input_names), "reached": bool(result.reached), "tol": result.tol,
            "q0": np.asarray(result.q0).tolist(), "q_target": np.asarray(result.q_target).tolist()}
    return columns, meta

__all__ = ["events_text", "plan_series", "print_json", "status_line", "steer_json", "steer_text", "stop_reason",
           "system_plan_series", "system_steer_json", "system_steer_text", "timeline_json", "timeline_text",
           "trajectory_json", "trajectory_series"]
