"""The fixed Monte-Carlo suites (small: CI, full: make montecarlo) and the special initial states (singular and
degenerate sets)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from crosschain._core.validate import choice, positive
from crosschain._model.transform import to_x
from crosschain.montecarlo._batch import run_one
from crosschain.montecarlo._criteria import WEIGHTS, boolean, default_t_max, gamma_value, integer_at_least
from crosschain.montecarlo._report import MonteCarloReport, RunResult, rerun_command
from crosschain.montecarlo._runner import run_montecarlo

SUITES = {"full": (10_000, 1_000), "small": (100, 20)}  # states in [-2, 2]^5 and in [-10, 10]^5
SUITE_BOXES = (2.0, 10.0)
SUITE_SEEDS = (20240, 20241)  # one seed per box: the same states for every (alpha, gamma)
SUITE_ALPHAS = (0.5, 1.0, 2.0)
SUITE_GAMMAS = (0.0, math.pi)
# forced plans (direction, d2_point) of the law, run on the first box's first states at alpha = 1
SUITE_PLANS = tuple((dr, d2) for dr in (0, 1, -1) for d2 in (0, 1, -1) if (dr, d2) != (0, 0))
SUITE_PLAN_STATES = {"full": 1_000, "small": 20}


def run_suite(name: str, jobs: int = 2, progress: bool = True, scheduler=None) -> list[MonteCarloReport]:
    """The fixed Monte-Carlo suites (hybrid): every alpha, gamma, plan and box of the design space.

    ``"full"``: 10,000 states in [-2, 2]^5 and 1,000 in [-10, 10]^5;
    ``"small"``: 100 and 20; each for gamma in {0, pi} and alpha in {0.5, 1, 2}, with the
    law's own plan. Then each of the 8 forced plans (direction, d2_point) in SUITE_PLANS on
    the first 1,000 (small: 20) states of [-2, 2]^5, alpha = 1, gamma in {0, pi}.

    Returns
    -------
    list of MonteCarloReport
        Box, then gamma, then alpha (12 reports), then plan, then gamma (16 reports).
    """
    name = choice(name, "name", tuple(SUITES))
    jobs = integer_at_least(jobs, "jobs", 1)
    progress = boolean(progress, "progress")
    out = []
    for box, n, seed in zip(SUITE_BOXES, SUITES[name], SUITE_SEEDS, strict=True):
        for gamma in SUITE_GAMMAS:
            for alpha in SUITE_ALPHAS:
                out.append(run_montecarlo(n, seed, box, alpha=alpha, gamma=gamma, jobs=jobs, progress=progress,
                                          scheduler=scheduler))
    for direction, d2_point in SUITE_PLANS:
        for gamma in SUITE_GAMMAS:
            out.append(run_montecarlo(SUITE_PLAN_STATES[name], SUITE_SEEDS[0], SUITE_BOXES[0], alpha=1.0,
                                      gamma=gamma, jobs=jobs, progress=progress, direction=direction,
                                      d2_point=d2_point, scheduler=scheduler))
    return out


def _dilate(x, lam: float) -> np.ndarray:
    """The dilation of (1): (l x1, l x2, l^2 x3, l^3 x4, l^3 x5); it maps each special set onto itself."""
    return np.asarray(x, dtype=float) * lam ** WEIGHTS


def special_states(scale: float = 1.0, *, alpha: float = 1.0, gamma: float = math.pi) -> list[tuple[str, np.ndarray]]:
    """Initial states on the sets where the law or the coordinates are singular or degenerate.

    Parameters
    ----------
    scale : float
        Dilation factor l > 0 applied to every state ((l x1, l x2, l^2 x3, l^3 x4,
        l^3 x5), which maps each of the sets below onto itself).
    alpha, gamma
        Used for the states built in figure-8 coordinates with :func:`crosschain.to_x`
        (r = 1e-8, sigma2, z1 = 0).

    Returns
    -------
    list of (str, numpy.ndarray)
        Name and state: x1 = x2 = 0 (pre-rotation undefined), states in D
        (x1 = x3 = 0, (x4, x5) != 0; with x2 != 0 the pre-rotation takes them
        off D, with x2 = 0 they stay there and need Case 4), x1 = 0 exactly,
        zeta = 0 (x3 = -x1 x2), r = 1e-8, sigma1 ((0, d, 0, 0, 0)), sigma2
        (z = 0, phi = gamma), z1 = 0 with z2 != 0 at phi = gamma (erratum (50)),
        the origin, and states of size 1e3.
    """
    lam = positive(scale, "scale")
    a = positive(alpha, "alpha")
    g = gamma_value(gamma)
    gc = g.center  # gamma's representative in its branch of phi

    def fig8(r, d, dphi, z1, z2):
        return to_x([r, d, gc + dphi, z1, z2], a, g)

    big = 1e3
    raw = [
        ("x1 = x2 = 0 (theta undefined)", [0.0, 0.0, 1.0, 1.0, 1.0]),
        ("x1 = x2 = 0, x3 < 0", [0.0, 0.0, -0.5, 2.0, -1.0]),
        ("D, x2 > 0", [0.0, 1.0, 0.0, 1.0, 1.0]),
        ("D, x2 < 0", [0.0, -2.0, 0.0, 0.5, -0.1]),
        ("D, x2 = 0 (stays in D)", [0.0, 0.0, 0.0, 1.0, -2.0]),
        ("D, x2 = 0, x4 = 0", [0.0, 0.0, 0.0, 0.0, 1.0]),
        ("D, x2 = 0, x5 = 0, x4 < 0", [0.0, 0.0, 0.0, -1.0, 0.0]),
        ("D, x2 = 0, x5 = 0, x4 > 0", [0.0, 0.0, 0.0, 1.0, 0.0]),
        ("x1 = 0", [0.0, 1.0, 0.5, 0.3, -0.2]),
        ("x1 = 0, x4 = 0", [0.0, -1.0, -0.7, 0.0, 0.4]),
        ("zeta = 0 (x3 = -x1 x2)", [1.0, 0.5, -0.5, 0.2, 0.1]),
        ("zeta = 0, x1 < 0", [-0.8, 1.2, 0.96, -0.3, 0.5]),
        ("r = 1e-8", fig8(1e-8, 0.3, 0.5, 0.1, -0.2)),
        ("r = 1e-8, z = 0", fig8(1e-8, 0.3, 0.5, 0.0, 0.0)),
        ("r = 1e-8, d = 0, z = 0", fig8(1e-8, 0.0, 2.0, 0.0, 0.0)),
        ("sigma1, d > 0", [0.0, 0.7, 0.0, 0.0, 0.0]),
        ("sigma1, d < 0", [0.0, -0.7, 0.0, 0.0, 0.0]),
        ("sigma2, d > 0", fig8(0.8, 0.3, 0.0, 0.0, 0.0)),
        ("sigma2, d = 0", fig8(0.8, 0.0, 0.0, 0.0, 0.0)),
        ("sigma2, d < 0", fig8(0.8, -0.5, 0.0, 0.0, 0.0)),
        ("z1 = 0, z2 != 0 at phi = gamma", fig8(0.8, 0.3, 0.0, 0.0, 0.5)),
        ("z1 = 0, z2 != 0 at the far end", fig8(0.8, 0.3, math.pi, 0.0, -0.5)),
        ("origin", [0.0] * 5),
        ("size 1e3: x1", [big, 0.0, 0.0, 0.0, 0.0]),
        ("size 1e3: x2", [0.0, big, 0.0, 0.0, 0.0]),
        ("size 1e3: x3", [0.0, 0.0, big, 0.0, 0.0]),
        ("size 1e3: x4 (in D)", [0.0, 0.0, 0.0, big, 0.0]),
        ("size 1e3: x5 (in D)", [0.0, 0.0, 0.0, 0.0, big]),
        ("size 1e3: diagonal", list(big / math.sqrt(5.0) * np.array([1.0, -1.0, 1.0, -1.0, 1.0]))),
    ]
    return [(name, _dilate(x, lam)) for name, x in raw]


@dataclass
class SpecialResult(RunResult):
    """A :class:`RunResult` of a named special state, with its rerun command."""

    name: str = ""
    rerun: str = ""


def run_special(*, alpha: float = 1.0, gamma: float = math.pi, scale: float = 1.0,
                t_max: float | None = None) -> list[SpecialResult]:
    """Simulate (hybrid) every state of :func:`special_states` and judge it.

    Parameters
    ----------
    alpha : float
        Aspect ratio, > 0.
    gamma : {0, pi}
        Final reference of phi.
    scale : float
        Dilation of the states, > 0.
    t_max : float or None
        Time limit, > 0; None uses ``default_t_max(1e3 scale^3)``.

    Returns
    -------
    list of SpecialResult
        In the order of :func:`special_states`.
    """
    a = positive(alpha, "alpha")
    g = gamma_value(gamma)
    lam = positive(scale, "scale")
    t_max = default_t_max(1e3 * lam**3) if t_max is None else positive(t_max, "t_max")
    out = []
    for name, x in special_states(lam, alpha=a, gamma=g):
        res = run_one(x, alpha=a, gamma=g, method="hybrid", dt=1e-3, t_max=t_max)
        out.append(SpecialResult(**asdict(res), name=name,
                                 rerun=rerun_command(x, a, g, "hybrid", t_max, 1e-3)))
    return out


__all__ = ["SUITES", "SUITE_ALPHAS", "SUITE_BOXES", "SUITE_GAMMAS", "SUITE_PLANS", "SUITE_SEEDS", "SpecialResult",
           "run_special", "run_suite", "special_states"]
