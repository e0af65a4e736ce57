"""The event-driven (hybrid) closed loop: one run, phase by phase on the closed forms.

The law's decision at the start of each phase and the phase itself (its duration, end state and,
for the dense output, the state and input along it) come from the closed forms that
derive/phases.py emits (``crosschain._sim.closed_form``): a travel along the loop is
x(t) = Rot_theta x(r, d, phi0 + mu2 t, z1, z2), every other phase has constant u and the affine
flow x + t f(x, u) of (1). No numerical integration (the spectral integrator of
bench/_spectral.py is the baseline of the bench and a reference of tests/test_closed.py).
With ``unit_input`` the phases are the same, on the unit-input clock (``unit_clock``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crosschain._core.modes import Mode
from crosschain._core.unit import unit_inputs
from crosschain._generated import scalar_kernels as S
from crosschain._law.feedback import SwitchedFeedback
from crosschain._sim.closed_form import (
    I_MODE,
    I_MU,
    I_PEAK,
    I_TAU,
    I_U,
    SHORT_RTOL,
    STALL_AFTER,
    end_state,
    loop_basis,
    loop_coeffs,
    no_duration,
    step_one,
    travel_states,
    xi_start,
)
from crosschain._sim.trajectory import Recorder
from crosschain._sim.unit_clock import law_time_within, travel_times_along, unit_durations


@dataclass
class Phase:
    """One phase of a closed-loop run: it starts at time t in state x and lasts tau.

    mode, mu, u: the law's decision at x (u constant unless mode is travel; normalised for a
    unit-input run); xi0: (r, d, phi, z1, z2) at the start (phi in the law's branch, z1 on
    it); u_peak: max ||u|| over the phase (exact: travel peaks at one of its ends,
    derive/phases.py; 1 for a unit-input run); tau_law: its duration in the paper law's time
    (phi_dot = mu2 on a travel; = tau unless the run is unit-input).
    """

    t: float
    tau: float
    mode: int
    mu: np.ndarray
    u: np.ndarray
    xi0: np.ndarray
    x: np.ndarray
    u_peak: float
    tau_law: float = 0.0
    u_law: np.ndarray | None = None  # the paper law's u at x (None: u itself)


@dataclass
class PhaseRun:
    """The phases of one run and how it ended (the hybrid simulator's outcome)."""

    phases: list[Phase]
    reached: bool
    t_final: float  # time of the origin (nan when not reached)
    t_end: float  # time the run stopped
    x_final: np.ndarray
    alpha: float
    gamma_index: int
    theta: float
    unit_input: bool = False  # times on the unit-input clock, u normalised (Design.unit_input)

    @property
    def u_peak(self) -> float:
        """max ||u|| over the phases before the origin (exact)."""
        return max((p.u_peak for p in self.phases if p.mode != Mode.ORIGIN), default=0.0)


def run_phases(x0, *, alpha: float, gamma_index: int, theta: float, eps: tuple[float, float, float],
               direction: int = 0, d2_point: int = 0, t_max: float = 100.0, max_phases: int = 10_000,
               unit_input: bool = False) -> PhaseRun:
    """The event sequence from x0, phase by phase on the closed forms (inputs already validated).

    With ``unit_input`` the same phases in the same order, on the unit-input clock (times,
    t_max and the recorded inputs u / ||u||; see the module docstring).

    Raises
    ------
    RuntimeError
        When a phase has no finite duration (as the hybrid simulator).
    """
    gi = int(gamma_index)
    par = (float(alpha), float(theta), *map(float, eps), float(direction), float(d2_point))
    x, t, t_law, short = np.array(x0, dtype=float), 0.0, 0.0, 0
    phases: list[Phase] = []
    for _ in range(max_phases):
        row = step_one(x, gi, par)
        mode, tau = int(row[I_MODE]), float(row[I_TAU])
        # a law that keeps asking for vanishing phases has stalled: stop, do not spin (in law time, so that
        # a unit-input run stops at the same phase)
        short = short + 1 if tau <= SHORT_RTOL * (1.0 + t_law) else 0
        if short > STALL_AFTER:
            break
        u, peak, u_law = row[I_U:I_U + 2].copy(), float(row[I_PEAK]), None
        if unit_input:
            u, peak, u_law = unit_inputs(u), (1.0 if peak > 0 else 0.0), u
        ph = Phase(t, 0.0, mode, row[I_MU:I_MU + 2].copy(), u, xi_start(row, gi), x, peak, u_law=u_law)
        phases.append(ph)
        if mode == Mode.ORIGIN:
            return PhaseRun(phases, True, t, t, x, alpha, gi, theta, unit_input)
        if not math.isfinite(tau) or tau < 0:
            raise RuntimeError(no_duration(mode, t))
        tau_u = float(unit_durations(row, gi, alpha)[0]) if unit_input else tau
        if tau_u > t_max - t:  # cut at t_max (the user's clock)
            tau_u = t_max - t
            tau = law_time_within(row, gi, alpha, tau_u) if unit_input else tau_u
        ph.tau, ph.tau_law = tau_u, tau
        x, t, t_law = end_state(x, row, tau, gi, alpha, theta), t + tau_u, t_law + tau
        if t >= t_max:
            break
    return PhaseRun(phases, False, math.nan, t, x, alpha, gi, theta, unit_input)


def _grid(ph: Phase, dt: float) -> np.ndarray:
    """The hybrid's sample times within a phase, in the law's time: linspace(0, tau_law, n_out + 1)[:-1]
    with n_out from the recorded duration (tau_law = tau unless the run is unit-input)."""
    n_out = int(min(max(math.ceil(ph.tau / dt), 1), 4000))
    return np.arange(n_out) * (ph.tau_law / n_out)


def _affine_samples(ph: Phase, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # one state's velocity from the plain-float kernel (the NumPy kernel costs ~15 us on one state)
    u_law = ph.u if ph.u_law is None else ph.u_law
    xs = ph.x + ts[:, None] * np.array(S.crosschain_f(ph.x.tolist(), u_law.tolist()))
    if ph.u_law is not None and ph.tau_law > 0:
        ts = ts * (ph.tau / ph.tau_law)  # unit-input: constant u, unit time = ||u_law|| law time
    return ts, xs, np.broadcast_to(ph.u, (ts.size, 2))


def _unit_travel(run: PhaseRun, ph: Phase, ts, us) -> tuple[np.ndarray, np.ndarray]:
    """A travel's law-time samples at their unit-input times, with u / ||u|| (unit-input runs)."""
    if not run.unit_input:
        return ts, us
    return travel_times_along(ph.xi0[2], ph.mu[1], ts, ph.xi0[0], run.alpha), unit_inputs(us)


def phase_samples(run: PhaseRun, ph: Phase, dt: float, dense: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (from the phase start), states and inputs recorded for one phase (the hybrid's grid)."""
    if not dense:  # the phase's start only: the state and the law's input there
        return np.zeros(1), ph.x[None, :], ph.u[None, :]
    ts = _grid(ph, dt)
    if ph.mode == Mode.TRAVEL:
        xs, us = travel_states(ph.xi0, ph.mu[1], ts, run.alpha, run.gamma_index, run.theta)
        return _travel_samples(run, ph, ts, xs, us)
    return _affine_samples(ph, ts)


def _travel_samples(run: PhaseRun, ph: Phase, ts, xs, us) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A travel's samples as recorded: on the run's clock, starting exactly where the last phase
    ended, with the law's input there."""
    ts, us = _unit_travel(run, ph, ts, us)
    xs[0], us[0] = ph.x, ph.u
    return ts, xs, us


def dense_samples(run: PhaseRun, dt: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``phase_samples(run, ph, dt, True)`` of every phase before the origin, the monomials of all
    the travels evaluated in one pass (their fixed cost paid once a run, not once a phase)."""
    phases = [ph for ph in run.phases if ph.mode != Mode.ORIGIN]
    grids = [_grid(ph, dt) for ph in phases]
    travels = [k for k, ph in enumerate(phases) if ph.mode == Mode.TRAVEL]
    out = [None if ph.mode == Mode.TRAVEL else _affine_samples(ph, ts) for ph, ts in zip(phases, grids, strict=True)]
    if travels:
        basis = loop_basis(np.concatenate([phases[k].xi0[2] + phases[k].mu[1] * grids[k] for k in travels]))
        i = 0
        for k in travels:
            ph, n = phases[k], grids[k].size
            xu = (loop_coeffs(ph.xi0, ph.mu[1], run.alpha, run.gamma_index, run.theta) @ basis[:, i:i + n]).T
            i += n
            out[k] = _travel_samples(run, ph, grids[k], xu[:, :5], xu[:, 5:])
    return out


def record(run: PhaseRun, rec, dt: float, dense: bool):
    """Feed a recorder (``.switch(t, mode)``, ``.add(t, x, u, mu, mode)``) with the run's samples,
    as the hybrid simulator records them; returns rec."""
    samples = iter(dense_samples(run, dt)) if dense else None
    for ph in run.phases:
        rec.switch(ph.t, ph.mode, float(np.sign(ph.mu[1])) if ph.mode == Mode.TRAVEL else 0.0)
        if ph.mode == Mode.ORIGIN:
            rec.add(ph.t, ph.x, np.zeros(2), ph.mu, ph.mode)
            return rec
        ts, xs, us = next(samples) if dense else phase_samples(run, ph, dt, False)
        rec.add(ph.t + ts, xs, us, ph.mu, ph.mode)
    last = rec.last_mode if rec.last_mode is not None else Mode.TRAVEL
    rec.add(run.t_end, run.x_final, np.zeros(2), np.zeros(2), last)
    return rec


def hybrid_run(K: SwitchedFeedback, x0: np.ndarray, dt: float, t_max: float, dense: bool,
               max_phases: int = 10_000) -> tuple[Recorder, bool, float, np.ndarray]:
    """Run the event-driven closed loop; returns (recorder, reached, t_final, x_final).

    ``reached`` is the law's verdict (Case 0: x on the origin within the law's tolerances);
    the caller judges the final state against its own tolerance.

    Raises
    ------
    RuntimeError
        When a phase has no finite duration.
    """
    run = run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps,
                     direction=K.direction, d2_point=K.d2_point, t_max=t_max, max_phases=max_phases,
                     unit_input=K.unit_input)
    return record(run, Recorder(), dt, dense), run.reached, run.t_final, run.x_final


__all__ = ["Phase", "PhaseRun", "dense_samples", "hybrid_run", "phase_samples", "record", "run_phases"]
