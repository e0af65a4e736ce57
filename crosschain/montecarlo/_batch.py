"""The closed loop from a batch of initial states, each judged by the one criterion: what the local runner
and the streamed / distributed runner both run on their batches."""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from crosschain._core.design import Design, design_from
from crosschain._core.modes import event_name
from crosschain._core.validate import steerable_state
from crosschain._sim.batch import run_batch
from crosschain._sim.simulate import REACH_TOL, SWITCHING_TOL, simulate
from crosschain.montecarlo._criteria import final_tolerance, succeeded
from crosschain.montecarlo._report import RunResult


def run_one(x0, *, design: Design | None = None, alpha: float = 1.0, gamma: float = math.pi,
            method: str = "hybrid", dt: float = 1e-3, t_max: float = 100.0, direction: int = 0,
            d2_point: int = 0) -> RunResult:
    """Simulate one state and judge it; never raises for a failing law (the failure is recorded).

    The design (``design=``, or alpha, gamma, direction, d2_point) has theta None: every state
    gets its own angle (34).
    """
    design = design_from(design, alpha=alpha, gamma=gamma, direction=direction, d2_point=d2_point)
    x0 = np.asarray(x0, dtype=float)
    xl = [float(v) for v in x0]
    try:
        tol = final_tolerance(x0)
        # simulate judges reached by the criterion's own tolerance (at the origin x0, any tol > 0)
        traj = simulate(x0, design=design, method=method, dt=dt, t_max=t_max, dense=False,
                        tol=tol if tol > 0 else REACH_TOL)
    except Exception as exc:  # the failure is the result, with its rerun command
        return RunResult(xl, False, False, math.nan, -1, math.nan, f"{type(exc).__name__}: {exc}")
    err = float(np.max(np.abs(traj.x_final)))
    last = traj.events[-1][1] if traj.events else ""
    ok = traj.reached and succeeded(x0, traj.x_final)  # the same verdict: simulate judged by tol
    reason = ""
    if not ok:
        reason = (f"origin not reached (max|x| <= {tol:.3g}): stopped at t = {float(traj.t[-1]):.6g} of "
                  f"t_max = {t_max:.6g} after {traj.n_switches} mode changes, max|x| = {err:.3g}")
    return RunResult(xl, bool(ok), bool(traj.reached), float(traj.t_final), int(traj.n_switches), err,
                     reason, last)


def run_states(states: np.ndarray, design: Design, method: str, dt: float, t_max: float) -> list[RunResult]:
    if method == "hybrid":
        return run_closed(states, design, dt, t_max)
    return [run_one(x, design=design, method=method, dt=dt, t_max=t_max) for x in states]


def run_closed(states: np.ndarray, design: Design, dt: float, t_max: float) -> list[RunResult]:
    """``run_one`` of every state (hybrid), all at once on the closed-form batch engine.

    The same results field for field: ``simulate`` runs the same closed forms one state at a
    time, and a state's run is the same to the bit alone or in a batch (tests/test_montecarlo.py).
    States that ``simulate`` rejects (beyond what double precision can steer) go through
    ``run_one``, which records the rejection as the failure.
    """
    out: list[RunResult | None] = [None] * len(states)
    valid = []
    for i, x0 in enumerate(states):
        try:
            steerable_state(x0)
        except ValueError:
            out[i] = run_one(x0, design=design, method="hybrid", dt=dt, t_max=t_max)
            continue
        valid.append(i)
    if valid:
        B = run_batch(states[valid], alpha=design.alpha, gamma_index=design.gamma.index,
                      direction=design.direction, d2_point=design.d2_point, tol=SWITCHING_TOL, t_max=t_max,
                      unit_input=design.unit_input)
    for j, i in enumerate(valid):
        x0 = states[i]
        xl = [float(v) for v in x0]
        if B.error[j]:
            out[i] = RunResult(xl, False, False, math.nan, -1, math.nan, B.error[j])
            continue
        xf = B.x_final[j]
        err = float(np.max(np.abs(xf)))
        old, new = (int(m) for m in B.last_change[j])
        last = event_name(old, new) if old >= 0 else ""
        tol = final_tolerance(x0)
        # simulate's verdict with the criterion's tolerance, as run_one asks for it
        reached = bool(B.reached[j]) and err <= (tol if tol > 0 else REACH_TOL)
        ok = reached and succeeded(x0, xf)
        n_sw = int(B.n_switches[j])
        reason = ""
        if not ok:
            reason = (f"origin not reached (max|x| <= {tol:.3g}): stopped at t = {float(B.t_end[j]):.6g} of "
                      f"t_max = {t_max:.6g} after {n_sw} mode changes, max|x| = {err:.3g}")
        out[i] = RunResult(xl, bool(ok), reached, float(B.t_final[j]) if reached else math.nan, n_sw, err,
                           reason, last)
    return out  # type: ignore[return-value]


class Progress:
    """A plain-text progress bar on stderr (carriage return, no dependency)."""

    def __init__(self, total: int, label: str, enabled: bool, width: int = 30) -> None:
        self.total, self.label, self.enabled, self.width = total, label, enabled, width
        self.t0 = time.perf_counter()
        self.last = -1.0

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < self.total and now - self.last < 0.2:
            return
        self.last = now
        frac = done / self.total if self.total else 1.0
        fill = round(self.width * frac)
        el = now - self.t0
        eta = el / frac - el if frac > 0 else math.nan
        sys.stderr.write(f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total} "
                         f"{100 * frac:5.1f}%  {el:6.1f} s" + (f", ~{eta:.0f} s left " if done < self.total else "  "))
        if done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


__all__ = ["Progress", "run_closed", "run_one", "run_states"]
