"""The Monte-Carlo success criterion: when does a run's final state count as the origin?

One criterion, for every method: with s = max_i |x0_i|,

    succeeded  <=>  max_i |x_final_i| <= final_tolerance(x0) = min(ABS_TOL max(1, s)^3, REL_TOL s).

``REL_TOL s``: the run must end at least 1000 times closer to the origin than it started,
so a state that did not move (x_final = x0 != 0) can never pass. ``ABS_TOL max(1, s)^3``:
1e-6 at unit size, growing like s^3 because x4, x5 do (the dilation of (1)), where the
rounding of the loops lives (~1e-16 s^3). The runner passes this tolerance to
``simulate(tol=...)``, so ``reached`` and ``succeeded`` are the same verdict.
"""

from __future__ import annotations

import numbers

import numpy as np

from crosschain._core.design import Design, design_from
from crosschain._core.modes import Gamma
from crosschain._core.validate import as_array, choice, homogeneous_size, one_state, positive
from crosschain._sim.simulate import METHODS

ABS_TOL = 1e-6  # max|x_final| <= ABS_TOL max(1, s)^3 ...
REL_TOL = 1e-3  # ... and <= REL_TOL s, s = max|x0_i| (module docstring)
WEIGHTS = np.array([1, 1, 2, 3, 3])  # dilation weights of x1..x5 in (1)


def integer_at_least(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    if int(value) < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {value}")
    return int(value)


def boolean(value, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {value!r}")
    return bool(value)


def check_run(seed, box, *, design: Design | None, alpha, gamma, direction, d2_point, method, jobs, progress,
              dt, t_max) -> tuple[int, float, Design, str, int, bool, float, float]:
    """The arguments every Monte-Carlo entry point takes, validated in one place (ValueError naming the argument).

    Returns (seed, box, design, method, jobs, progress, dt, t_max), t_max None replaced by
    :func:`default_t_max`; the design's theta must be None (each state gets its angle (34)).
    """
    seed = integer_at_least(seed, "seed", 0)
    box = positive(box, "box")
    design = design_from(design, alpha=alpha, gamma=gamma, direction=direction, d2_point=d2_point)
    if design.theta is not None:
        raise ValueError("design: theta must be None in a Monte-Carlo (each state gets its angle (34))")
    method = choice(method, "method", METHODS)
    if design.unit_input and method != "hybrid":  # the sampled batch runs the paper's law
        raise ValueError("design: unit_input=True runs on the hybrid engine only; use method='hybrid'")
    jobs = integer_at_least(jobs, "jobs", 1)
    progress = boolean(progress, "progress")
    dt = positive(dt, "dt")
    t_max = default_t_max(box, method) if t_max is None else positive(t_max, "t_max")
    return seed, box, design, method, jobs, progress, dt, t_max


def gamma_value(gamma) -> Gamma:
    return Gamma.of(gamma)


def box_size(box: float) -> float:
    """Homogeneous size max(B, B^(1/2), B^(1/3)) of the corner (B, ..., B) of the box."""
    return max(box, box ** 0.5, box ** (1.0 / 3.0))


T_MAX_PER_SIZE = {"hybrid": 1e4, "sampled": 100.0}  # t_max = factor (1 + homogeneous size) [s]


def default_t_max(box: float, method: str = "hybrid") -> float:
    """Default time limit for states in [-box, box]^5 (see the module docstring)."""
    b = positive(box, "box")
    method = choice(method, "method", METHODS)
    return T_MAX_PER_SIZE[method] * (1.0 + box_size(b))


def state_t_max(x0, method: str = "hybrid") -> float:
    """Default time limit for one state: ``default_t_max`` with the state's own homogeneous size.

    The law's reach time is at most 3 pi + c(alpha, gamma) s, s = max(|x1|, |x2|, |x3|^(1/2),
    |x4|^(1/3), |x5|^(1/3)) (docs/montecarlo.md); the limit is orders of magnitude above it, and
    the same as a Monte-Carlo's for a box whose corner has the size of x0.
    """
    method = choice(method, "method", METHODS)
    return T_MAX_PER_SIZE[method] * (1.0 + homogeneous_size(one_state(x0)))


def final_tolerance(x0) -> float:
    """The tolerance on max_i |x_final_i| of a run from x0: min(ABS_TOL max(1, s)^3, REL_TOL s).

    s = max_i |x0_i|; 0 at the origin (where only x_final = 0 passes). See the module docstring.
    """
    s = float(np.max(np.abs(one_state(x0))))
    return min(ABS_TOL * max(1.0, s) ** 3, REL_TOL * s)


def succeeded(x0, x_final) -> bool:
    """Whether a run from x0 that ended at x_final reached the origin (the one criterion).

    False whenever x_final = x0 != 0: a state that did not move never passes.
    """
    xf, single = as_array(x_final, "x_final", 5)
    if not single:
        raise ValueError("x_final: expected one state of shape (5,)")
    return bool(np.max(np.abs(xf)) <= final_tolerance(x0))


__all__ = ["ABS_TOL", "REL_TOL", "WEIGHTS", "box_size", "default_t_max", "final_tolerance", "succeeded"]
