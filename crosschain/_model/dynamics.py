"""The system (1), its Lie brackets, and the derived mu-dynamics (26)-(27)."""

from __future__ import annotations

import math

import numpy as np

from crosschain._core import scalar
from crosschain._core.kernels import by_gamma
from crosschain._core.modes import Gamma
from crosschain._core.validate import as_array, as_xi, check_alpha
from crosschain._generated import numpy_kernels as K


def _pair(a, a_name: str, a_len: int, b, b_name: str, b_len: int):
    av, sa = as_xi(a) if a_name == "xi" else as_array(a, a_name, a_len)
    bv, sb = as_array(b, b_name, b_len)
    if av.ndim == 2 and bv.ndim == 2 and av.shape[0] != bv.shape[0]:
        raise ValueError(f"{b_name}: batch of {bv.shape[0]} does not match {a_name}'s {av.shape[0]}")
    return av, bv, sa and sb


def f(x, u) -> np.ndarray:
    """x_dot = h1(x) u1 + h2(x) u2 of (1).

    Parameters
    ----------
    x : array_like, shape (5,) or (n, 5)
        State.
    u : array_like, shape (2,) or (n, 2)
        Inputs.

    Returns
    -------
    numpy.ndarray, shape (5,) or (n, 5)
    """
    xs, us, _single = _pair(x, "x", 5, u, "u", 2)
    return K.crosschain_f(xs, us)


def brackets(x) -> np.ndarray:
    """The vector fields h1, h2 of (1) and the derived brackets h3, h4, h5 of (2)-(4).

    Parameters
    ----------
    x : array_like, shape (5,) or (n, 5)
        State.

    Returns
    -------
    numpy.ndarray, shape (5, 5) or (n, 5, 5)
        Columns h1, ..., h5 at x; the determinant is 72 everywhere (LARC (5)).
    """
    xs, _single = as_array(x, "x", 5)
    out = np.concatenate([K.crosschain_vector_fields(xs), K.crosschain_brackets(xs)], axis=-1)
    return out


def xi_dot(xi, mu, alpha: float = 1.0, gamma: float = math.pi) -> np.ndarray:
    """Derived mu-dynamics xi_dot (26), corrected: see generated/ERRATA.md.

    Parameters
    ----------
    xi : array_like, shape (5,) or (n, 5)
        (r, d, phi, z1, z2).
    mu : array_like, shape (2,) or (n, 2)
        (mu1, mu2) of (27).
    alpha : float
        Aspect ratio, > 0.
    gamma : {0, pi}
        Final reference of phi (43).

    Returns
    -------
    numpy.ndarray, shape (5,) or (n, 5)
    """
    a = check_alpha(alpha)
    g = Gamma.of(gamma)
    xl, ml = scalar.floats(xi, 5), scalar.floats(mu, 2)
    if xl is not None and ml is not None and xl[0] >= 0.0:  # one state: the generated scalar kernel
        return np.array(scalar.xi_dot(g.index, xl, ml, a))
    xs, ms, _single = _pair(xi, "xi", 5, mu, "mu", 2)
    return by_gamma("xi_dot", g)(xs, ms, a)


def mu_to_u(xi, mu, alpha: float = 1.0) -> np.ndarray:
    """Feedback transformation (27), derived: u from mu at xi (the same for both gamma).

    Parameters
    ----------
    xi : array_like, shape (5,) or (n, 5)
        (r, d, phi, z1, z2).
    mu : array_like, shape (2,) or (n, 2)
        (mu1, mu2).
    alpha : float
        Aspect ratio of the loop (14), > 0.

    Returns
    -------
    numpy.ndarray, shape (2,) or (n, 2)
        (u1, u2) = (C^2 mu1 - r S mu2, alpha (2/3 S3 + 2 S) mu1 + 2 r alpha C2 mu2).
    """
    xs, ms, _single = _pair(xi, "xi", 5, mu, "mu", 2)
    return K.crosschain_mu_to_u(xs, ms, check_alpha(alpha))
