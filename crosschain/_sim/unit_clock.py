"""The unit-input clock (Design.unit_input, u = K(x) / ||K(x)||): the same phases, in the same order,
with the same end states; only the clock changes, dt_unit = ||u_law|| dt_law ((1) is driftless).

A constant-u phase lasts ||u|| tau; a travel (|phi_dot| = 1) lasts int ||u|| dphi over its quarter
loop, ``travel_time`` (Gauss-Legendre on the generated integrand ``crosschain_travel_norm``).
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._core.modes import Mode
from crosschain._generated import numpy_kernels as K
from crosschain._sim.closed_form import GAMMA_C, I_MODE, I_MU, I_PSI, I_TAU, I_U, F

QUARTER = 0.5 * math.pi
# travel_time: 16 Gauss-Legendre nodes on each of the 10 panels of a quarter loop [k, k + 1] pi/2, graded
# towards its ends (c = cos 2 phi = +-1, where ||u|| ~ sqrt(phi^2 + 4 alpha^2) nears a complex zero for
# small alpha) and its middle (c = 0, where ||u|| ~ sqrt(1/2 + 4 alpha^2 c^2) does for large alpha):
# relative error <= 1e-14 against scipy's quad over ALPHA_RANGE (tests/test_unit_input.py)
TRAVEL_GL_NODES = 16
_GRADING = (1 / 8, 1 / 64)
TRAVEL_BREAKS = tuple(sorted({0.0, 0.5, 1.0} | {b for f in _GRADING for b in (f, 1 - f, 0.5 - f / 2, 0.5 + f / 2)}))
_GL_X, _GL_W = np.polynomial.legendre.leggauss(TRAVEL_GL_NODES)


def travel_time(phi_a, phi_b, r, alpha) -> np.ndarray:
    """Duration at ||u|| = 1 of a travel from phi_a to phi_b: r int ||u||/r dphi (|phi_dot| = 1 in law time).

    Arrays broadcast (shape (n,) or scalars). [phi_a, phi_b] must lie in one quarter loop
    [k, k + 1] pi/2 (up to the law's tolerance: travels end at the next multiple of pi/2), the
    quarter of its midpoint; the integrand ``crosschain_travel_norm`` is smooth and positive
    there, and the fixed rule (TRAVEL_GL_NODES on TRAVEL_BREAKS) is accurate to rounding.
    """
    a, b, r, alpha = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (phi_a, phi_b, r, alpha)))
    lo, hi = np.minimum(a, b)[..., None], np.maximum(a, b)[..., None]
    q = np.floor(0.5 * (lo + hi) / QUARTER)
    pts = np.sort(np.concatenate([lo, hi, np.clip((q + np.array(TRAVEL_BREAKS)) * QUARTER, lo, hi)], axis=-1),
                  axis=-1)
    half, mid = 0.5 * np.diff(pts, axis=-1), 0.5 * (pts[..., 1:] + pts[..., :-1])
    phi = mid[..., None] + half[..., None] * _GL_X
    g = K.crosschain_travel_norm(phi, 1.0, alpha[..., None, None])
    return r * np.sum(half * np.sum(_GL_W * g, axis=-1), axis=-1)


def travel_times_along(phi0: float, mu2: float, s, r: float, alpha: float) -> np.ndarray:
    """travel_time(phi0, phi0 + mu2 s_k, r, alpha) at every sample s_k (law time, ascending from 0) of
    one travel: one composite rule on the samples and TRAVEL_BREAKS together, summed cumulatively.

    Every panel lies inside one of travel_time's graded panels, so each is integrated at least
    as accurately, with at most TRAVEL_GL_NODES (n + 10) evaluations instead of 12 TRAVEL_GL_NODES n.
    """
    s = np.asarray(s, dtype=float)
    if s.size < 2:
        return np.zeros(s.size)
    ends = phi0 + mu2 * s[[0, -1]]
    lo, hi = float(ends.min()), float(ends.max())
    q = math.floor(0.5 * (lo + hi) / QUARTER)
    br = (q + np.array(TRAVEL_BREAKS)) * QUARTER
    s_br = (br[(br > lo) & (br < hi)] - phi0) / mu2
    pts = np.unique(np.concatenate([s, s_br]))
    half, mid = 0.5 * np.diff(pts), 0.5 * (pts[1:] + pts[:-1])
    g = K.crosschain_travel_norm(phi0 + mu2 * (mid[:, None] + half[:, None] * _GL_X), 1.0, alpha)
    cum = np.concatenate([[0.0], np.cumsum(half * (g @ _GL_W))])
    return r * cum[np.searchsorted(pts, s)] - r * cum[np.searchsorted(pts, s[0])]


def unit_durations(S: np.ndarray, gi: int, alpha, tau=None) -> np.ndarray:
    """The unit-input durations of the phases in step rows S (n, len(STEP_FIELDS)) lasting tau
    (law time; default their full tau): ||u|| tau, a travel's travel_time, 0 at the origin.
    alpha: scalar or shape (n,)."""
    S = np.atleast_2d(S)
    n = S.shape[0]
    tau = S[:, I_TAU] if tau is None else np.broadcast_to(np.asarray(tau, dtype=float), (n,))
    alpha = np.broadcast_to(np.asarray(alpha, dtype=float), (n,))
    mode = S[:, I_MODE].astype(int)
    with np.errstate(invalid="ignore"):  # inf * 0: a phase without finite duration stays inf / nan
        out = np.hypot(S[:, I_U], S[:, I_U + 1]) * tau
    tr = np.flatnonzero((mode == Mode.TRAVEL) & np.isfinite(tau))
    if tr.size:
        phi0 = S[tr, I_PSI] + GAMMA_C[gi]
        out[tr] = travel_time(phi0, phi0 + S[tr, I_MU + 1] * tau[tr], S[tr, F["r"]], alpha[tr])
    out[mode == Mode.ORIGIN] = 0.0
    return out


def law_time_within(row: np.ndarray, gi: int, alpha: float, budget: float) -> float:
    """The law time after which the phase of ``row`` has used ``budget`` of unit-input time
    (budget < its unit duration): exact for constant u, bisection on travel_time for a travel."""
    tau = float(row[I_TAU])
    if int(row[I_MODE]) != Mode.TRAVEL:
        return budget / float(np.hypot(row[I_U], row[I_U + 1]))
    phi0, m2, r = float(row[I_PSI]) + GAMMA_C[gi], float(row[I_MU + 1]), float(row[F["r"]])
    lo, hi = 0.0, tau
    for _ in range(60):  # the unit time is increasing in the law time: 60 halvings reach rounding
        mid = 0.5 * (lo + hi)
        if float(travel_time(phi0, phi0 + m2 * mid, r, alpha)) < budget:
            lo = mid
        else:
            hi = mid
    return lo


__all__ = ["QUARTER", "TRAVEL_BREAKS", "TRAVEL_GL_NODES", "law_time_within", "travel_time", "travel_times_along",
           "unit_durations"]
