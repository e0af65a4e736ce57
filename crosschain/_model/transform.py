"""Figure-8 coordinates: Lemma 1 and (13)-(17), with (44) and its companion for gamma = pi."""

from __future__ import annotations

import math

import numpy as np

from crosschain._core import scalar
from crosschain._core.design import angle34
from crosschain._core.kernels import by_gamma
from crosschain._core.modes import Gamma
from crosschain._core.validate import as_array, as_xi, check_alpha, one_state, real
from crosschain._generated import numpy_kernels as K


def to_xi(x, alpha: float = 1.0, gamma: float = math.pi) -> np.ndarray:
    """Inverse transform x -> xi = (r, d, phi, z1, z2) (Lemma 1, corrected (25)).

    Parameters
    ----------
    x : array_like, shape (5,) or (n, 5)
        State of (1).
    alpha : float
        Aspect ratio of the loop (14), > 0.
    gamma : {0, pi}
        Final reference of phi (43). phi is returned in the branch
        (-pi, pi] for gamma = 0 and (-2 pi, 0] for gamma = pi, as (44) requires.

    Returns
    -------
    numpy.ndarray, shape (5,) or (n, 5)
        (r, d, phi, z1, z2). On r = 0 (x1 = x3 = 0, which includes D of (20)),
        phi is indefinite and set to gamma's representative (0 or -pi), and z = (x4, x5).
    """
    a = check_alpha(alpha)
    g = Gamma.of(gamma)
    xl = scalar.floats(x, 5)
    if xl is not None:  # one state: the generated scalar kernel
        xi = np.array(scalar.x_to_xi(g.index, xl, a))
        if xi[0] == 0.0:
            xi[2] = g.center
        return xi
    xs, _single = as_array(x, "x", 5)
    xi = by_gamma("x_to_xi", g)(xs, a)
    xi[..., 2] = np.where(xi[..., 0] == 0.0, g.center, xi[..., 2])
    return xi


def to_x(xi, alpha: float = 1.0, gamma: float = math.pi) -> np.ndarray:
    """Forward transform xi -> x of (13)-(17) (gamma = 0) or with (44) (gamma = pi).

    Parameters
    ----------
    xi : array_like, shape (5,) or (n, 5)
        (r, d, phi, z1, z2) with r >= 0; any real phi (beyond the branch it
        counts the extra windings of the loop).
    alpha : float
        Aspect ratio of the loop (14), > 0.
    gamma : {0, pi}
        Final reference of phi (43).

    Returns
    -------
    numpy.ndarray, shape (5,) or (n, 5)
        The state x of (1).
    """
    a = check_alpha(alpha)
    g = Gamma.of(gamma)
    xl = scalar.floats(xi, 5)
    if xl is not None and xl[0] >= 0.0:  # one state: the generated scalar kernel
        return np.array(scalar.xi_to_x(g.index, xl, a))
    xis, _single = as_xi(xi)
    return by_gamma("xi_to_x", g)(xis, a)


def jacobian(xi, alpha: float = 1.0, gamma: float = math.pi) -> np.ndarray:
    """Jacobian dx/dxi of the forward transform (13)-(17) (or with (44) for gamma = pi).

    Parameters
    ----------
    xi : array_like, shape (5,) or (n, 5)
        (r, d, phi, z1, z2).
    alpha : float
        Aspect ratio of the loop (14), > 0.
    gamma : {0, pi}
        Final reference of phi (43).

    Returns
    -------
    numpy.ndarray, shape (5, 5) or (n, 5, 5)
        Row i, column j: dx_i / dxi_j. Its determinant is 4 alpha r^2 (2C^4 - C^2 + 2)/3,
        zero iff r = 0.
    """
    xis, _single = as_xi(xi)
    a = check_alpha(alpha)
    return by_gamma("jacobian", Gamma.of(gamma))(xis, a)


def prerotation_angle(x0) -> float:
    """Pre-rotation angle theta of (34).

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state.

    Returns
    -------
    float
        atan2(x2, x1), so that Rot_theta^-1 (x1, x2) = (|(x1, x2)|, 0); 0 where
        x1 = x2 = 0 (there (34) is undefined).
    """
    return angle34(one_state(x0))


def rotate(x, theta: float) -> np.ndarray:
    """Pre-rotation (36)-(38): x_bar = Rot_theta^-1 x.

    Parameters
    ----------
    x : array_like, shape (5,) or (n, 5)
        State of (1).
    theta : float
        Rotation angle; (x1, x2) and (x4, x5) are rotated by -theta, x3 is kept.

    Returns
    -------
    numpy.ndarray, shape (5,) or (n, 5)
        x_bar. (1) is invariant: d/dt x_bar = h1(x_bar) u1_bar + h2(x_bar) u2_bar with
        u_bar = Rot_theta^-1 u (39).
    """
    xs, _single = as_array(x, "x", 5)
    return K.crosschain_rotate(xs, real(theta, "theta"))
