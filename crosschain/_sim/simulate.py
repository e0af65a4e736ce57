"""Closed-loop simulation of (1) under the switched feedback: the dispatch to a simulator.

Both simulators integrate the original dynamics (1) in x; the figure-8 coordinates only
decide the input. ``hybrid`` (crosschain._sim.hybrid) is event-driven, one exact phase per mode;
``sampled`` (crosschain._sim.sampled) is the digital controller, u held for dt. This module
builds the feedback from a design (or takes one), validates the arguments once, and knows
nothing of how a design was chosen (crosschain.tuning chooses one).
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._core.design import Design, design_from
from crosschain._core.validate import MIN_DT, choice, flag, homogeneous_size, positive, positive_int, steerable_state
from crosschain._law.feedback import SwitchedFeedback
from crosschain._sim.hybrid import hybrid_run
from crosschain._sim.sampled import sampled_run
from crosschain._sim.trajectory import Recorder, Trajectory

__all__ = ["MAX_SAMPLES", "METHODS", "MIN_DT", "REACH_TOL", "SWITCHING_TOL", "simulate"]

METHODS = ("hybrid", "sampled")
SWITCHING_TOL = 1e-11  # the law's switching-set tolerance at unit size (scaled by the size of x0)
REACH_TOL = 1e-6  # default reach tolerance: reached requires max_i |x_final_i| <= tol
REL_TOL_MAX = 1e-3  # tol <= 1e-3 max(1, max_i |x0_i|): a run that did not move can never be reached
MAX_SAMPLES = 1e8  # sampled: at most t_max / dt samples (~1e8 steps is hours of computing)


def simulate(x0, *, design: Design | None = None, feedback: SwitchedFeedback | None = None,
             alpha: float = 1.0, gamma: float = math.pi, method: str = "hybrid", dt: float = 1e-3,
             t_max: float = 100.0, theta: float | None = None, direction: int = 0, d2_point: int = 0,
             tol: float = REACH_TOL, dense: bool = True, max_phases: int = 10_000) -> Trajectory:
    """Simulate (1) in closed loop with the switched feedback from x0.

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state of (1), of homogeneous size at most 1e5 (``crosschain._core.validate.MAX_SIZE``:
        beyond it the rounding of the loops, ~1e-15 size^3, nears 1e-3 of the state).
    design : Design, optional
        The law's design choices (e.g. ``crosschain.tuning.tune(x0).design``); theta None is
        fixed by (34) at x0. Exclusive with ``feedback`` and the loose design keywords.
    feedback : SwitchedFeedback, optional
        A ready feedback (its design and switching tolerances are used as they are).
    alpha : float
        Aspect ratio of the loop (14), in [0.01, 50] (``crosschain.ALPHA_RANGE``).
    gamma : {0, pi}
        Final reference of phi (43).
    method : {"hybrid", "sampled"}
        Event-driven exact phases, or a zero-order hold at period dt.
    dt : float
        Sampling period (sampled) or output resolution (hybrid), >= 1e-9; sampled runs take
        at most 1e8 samples (t_max / dt).
    t_max : float
        Time limit, > 0; a run that has not reached the origin by then returns
        ``reached = False``.
    theta : float, optional
        Pre-rotation angle (any angle is admissible: (1) is invariant under (35)-(39));
        None: the angle (34) of x0 (0 where x1 = x2 = 0, there (34) is undefined).
    direction : {0, 1, -1}
        Direction of travel on the loop to the far end of D1 (psi = direction * pi);
        0 lets the law's cost choose. See SwitchedFeedback.
    d2_point : {0, 1, -1}
        Point of D2 (psi = d2_point * pi/2) where z2 is steered; 0: the nearer one.
    tol : float
        Reach tolerance: ``reached`` is True only when the run ends at the origin with
        max_i |x_final_i| <= tol. Default 1e-6; at most 1e-3 max(1, max_i |x0_i|), so that a
        state that did not move is never reached. States whose x4, x5 are ~1e9 or more carry
        rounding ~1e-16 |x|: pass a tol that large.
    dense : bool
        Record every output sample (hybrid: every dt within each phase; sampled: every
        sample); else only the switching instants and the final state.
    max_phases : int
        Safety bound on the number of phases (hybrid).

    Returns
    -------
    Trajectory
        ``reached`` True only within ``tol``; ``n_switches`` counts every mode change and every
        reversal of a travel.
    """
    xs = steerable_state(x0)
    method = choice(method, "method", METHODS)
    dt = positive(dt, "dt")
    t_max = positive(t_max, "t_max")
    if dt < MIN_DT:
        raise ValueError(f"dt: must be >= {MIN_DT:g}, got {dt:g}")
    if method == "sampled" and t_max / dt > MAX_SAMPLES:
        raise ValueError(f"dt: t_max / dt = {t_max / dt:.3g} samples exceeds {MAX_SAMPLES:g}; raise dt or lower t_max")
    tol = positive(tol, "tol")
    tol_max = REL_TOL_MAX * max(1.0, float(np.max(np.abs(xs))))
    if tol > tol_max:
        raise ValueError(f"tol: must be <= 1e-3 max(1, max|x0_i|) = {tol_max:.3g} (a run that did not move "
                         f"must not count as reached), got {tol:g}")
    dense = flag(dense, "dense")
    max_phases = positive_int(max_phases, "max_phases")
    loose = (alpha, gamma, theta, direction, d2_point) != (1.0, math.pi, None, 0, 0)
    if feedback is not None:
        if not isinstance(feedback, SwitchedFeedback):
            raise ValueError(f"feedback: expected a crosschain.SwitchedFeedback, got {type(feedback).__name__}")
        if design is not None or loose:
            raise ValueError("feedback: give either feedback= or a design (design= or its keywords), not both")
        K = feedback
    else:
        design = design_from(design, alpha=alpha, gamma=gamma, theta=theta, direction=direction, d2_point=d2_point)
        K = SwitchedFeedback(design=design._for_valid_state(xs), tol=SWITCHING_TOL, scale=1.0 + homogeneous_size(xs))
    if method == "hybrid":
        rec, reached, t_final, x_final = hybrid_run(K, xs, dt, t_max, dense, max_phases)
    else:
        rec, reached, t_final, x_final = sampled_run(K, xs, dt, t_max, Recorder(), dense, tol=tol)
    # the simulator's "origin" is the law's (its switching tolerances); reached is the user's
    reached = bool(reached) and float(np.max(np.abs(x_final))) <= tol
    return rec.result(reached, t_final if reached else math.nan, x_final, method=method, design=K.design,
                      x0=xs.copy(), tol=tol)
