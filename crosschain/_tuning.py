"""Per-state tuning of the switched law's free design choices for the shortest reach time.

The law of Section III-D leaves three choices free: the aspect ratio alpha of the loop
(14), the final reference gamma in {0, pi} of (43), and the pre-rotation angle theta
((34) is one admissible choice; (1) is invariant under every rotation (35)-(39)). Every
choice reaches the origin in finite time, but not in the same time. ``tune`` simulates
each candidate (a full hybrid simulation, ~8 ms) and keeps the fastest.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from crosschain._transform import prerotation_angle
from crosschain._validate import as_array, choice, gamma_index, positive, real

DEFAULT_ALPHAS = (0.5, 1.0, 2.0, 4.0)
DEFAULT_GAMMAS = (0.0, math.pi)
N_THETA = 12
# two reach times closer than this (relative) are a tie, broken by the candidate order
TIE_RTOL = 1e-12


@dataclass(frozen=True)
class TunedChoice:
    """The fastest design choice found for one initial state.

    Attributes
    ----------
    alpha : float
        Aspect ratio of the loop (14).
    gamma : float
        Final reference of phi, 0 or pi (43).
    theta : float
        Pre-rotation angle; pass it to ``crosschain.simulate(..., theta=theta)``.
    t_final : float
        Reach time of the hybrid (or sampled) simulation with this choice.
    n_evaluated : int
        Number of candidates simulated.
    n_reached : int
        Number of candidates that reached the origin within t_max.
    t_default : float
        Reach time of the default choice (alpha = 1, gamma = pi, theta of (34)), nan when
        it is not among the candidates or did not reach the origin.
    """

    alpha: float
    gamma: float
    theta: float
    t_final: float
    n_evaluated: int
    n_reached: int = 0
    t_default: float = math.nan


def default_thetas(x0) -> tuple[float, ...]:
    """The angle of (34) for x0, then N_THETA equally spaced angles k 2 pi / N_THETA in (-pi, pi]."""
    xs, _ = as_array(x0, "x0", 5)
    grid = [math.remainder(2.0 * math.pi * k / N_THETA, 2.0 * math.pi) for k in range(N_THETA)]
    return (prerotation_angle(xs), *grid)


def _floats(values, name: str, check) -> tuple[float, ...]:
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        values = (values,)
    out = tuple(check(v, name) for v in values)
    if not out:
        raise ValueError(f"{name}: must contain at least one value")
    return out


def tune(x0, alphas=DEFAULT_ALPHAS, gammas=DEFAULT_GAMMAS, thetas=None, method: str = "hybrid", *,
         dt: float = 1e-3, t_max: float = 100.0) -> TunedChoice:
    """Search alpha, gamma and theta for the shortest reach time from x0.

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state of (1).
    alphas : sequence of float
        Candidate aspect ratios (> 0).
    gammas : sequence of {0, pi}
        Candidate final references.
    thetas : sequence of float, optional
        Candidate pre-rotation angles; default: the angle of (34), then 12 angles
        k pi / 6 (``default_thetas``).
    method : {"hybrid", "sampled"}
        Simulator of each candidate (sampled is ~200 times slower).
    dt : float
        Sampling period of the sampled method (> 0).
    t_max : float
        Time limit of each simulation (> 0); a candidate that does not reach the origin by
        then is discarded.

    Returns
    -------
    TunedChoice
        The candidate with the least reach time. Ties (relative difference <= 1e-12) go to
        the earliest candidate in the order thetas (outer), alphas, gammas (inner), so the
        result is deterministic; with the defaults the first candidate is the law's default
        theta of (34) and the smallest alpha.

    Raises
    ------
    ValueError
        On bad input.
    RuntimeError
        When no candidate reaches the origin within t_max.

    Notes
    -----
    ``crosschain.simulate(x0, alpha=c.alpha, gamma=c.gamma, theta=c.theta, method=method,
    dt=dt)`` reproduces ``c.t_final`` exactly (the same computation).
    """
    from crosschain._simulate import simulate

    xs, single = as_array(x0, "x0", 5)
    if not single:
        raise ValueError("x0: expected one state of shape (5,)")
    a_list = _floats(alphas, "alphas", positive)
    g_list = tuple((0.0, math.pi)[gamma_index(g)] for g in _floats(gammas, "gammas", lambda v, n: v))
    th_list = default_thetas(xs) if thetas is None else _floats(thetas, "thetas", real)
    method = choice(method, "method", ("hybrid", "sampled"))
    dt = positive(dt, "dt")
    t_max = positive(t_max, "t_max")
    theta34 = prerotation_angle(xs)
    best: tuple[float, float, float, float] | None = None
    n_eval = n_reached = 0
    t_default = math.nan
    for th in th_list:
        for a in a_list:
            for g in g_list:
                n_eval += 1
                try:
                    tr = simulate(xs, alpha=a, gamma=g, method=method, dt=dt, t_max=t_max, theta=th,
                                  dense=False)
                except RuntimeError:  # a phase without finite duration: this choice fails here
                    continue
                if not tr.reached or not math.isfinite(tr.t_final):
                    continue
                n_reached += 1
                t = float(tr.t_final)
                if th == theta34 and a == 1.0 and g == math.pi and math.isnan(t_default):
                    t_default = t
                if best is None or t < best[3] * (1.0 - TIE_RTOL):
                    best = (a, g, th, t)
    if best is None:
        raise RuntimeError(f"tune: none of the {n_eval} candidates reached the origin within t_max = {t_max}")
    return TunedChoice(best[0], best[1], best[2], best[3], n_eval, n_reached, t_default)


def tuned_gain(x0, **kwargs) -> float:
    """t_final of the default choice divided by the tuned one (>= 1 when the default is a candidate)."""
    c = tune(x0, **kwargs)
    return float(c.t_default / c.t_final) if np.isfinite(c.t_default) else math.nan


__all__ = ["DEFAULT_ALPHAS", "DEFAULT_GAMMAS", "TunedChoice", "default_thetas", "tune", "tuned_gain"]
