"""Polynomials in five variables of weights (1, 1, 2, 3, 3), truncated above weighted degree 3.

The weights are those of the privileged coordinates of a (2, 3, 5) system and of the state of (1)
(x1, x2 of weight 1, x3 of weight 2, x4, x5 of weight 3). Up to weighted degree 3 there are 15
monomials; a polynomial is the array of its 15 coefficients, in the order of ``EXPONENTS``. The
nilpotent approximation and the map onto (1) live entirely in this ring (crosschain.systems._local_map).
"""

from __future__ import annotations

import itertools

import numpy as np

WEIGHTS = (1, 1, 2, 3, 3)
MAX_DEGREE = 3


def _exponents() -> np.ndarray:
    rows = [e for e in itertools.product(*[range(MAX_DEGREE // w + 1) for w in WEIGHTS])
            if sum(a * w for a, w in zip(e, WEIGHTS, strict=True)) <= MAX_DEGREE]
    rows.sort(key=lambda e: (sum(a * w for a, w in zip(e, WEIGHTS, strict=True)), tuple(-a for a in e)))
    return np.array(rows, dtype=int)


EXPONENTS = _exponents()  # (15, 5), by weighted degree: 1 | z1 z2 | z1^2 z1z2 z2^2 z3 | z1^3 ... z4 z5
N_MONOMIALS = len(EXPONENTS)
DEGREES = EXPONENTS @ np.array(WEIGHTS)
_INDEX = {tuple(e): k for k, e in enumerate(EXPONENTS)}
# product table: (i, j, k) with monomial i * monomial j = monomial k (dropped above MAX_DEGREE)
_PRODUCT = np.zeros((N_MONOMIALS * N_MONOMIALS, N_MONOMIALS))
for _i in range(N_MONOMIALS):
    for _j in range(N_MONOMIALS):
        _k = _INDEX.get(tuple(EXPONENTS[_i] + EXPONENTS[_j]))
        if _k is not None:
            _PRODUCT[_i * N_MONOMIALS + _j, _k] = 1.0


def variable(v: int) -> np.ndarray:
    """The polynomial z_v (v = 0..4)."""
    out = np.zeros(N_MONOMIALS)
    out[_INDEX[tuple(np.eye(5, dtype=int)[v])]] = 1.0
    return out


def constant(c: float) -> np.ndarray:
    out = np.zeros(N_MONOMIALS)
    out[0] = c
    return out


def mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p q, truncated above weighted degree 3 (p, q of shape (..., 15), broadcast)."""
    outer = p[..., :, None] * q[..., None, :]
    return outer.reshape(*outer.shape[:-2], N_MONOMIALS * N_MONOMIALS) @ _PRODUCT


def _diff_matrices() -> np.ndarray:
    out = np.zeros((5, N_MONOMIALS, N_MONOMIALS))
    for v in range(5):
        for k, e in enumerate(EXPONENTS):
            if e[v]:
                lower = e.copy()
                lower[v] -= 1
                out[v, k, _INDEX[tuple(lower)]] = e[v]
    return out


DIFF = _diff_matrices()  # DIFF[v] maps coefficients p to those of d p / d z_v: p @ DIFF[v]


def diff(p: np.ndarray, v: int) -> np.ndarray:
    """d p / d z_v (p of shape (..., 15))."""
    return p @ DIFF[v]


def part(p: np.ndarray, degree: int) -> np.ndarray:
    """The homogeneous part of weighted degree ``degree``."""
    return np.where(DEGREES == degree, p, 0.0)


def monomials(z: np.ndarray) -> np.ndarray:
    """The 15 monomials at points z, shape (..., 5) -> (..., 15)."""
    z = np.asarray(z, dtype=float)
    return np.prod(z[..., None, :] ** EXPONENTS, axis=-1)


def fit(values_at, degree_max: int = MAX_DEGREE) -> np.ndarray:
    """Coefficients (m, 15) of m polynomials of weighted degree <= degree_max known by their values.

    ``values_at(points)`` maps (k, 5) points to (k, m) values; exact for such polynomials (an
    interpolation on integer points, solved by least squares: rounding only).
    """
    keep = DEGREES <= degree_max
    pts = np.array(list(itertools.product(range(-1, 3), repeat=5)), dtype=float)  # 1024 points
    coef, *_ = np.linalg.lstsq(monomials(pts)[:, keep], np.asarray(values_at(pts), dtype=float), rcond=None)
    out = np.zeros((coef.shape[1], N_MONOMIALS))
    out[:, keep] = coef.T
    return out


__all__ = ["DEGREES", "DIFF", "EXPONENTS", "N_MONOMIALS", "WEIGHTS", "constant", "diff", "fit", "monomials", "mul",
           "part", "variable"]
