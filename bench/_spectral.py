"""The Chebyshev spectral integrator of (1): the baseline that bench/hybrid_spectral.py times the
closed-form phases against (tests/test_integrate.py checks its accuracy)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def _as_state(value: ArrayLike, name: str, dim: int) -> FloatArray:
    """``value`` as a finite float array whose last axis has length ``dim`` (ValueError naming ``name``)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != dim:
        raise ValueError(f"{name} must have shape (..., {dim}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


@lru_cache(maxsize=16)
def _chebyshev(n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Nodes, cumulative-integration matrix and barycentric weights on [-1, 1].

    Nodes are the Chebyshev extreme points ``s_j = -cos(pi j / n)`` (ascending).  The matrix
    ``Q`` maps values ``f(s_j)`` to ``int_{-1}^{s_j} p(s) ds`` where ``p`` is the degree-n
    interpolant (Clenshaw-Curtis cumulative quadrature).
    """
    j = np.arange(n + 1)
    theta = np.pi * (n - j) / n  # s_j = cos(theta_j), ascending in j
    nodes = np.cos(theta)
    nodes[0], nodes[-1] = -1.0, 1.0
    if n % 2 == 0:
        nodes[n // 2] = 0.0
    # values -> Chebyshev coefficients (DCT-I): c_k = 2/(n g_k) sum'' f_j T_k(s_j)
    k = np.arange(n + 1)
    tk = np.cos(np.outer(k, theta))  # tk[k, j] = T_k(s_j)
    half = np.ones(n + 1)
    half[[0, -1]] = 0.5
    to_coef = (2.0 / n) * tk * half[None, :] * half[:, None]
    # integrate coefficients: int T_0 = T_1, int T_1 = T_2/4, int T_k = T_{k+1}/(2(k+1))
    # - T_{k-1}/(2(k-1)); the constant is fixed later by the value at s = -1.
    integ = np.zeros((n + 2, n + 1))
    integ[1, 0] = 1.0
    integ[2, 1] = 0.25
    for m in range(2, n + 1):
        integ[m + 1, m] = 1.0 / (2.0 * (m + 1))
        integ[m - 1, m] -= 1.0 / (2.0 * (m - 1))
    vand = np.cos(np.outer(theta, np.arange(n + 2)))  # vand[j, k] = T_k(s_j)
    cum = vand @ integ @ to_coef
    cum -= cum[0]  # zero integral at the left node s_0 = -1
    weights = half * (-1.0) ** j
    for arr in (nodes, cum, weights):
        arr.flags.writeable = False
    return nodes, cum, weights


@dataclass(frozen=True)
class SpectralArc:
    """State along one arc, sampled at Chebyshev extreme nodes on ``[0, tau]``.

    Attributes
    ----------
    t : numpy.ndarray, shape (n + 1,)
        Ascending nodes with ``t[0] = 0`` and ``t[-1] = tau``.
    x : numpy.ndarray, shape (n + 1, 5)
        State at the nodes.
    u : numpy.ndarray, shape (n + 1, 2)
        Input at the nodes.
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray

    def __call__(self, times: ArrayLike) -> FloatArray:
        """Evaluate the state by barycentric Chebyshev interpolation.

        Parameters
        ----------
        times : float or array_like, shape (m,)
            Times in ``[0, tau]``.

        Returns
        -------
        numpy.ndarray
            Shape (5,) for scalar ``times`` and (m, 5) otherwise; exact at the nodes.

        Raises
        ------
        ValueError
            If ``times`` is not a finite scalar/1-D array inside ``[0, tau]``.
        """
        ta = np.asarray(times, dtype=np.float64)
        tau = float(self.t[-1])
        if ta.ndim > 1:
            raise ValueError(f"times must be a scalar or a 1-D array, got shape {ta.shape}")
        if not np.all(np.isfinite(ta)) or np.any(ta < 0.0) or np.any(ta > tau):
            raise ValueError(f"times must be finite and inside [0, tau] = [0, {tau}]")
        tv = np.atleast_1d(ta)
        if tau == 0.0:
            out = np.broadcast_to(self.x[0], (tv.size, 5)).copy()
        else:
            # barycentric weights are invariant under the affine map [-1, 1] -> [0, tau]
            _, _, weights = _chebyshev(self.t.size - 1)
            diff = tv[:, None] - self.t[None, :]
            exact = diff == 0.0
            kern = weights / np.where(exact, 1.0, diff)
            out = (kern @ self.x) / kern.sum(axis=1)[:, None]
            hit = exact.any(axis=1)
            out[hit] = self.x[np.argmax(exact[hit], axis=1)]
        return out[0] if ta.ndim == 0 else out


def integrate_inputs(
    x0: ArrayLike,
    u_of_t: Callable[[FloatArray], ArrayLike],
    tau: float,
    n: int = 48,
) -> SpectralArc:
    """Integrate (1) under a time-varying input with a Chebyshev spectral method.

    The input is sampled at the ``n + 1`` Chebyshev extreme nodes of ``[0, tau]`` and the
    triangular system is integrated in one pass (``x1, x2``, then ``x3``, then ``x4, x5``)
    with the Clenshaw-Curtis cumulative-integration matrix (built once per ``n``).  For
    smooth inputs the error decays spectrally in ``n``; ``n`` must resolve the integrands
    (products of up to four input/state factors), e.g. ``n = 48`` reaches ~1e-14 relative
    error for the unit-frequency input family over ``tau = 2 pi`` but needs ``n ~ 96`` for
    ``tau = 20``.

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state.
    u_of_t : callable
        Maps a 1-D array of times in ``[0, tau]`` to an array of shape ``(len, 2)``.
    tau : float
        Arc duration, ``tau >= 0``; ``tau == 0`` gives the degenerate arc at ``x0``.
    n : int, optional
        Polynomial degree (number of nodes minus one), ``n >= 2``.

    Returns
    -------
    SpectralArc
        Nodes, states and inputs at the nodes, callable for interpolation.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values, ``tau < 0`` or invalid ``n``.
    """
    xa = _as_state(x0, "x0", 5)
    if xa.shape != (5,):
        raise ValueError(f"x0 must have shape (5,), got {xa.shape}")
    if not callable(u_of_t):
        raise ValueError("u_of_t must be callable")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    tau_a = np.asarray(tau, dtype=np.float64)
    if tau_a.ndim != 0 or not np.isfinite(tau_a) or tau_a < 0.0:
        raise ValueError(f"tau must be a finite scalar >= 0, got {tau!r}")
    tau_f = float(tau_a)
    nodes, cum, _ = _chebyshev(int(n))
    t = 0.5 * tau_f * (nodes + 1.0)
    t[-1] = tau_f
    u = np.array(u_of_t(t.copy()), dtype=np.float64)
    if u.shape != (n + 1, 2):
        raise ValueError(f"u_of_t must return shape ({n + 1}, 2), got {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ValueError("u_of_t returned non-finite values")
    q = (0.5 * tau_f) * cum
    x = np.empty((n + 1, 5))
    u1, u2 = u[:, 0], u[:, 1]
    x[:, 0:2] = xa[0:2] + q @ u
    x1, x2 = x[:, 0], x[:, 1]
    x[:, 2] = xa[2] + q @ (x1 * u2 - x2 * u1)
    x3 = x[:, 2]
    x12 = x1 * x2
    x[:, 3] = xa[3] + q @ (x1 * x1 * u2 - (x3 + x12) * u1)
    x[:, 4] = xa[4] + q @ ((x12 - x3) * u2 - x2 * x2 * u1)
    return SpectralArc(t=t, x=x, u=u)
