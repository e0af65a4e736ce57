"""Property tests (hypothesis): round trips of the figure-8 transform, rotation
equivariance (35)-(39), and generated NumPy == CasADi == SymPy for f and xi_dot.

Tolerances follow the dilation of (1): x1, x2 have weight 1, x3 weight 2 and
x4, x5 weight 3, so with s = max(|x1|, |x2|, |x3|^(1/2), |x4|^(1/3), |x5|^(1/3))
an error in x_k is measured against s^(w_k). Every expression evaluated here
is a polynomial or a few trigonometric terms of O(1) condition, so a relative
error of 1e-12 (about 5000 ulp) is ample for rounding and still 1e-4 below any
formula mistake (a wrong coefficient changes the result by O(1) relatively).
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import crosschain
import crosschain._generated as gen
from derive.model import MU, XI, U, X, alpha
from derive.model import f as f_sym

from conftest import GAMMA, GAMMA_C, derived  # gamma's value and the centre of its branch of phi (44), by key

W = np.array([1, 1, 2, 3, 3])  # dilation weights of x1..x5 in (1)
RTOL = 1e-12  # relative to the homogeneous size of the values (module docstring)
CASADI_DIR = Path(gen.__file__).resolve().parent / "casadi"

# derandomize: the same examples on every run (CI is reproducible); deadline off since the
# first call of a CasADi Function or a lambdified SymPy matrix is slow
PROP = settings(derandomize=True, deadline=None, max_examples=200,
                suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])

coord = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)
state = st.tuples(coord, coord, coord, coord, coord).map(np.array)
scale = st.sampled_from([1e-2, 1e-1, 1.0, 10.0, 100.0])
alphas = st.sampled_from([0.5, 1.0, 2.0, 0.3, 3.7])
gammas = st.sampled_from(sorted(GAMMA))


def hsize(x: np.ndarray) -> float:
    a = np.abs(x)
    return float(max(a[0], a[1], a[2] ** 0.5, a[3] ** (1 / 3), a[4] ** (1 / 3)))


def dilate(x: np.ndarray, lam: float) -> np.ndarray:
    return x * lam**W


# --------------------------------------------------------------------------- round trips


@PROP
@given(state, scale, alphas, gammas)
def test_to_x_inverts_to_xi(x, lam, a, g):
    """to_x(to_xi(x)) = x away from r = 0 (the transform is singular there, III-C)."""
    x = dilate(x, lam)
    s = hsize(x)
    assume(s > 0)
    xi = crosschain.to_xi(x, a, GAMMA[g])
    assume(xi[0] >= 1e-3 * s)  # r of weight 1: away from the singular set r = 0
    back = crosschain.to_x(xi, a, GAMMA[g])
    # per coordinate against s^w_k: x4, x5 ~ s^3 carry s^3 rounding
    assert np.all(np.abs(back - x) <= RTOL * s**W), (back - x) / s**W


xi_parts = st.tuples(
    st.floats(1e-2, 3.0), st.floats(-3.0, 3.0), st.floats(1e-6, 1 - 1e-6),
    st.floats(-10.0, 10.0), st.floats(-10.0, 10.0))


@PROP
@given(xi_parts, scale, alphas, gammas)
def test_to_xi_inverts_to_x(parts, lam, a, g):
    """to_xi(to_x(xi)) = xi for r > 0 and phi strictly inside gamma's branch."""
    r, d, frac, z1, z2 = parts
    phi = GAMMA_C[g] - math.pi + 2 * math.pi * frac  # (gc - pi, gc + pi), open
    xi = np.array([lam * r, lam * d, phi, lam**3 * z1, lam**3 * z2])
    back = crosschain.to_xi(crosschain.to_x(xi, a, GAMMA[g]), a, GAMMA[g])
    sc = max(xi[0], abs(xi[1]), abs(xi[3]) ** (1 / 3), abs(xi[4]) ** (1 / 3))
    # r, d of weight 1, z of weight 3; phi is an angle recovered from x1 = r C and
    # zeta ~ r^2 S, so its error is the relative error of r: eps * sc / r
    tol = RTOL * np.array([sc, sc, sc / xi[0], sc**3, sc**3])
    assert np.all(np.abs(back - xi) <= tol), (back - xi) / tol


# --------------------------------------------------------------------------- rotation (35)-(39)


def rot2(v: np.ndarray, theta: float) -> np.ndarray:
    """Rot_theta v for a plane vector (independent of the module)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@PROP
@given(state, st.tuples(coord, coord).map(np.array), st.floats(-10.0, 10.0))
def test_rotation_equivariance(x, u, theta):
    """Rot^-1 f(x, u) = f(Rot^-1 x, Rot^-1 u): the pre-rotation commutes with (1)."""
    lhs = crosschain.rotate(crosschain.f(x, u), theta)
    rhs = crosschain.f(crosschain.rotate(x, theta), rot2(u, -theta))
    # f is cubic in (x, u): |f_k| <= c (1 + |x| + |u|)^3, the scale of its rounding
    size = (1.0 + np.max(np.abs(x)) + np.max(np.abs(u))) ** 3
    assert_allclose(lhs, rhs, rtol=0, atol=RTOL * size)


@PROP
@given(state, st.floats(-10.0, 10.0))
def test_rotate_is_the_rotation_of_36_38(x, theta):
    """rotate acts as Rot_theta^-1 on (x1, x2) and on (x4, x5), and keeps x3 (36)-(38)."""
    out = crosschain.rotate(x, theta)
    assert_allclose(out[0:2], rot2(x[0:2], -theta), rtol=0, atol=RTOL * (1 + np.abs(x).max()))
    assert out[2] == x[2]
    assert_allclose(out[3:5], rot2(x[3:5], -theta), rtol=0, atol=RTOL * (1 + np.abs(x).max()))


# --------------------------------------------------------------------------- backends


@pytest.fixture(scope="module")
def sympy_funcs():
    """f of (1) and xi_dot of the derivation, lambdified (about 10 s of SymPy)."""
    out = {"f": sp.lambdify([X, U], list(f_sym), "numpy")}
    for g in GAMMA:
        dyn = derived()[g][2]
        out[f"xi_dot_{g}"] = sp.lambdify([XI, MU, alpha], list(dyn.xi_dot), "numpy")
    return out


@pytest.fixture(scope="module")
def casadi_funcs():
    """The serialised CasADi Functions of generated/casadi."""
    load = casadi.Function.load
    return {"f": load(str(CASADI_DIR / "crosschain_f.casadi")),
            "xi_dot_0": load(str(CASADI_DIR / "crosschain_xi_dot_g0.casadi")),
            "xi_dot_pi": load(str(CASADI_DIR / "crosschain_xi_dot_gpi.casadi"))}


def _dm(v) -> np.ndarray:
    return np.asarray(casadi.DM(v)).ravel()


@PROP
@given(state, st.tuples(coord, coord).map(np.array), scale)
def test_f_numpy_casadi_sympy(sympy_funcs, casadi_funcs, x, u, lam):
    x = dilate(x, lam)
    u = u * lam  # u has the weight of (x1, x2)
    ref = np.array(sympy_funcs["f"](x, u), dtype=float)
    s = max(hsize(x), lam)
    # x_dot_k has weight w_k (time has weight 0 for u of weight 1): compare against s^w_k
    tol = RTOL * (1.0 + s) ** W
    assert np.all(np.abs(crosschain.f(x, u) - ref) <= tol)
    assert np.all(np.abs(_dm(casadi_funcs["f"](x, u)) - ref) <= tol)


@PROP
@given(xi_parts, st.tuples(st.floats(-2, 2), st.floats(-2, 2)).map(np.array), scale, alphas, gammas)
def test_xi_dot_numpy_casadi_sympy(sympy_funcs, casadi_funcs, parts, mu, lam, a, g):
    r, d, frac, z1, z2 = parts
    phi = GAMMA_C[g] - math.pi + 2 * math.pi * frac
    xi = np.array([lam * r, lam * d, phi, lam**3 * z1, lam**3 * z2])
    ref = np.array(sympy_funcs[f"xi_dot_{g}"](xi, mu, a), dtype=float)
    # rows: r_dot, d_dot = O(alpha mu), phi_dot = mu2, z_dot = O((alpha + alpha^2) r^2 mu)
    m = 1.0 + np.abs(mu).max()
    size = m * np.array([1.0, 1.0 + a, 1.0, (a + a * a) * (1.0 + xi[0]) ** 2, (a + a * a) * (1.0 + xi[0]) ** 2])
    tol = RTOL * 10 * size  # z rows sum terms with phi up to 2 pi and constants up to 9 pi / 2
    got_np = crosschain.xi_dot(xi, mu, a, GAMMA[g])
    got_ca = _dm(casadi_funcs[f"xi_dot_{g}"](xi, mu, a))
    assert np.all(np.abs(got_np - ref) <= tol), (got_np - ref) / tol
    assert np.all(np.abs(got_ca - ref) <= tol), (got_ca - ref) / tol


def test_backends_see_different_values(sympy_funcs, casadi_funcs):
    """The comparisons above can fail: the two gammas' xi_dot differ at the same point."""
    xi, mu = np.array([1.0, 0.2, -0.5, 0.0, 0.0]), np.array([1.0, 0.0])
    a = np.array(sympy_funcs["xi_dot_0"](xi, mu, 1.0), dtype=float)
    b = np.array(sympy_funcs["xi_dot_pi"](xi, mu, 1.0), dtype=float)
    assert np.max(np.abs(a - b)) > 1.0  # z1_dot differs by (9 pi / 2) alpha r^2 cos(phi) mu1
