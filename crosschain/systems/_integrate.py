"""The flow of a held input where no closed form exists: Gragg-Bulirsch-Stoer extrapolation.

One step of length H runs the explicit midpoint rule with n_j = 2, 4, ..., 2 K substeps and
extrapolates the K results to h -> 0 (Aitken-Neville in h^2: the midpoint rule's error has an
expansion in even powers of h when n is even; Hairer, Norsett & Wanner, Solving ODEs I, II.9).
The step is one CasADi Function built from the system's generated field Function, so the
coefficients are computed (n_j), not transcribed. The last two columns of the tableau differ by
an estimate of the error of the lower one (order 2 K - 2); the step is accepted when that estimate
is below ATOL + RTOL |q| in every component, so the accepted value (order 2 K) is more accurate
than the bound. The step size control is the usual one (Hairer & Wanner's ODEX, simplified to a
fixed order).
"""

from __future__ import annotations

import math
import threading

import casadi
import numpy as np

from crosschain.systems._sqp import Bound

COLUMNS = 8  # K: order 2 K = 16; 65 field evaluations per step
ATOL = 1e-13  # per-step bound on the error estimate, absolute part (state units)
RTOL = 1e-13  # and relative part
STATED_ERROR = 1e-11  # a held segment's error, max-norm relative to 1 + |q|: tests/test_systems.py measures it
MAX_STEPS = 20_000  # per held segment: beyond it the flow is taken to run into a singularity
# a step below this fraction of the hold: the fields' time scale has shrunk 1e6-fold, i.e. the flow runs
# into a blow-up (the snake's D = 0, regularity ~D^6 ~ 1e-36 there); it would otherwise creep on
# geometrically, ~20,000 steps (2 s) before MAX_STEPS. Plans' flows take 1-11 steps, none below 0.07 |h|.
MIN_STEP = 1e-6
SAFETY, SHRINK, GROW = 0.9, 0.2, 4.0  # the step size controller's factor and its limits
EXPONENT = 1.0 / (2 * COLUMNS - 1)  # the estimate is of order 2 K - 2: local error ~ step^(2 K - 1)


def extrapolation_step(rhs: casadi.Function, n: int, columns: int = COLUMNS) -> casadi.Function:
    """casadi.Function (q, u, H) -> (q_new, err) stacked: one extrapolated step of the field u1 g1 + u2 g2.

    Parameters
    ----------
    rhs : casadi.Function
        (q, u) -> q_dot, q of size n, u of size 2.
    n : int
        Dimension of the state.
    columns : int
        K, the number of midpoint sequences (n_j = 2 j, j = 1..K).
    """
    q = casadi.SX.sym("q", n)
    u = casadi.SX.sym("u", 2)
    H = casadi.SX.sym("H")
    f0 = rhs(q, u)
    table: list[list[casadi.SX]] = []
    seq = [2 * (j + 1) for j in range(columns)]
    for j, nj in enumerate(seq):
        h = H / nj
        prev, cur = q, q + h * f0
        for _ in range(nj - 1):
            prev, cur = cur, prev + 2 * h * rhs(cur, u)
        row = [cur]
        for k in range(1, j + 1):
            ratio = (seq[j] / seq[j - k]) ** 2 - 1.0
            row.append(row[k - 1] + (row[k - 1] - table[j - 1][k - 1]) / ratio)
        table.append(row)
    best, lower = table[-1][-1], table[-1][-2]
    # one output (q_new, err) stacked: one conversion per call instead of two
    return casadi.Function("gbs_step", [q, u, H], [casadi.vertcat(best, best - lower)], ["q", "u", "H"], ["out"])


class HeldFlow:
    """The adaptive flow q(h) of q_dot = g(q) u under a held u, on a CasADi extrapolation step."""

    def __init__(self, rhs: casadi.Function, n: int) -> None:
        self._step = extrapolation_step(rhs, n)
        self._n = n
        self._local = threading.local()  # each thread its own buffers: a system may be shared between threads

    def _bound(self) -> Bound:
        """The step called into NumPy buffers (a third of a step's cost is the conversions of a plain call)."""
        bound = getattr(self._local, "bound", None)
        if bound is None:
            bound = self._local.bound = Bound(self._step, [np.zeros(self._n), np.zeros(2), np.zeros(1)])
        return bound

    def __call__(self, q: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
        """The state after holding u for h (h of either sign); ValueError naming h when it cannot finish."""
        q = np.asarray(q, dtype=float).copy()
        if h == 0.0:
            return q
        sign, remaining = math.copysign(1.0, h), abs(h)
        step = remaining  # every call starts afresh: the same inputs give the same bits
        bound = self._bound()
        for _ in range(MAX_STEPS):
            step = min(step, remaining)
            out = bound(q, u, sign * step)[0].ravel()  # the buffer: overwritten by the next step
            new, err = out[:self._n].copy(), out[self._n:]
            ratio = float(np.max(np.abs(err) / (ATOL + RTOL * np.maximum(np.abs(q), np.abs(new)))))
            if math.isfinite(ratio) and ratio <= 1.0:
                q, remaining = new, remaining - step
                if remaining <= 1e-15 * abs(h):
                    return q
                step *= min(GROW, SAFETY * ratio ** -EXPONENT) if ratio > 0 else GROW
            else:
                step *= max(SHRINK, SAFETY * ratio ** -EXPONENT) if math.isfinite(ratio) else SHRINK
            if step <= MIN_STEP * abs(h):
                break
        raise ValueError(f"h: the flow under u = {np.asarray(u).tolist()} does not reach h = {h:g} "
                         f"(the step size fell to {step:.3g} at {abs(h) - remaining:.6g}): the state runs into "
                         "the singular set, where the fields blow up")


__all__ = ["ATOL", "COLUMNS", "MIN_STEP", "RTOL", "STATED_ERROR", "HeldFlow", "extrapolation_step"]
