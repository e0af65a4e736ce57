"""The exact flow of (1) under a held (constant) input: what a zero-order-hold plant does between samples.

(1) is triangular: ``x1``, ``x2`` are integrals of ``u``, ``x3`` depends on ``x1, x2`` and ``x4``,
``x5`` on ``x1, x2, x3``; under a constant input every component is affine in t.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from crosschain._core.validate import as_array, real, real_array
from crosschain._generated.numpy_kernels import crosschain_f

FloatArray = NDArray[np.float64]


def flow_constant_input(x: ArrayLike, u: ArrayLike, t: ArrayLike) -> FloatArray:
    """Exact solution of (1) from ``x`` under the constant input ``u`` held for ``t``.

    With ``u = (a, b)`` constant, ``x1 = x1_0 + a t`` and ``x2 = x2_0 + b t``.  Substituting
    into (1), the ``t`` and ``t**2`` coefficients of ``x3dot``, ``x4dot`` and ``x5dot``
    cancel identically (the field ``f = a h1 + b h2`` satisfies ``Df f = 0``), so every
    component is affine in ``t``::

        x3 = x3_0 + (b x1_0 - a x2_0) t
        x4 = x4_0 + (b x1_0**2 - a (x3_0 + x1_0 x2_0)) t
        x5 = x5_0 + (b (x1_0 x2_0 - x3_0) - a x2_0**2) t

    i.e. ``x(t) = x0 + t * f(x0, u)``, exact up to rounding and valid for any real ``t``
    (negative ``t`` flows backwards).

    Parameters
    ----------
    x : array_like, shape (5,) or (n, 5)
        State(s) at the start of the hold.
    u : array_like, shape (2,) or (n, 2)
        Constant input(s); one input for a batch of states, or one per state.
    t : float or array_like, shape (m,)
        Time or 1-D array of times.

    Returns
    -------
    numpy.ndarray
        Shape ``(5,)`` or ``(n, 5)`` for scalar ``t``, with a first axis of length m for 1-D ``t``
        (the time axis comes first).

    Raises
    ------
    ValueError
        On wrong shapes or non-finite entries in ``x``, ``u`` or ``t``.
    """
    xs, _ = as_array(x, "x", 5)
    us, _ = as_array(u, "u", 2)
    if xs.ndim == 2 and us.ndim == 2 and xs.shape[0] != us.shape[0]:
        raise ValueError(f"u: batch of {us.shape[0]} does not match x's {xs.shape[0]}")
    vel = crosschain_f(xs, us)  # constant velocity: the explicit coefficients listed above
    if np.ndim(t) == 0 and not isinstance(t, np.ndarray):
        return np.broadcast_to(xs, vel.shape) + real(t, "t") * vel
    ts = real_array(t, "t")
    if ts.ndim > 1:
        raise ValueError(f"t: expected a scalar or a 1-D array, got shape {ts.shape}")
    return np.broadcast_to(xs, vel.shape) + ts.reshape(ts.shape + (1,) * vel.ndim) * vel


__all__ = ["flow_constant_input"]
