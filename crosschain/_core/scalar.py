"""The one-state path: the generated plain-float kernels (generated/scalar_kernels.py).

A NumPy kernel on a size-1 array costs ~1 ms of array overhead; the scalar kernel of the
same name computes the same operations on floats in a few microseconds. Callers
(``SwitchedFeedback``, ``to_xi``, ``to_x``, ``xi_dot``) try :func:`floats` on their input and
take this path when it is one plain state. Overflow (Python floats raise where NumPy returns
inf) falls back to the NumPy kernel, so the result is the batch kernel's in every case.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._generated import numpy_kernels as _N
from crosschain._generated import scalar_kernels as _S

_SUFFIX = ("g0", "gpi")
_FLOATS = (float, int)  # exact types only: bool, numpy.bool_ and strings take the checked path
_F64 = np.dtype(np.float64)
_isfinite = math.isfinite
_FALLBACK = (OverflowError, ValueError, ZeroDivisionError)


def floats(value, n: int) -> list[float] | None:
    """value as a list of n finite floats if it is one plain state, else None (the caller's
    checked path then validates it and raises the right ValueError)."""
    t = type(value)
    if t is np.ndarray:
        if value.shape != (n,) or value.dtype != _F64:
            return None
        out = value.tolist()
    elif t is list or t is tuple:
        if len(value) != n:
            return None
        for v in value:
            if type(v) not in _FLOATS and type(v) is not np.float64:
                return None
        out = [float(v) for v in value]
    else:
        return None
    for v in out:
        if not _isfinite(v):
            return None
    return out


def _by_gamma(module, quantity: str, gi: int):
    return getattr(module, f"crosschain_{quantity}_{_SUFFIX[gi]}")


LAW = tuple(_by_gamma(_S, "law", gi) for gi in (0, 1))
_LAW_BATCH = tuple(_by_gamma(_N, "law", gi) for gi in (0, 1))
X_TO_XI = tuple(_by_gamma(_S, "x_to_xi", gi) for gi in (0, 1))
XI_TO_X = tuple(_by_gamma(_S, "xi_to_x", gi) for gi in (0, 1))
XI_DOT = tuple(_by_gamma(_S, "xi_dot", gi) for gi in (0, 1))


def law(gi: int, x: list[float], alpha: float, theta: float, eps, direction: int, d2_point: int) -> tuple:
    """The 13 outputs of crosschain_law_<g0|gpi> (LAW_OUTPUTS) at one state."""
    try:
        return LAW[gi](x, alpha, theta, eps[0], eps[1], eps[2], direction, d2_point)
    except _FALLBACK:
        return tuple(_LAW_BATCH[gi](np.array([x]), alpha, theta, *eps, direction, d2_point)[0].tolist())


def x_to_xi(gi: int, x: list[float], alpha: float) -> tuple:
    try:
        return X_TO_XI[gi](x, alpha)
    except _FALLBACK:
        return tuple(_by_gamma(_N, "x_to_xi", gi)(np.array([x]), alpha)[0].tolist())


def xi_to_x(gi: int, xi: list[float], alpha: float) -> tuple:
    try:
        return XI_TO_X[gi](xi, alpha)
    except _FALLBACK:
        return tuple(_by_gamma(_N, "xi_to_x", gi)(np.array([xi]), alpha)[0].tolist())


def xi_dot(gi: int, xi: list[float], mu: list[float], alpha: float) -> tuple:
    try:
        return XI_DOT[gi](xi, mu, alpha)
    except _FALLBACK:
        return tuple(_by_gamma(_N, "xi_dot", gi)(np.array([xi]), np.array([mu]), alpha)[0].tolist())
