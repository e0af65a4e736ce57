"""The figure-8 coordinates at runtime: crosschain.to_xi / to_x / jacobian / xi_dot / rotate.

Every check is numerical and independent of the derivation: round trips, numpy.roots on the
printed polynomial (21), finite differences of to_x and of to_xi along trajectories of (1)
integrated here with h1, h2 typed from the paper, and Lemma 3 at the points of D1 and D2 with
values worked by hand from (1) and the closed forms (see the comments of LEMMA3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

import crosschain
from crosschain._generated import numpy_kernels as K

SEED = 20240613
N = 2000  # random points per (gamma, alpha) for the round trips
GAMMAS = [0.0, math.pi]
ALPHAS = [0.5, 1.0, 2.0]
BRANCH_CENTRE = {0.0: 0.0, math.pi: -math.pi}  # phi lies in (c - pi, c + pi], the range of (44)


def h_fields(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h1, h2 of (1) for one state, typed from the paper independently of the package."""
    return (np.array([1.0, 0.0, -x[1], -x[2] - x[0] * x[1], -x[1] ** 2]),
            np.array([0.0, 1.0, x[0], x[0] ** 2, -x[2] + x[0] * x[1]]))


def random_xi(rng: np.random.Generator, n: int, gamma: float, margin: float = 0.0,
              r_range: tuple[float, float] = (1e-4, 3.0)) -> np.ndarray:
    """xi with log-uniform r (small loops included), phi inside gamma's branch (away from its
    ends by margin), d and z uniform in [-3, 3]."""
    c = BRANCH_CENTRE[gamma]
    r = np.exp(rng.uniform(np.log(r_range[0]), np.log(r_range[1]), n))
    ph = rng.uniform(c - math.pi + margin, c + math.pi - margin, n)
    return np.column_stack([r, rng.uniform(-3, 3, n), ph, rng.uniform(-3, 3, (n, 2))])


def size(x: np.ndarray) -> np.ndarray:
    """max(1, |x|_inf) per state: the scale that floating-point errors of the maps follow."""
    return np.maximum(1.0, np.max(np.abs(x), axis=-1))


# ------------------------------------------------------------------------------ round trips
# Tolerance 1e-12 relative to the size of the state: to_x and to_xi evaluate polynomials in
# (r, d, C, S, phi) whose terms are at most ~|x| in size, so their rounding is a few hundred
# ulps of |x| at worst (observed: <= 5e-14). phi is compared as the arc length r * phi: the
# inverse is singular at r = 0 (det dx/dxi ~ r^2), its angular error is ~ eps |x| / r, and
# r * d(phi) is the position error the input rounding really bounds. (r itself is recovered
# from zeta = 3 (x3 + x1 x2) / (4 alpha) ~ r^2, a difference of terms ~ r |d|: its absolute
# error is ~ eps |x|, not eps r, so r is not compared relative to r.)


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("gamma", GAMMAS, ids=["gamma=0", "gamma=pi"])
def test_round_trip_x_to_xi_to_x(gamma, alpha):
    rng = np.random.default_rng(SEED)
    x = rng.uniform(-3, 3, size=(N, 5))
    xi = crosschain.to_xi(x, alpha, gamma)
    c = BRANCH_CENTRE[gamma]
    assert np.all(xi[:, 0] > 0)
    assert np.all((xi[:, 2] > c - math.pi) & (xi[:, 2] <= c + math.pi))
    err = np.max(np.abs(crosschain.to_x(xi, alpha, gamma) - x), axis=1) / size(x)
    assert np.max(err) <= 1e-12


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("gamma", GAMMAS, ids=["gamma=0", "gamma=pi"])
def test_round_trip_xi_to_x_to_xi(gamma, alpha):
    rng = np.random.default_rng(SEED + 1)
    xi = random_xi(rng, N, gamma)
    x = crosschain.to_x(xi, alpha, gamma)
    back = crosschain.to_xi(x, alpha, gamma)
    err = np.abs(back - xi)
    err[:, 2] *= xi[:, 0]  # arc length, see above
    assert np.max(np.max(err, axis=1) / size(x)) <= 1e-12


# ---------------------------------------------------------------------------- cubic (21)


def test_cubic_21_has_exactly_one_positive_root():
    rng = np.random.default_rng(SEED + 2)
    alpha = 1.3
    x = rng.uniform(-3, 3, size=(1500, 5))
    r_kernel = K.crosschain_inverse_r(x, alpha)
    for xv, rk in zip(x, r_kernel, strict=True):
        zeta = 3 * (xv[2] + xv[0] * xv[1]) / (4 * alpha)  # as in Lemma 1
        coeffs = [1.0, 0.0, 3 * xv[0] ** 2, 0.0, -(zeta**2), 0.0, -4 * xv[0] ** 6]  # P(s) of (21)
        roots = np.roots(coeffs)
        scale = np.max(np.abs(roots))
        # numpy.roots (companion eigenvalues) is accurate to ~1e-15 * scale for simple roots
        positive = roots[(np.abs(roots.imag) <= 1e-8 * scale) & (roots.real > 1e-8 * scale)]
        assert positive.size == 1, (xv, roots)
        assert_allclose(positive[0].real, rk, rtol=1e-10)
        # and the kernel's root makes P vanish to rounding of its largest term
        terms = np.array([rk**6, 3 * xv[0] ** 2 * rk**4, zeta**2 * rk**2, 4 * xv[0] ** 6])
        p = rk**6 + 3 * xv[0] ** 2 * rk**4 - zeta**2 * rk**2 - 4 * xv[0] ** 6
        assert abs(p) <= 1e-13 * np.max(terms)


# ------------------------------------------------------------------------------- Jacobian


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("gamma", GAMMAS, ids=["gamma=0", "gamma=pi"])
def test_jacobian_matches_central_differences(gamma, alpha):
    rng = np.random.default_rng(SEED + 3)
    xi = random_xi(rng, 300, gamma, r_range=(0.05, 2.0))
    J = crosschain.jacobian(xi, alpha, gamma)
    assert J.shape == (300, 5, 5)
    h = 1e-3
    fd = np.empty_like(J)
    for j in range(5):
        e = np.zeros(5)
        e[j] = 1.0

        def central(step, e=e):
            return (crosschain.to_x(xi + step * e, alpha, gamma) - crosschain.to_x(xi - step * e, alpha, gamma)) / (
                2 * step)

        fd[:, :, j] = (4 * central(h / 2) - central(h)) / 3  # Richardson: error O(h^4)
    # truncation ~ h^4 |x^(5)| ~ 1e-12 |x|, rounding ~ eps |x| / h ~ 2e-13 |x|: 1e-9 leaves margin
    scale = np.maximum(1.0, np.max(np.abs(J), axis=(1, 2)))
    assert np.max(np.max(np.abs(fd - J), axis=(1, 2)) / scale) <= 1e-9


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("gamma", GAMMAS, ids=["gamma=0", "gamma=pi"])
def test_jacobian_determinant(gamma, alpha):
    rng = np.random.default_rng(SEED + 4)
    xi = random_xi(rng, 500, gamma)
    det = np.linalg.det(crosschain.jacobian(xi, alpha, gamma))
    C = np.cos(xi[:, 2])
    by_hand = 4 * alpha * xi[:, 0] ** 2 * (2 * C**4 - C**2 + 2) / 3
    kernel = K.crosschain_jacobian_det(xi, alpha)
    assert_allclose(kernel, by_hand, rtol=1e-13)  # one closed form against another: rounding only
    assert_allclose(det, kernel, rtol=1e-10)  # LU of a 5x5 with entries up to ~|x|
    # it vanishes only at r = 0: 2C^4 - C^2 + 2 >= 15/8 (minimum at C^2 = 1/4), so det >= 2.5 alpha r^2
    grid = np.linspace(-2 * math.pi, 2 * math.pi, 40001)
    g = 2 * np.cos(grid) ** 4 - np.cos(grid) ** 2 + 2
    assert np.min(g) >= 15 / 8 - 1e-15
    assert abs(np.min(g) - 15 / 8) < 1e-6  # the bound is attained: the analysis is tight
    assert np.all(det >= 2.5 * alpha * xi[:, 0] ** 2 * (1 - 1e-10))
    at_r0 = xi.copy()
    at_r0[:, 0] = 0.0
    assert np.all(K.crosschain_jacobian_det(at_r0, alpha) == 0.0)
    assert np.all(np.linalg.matrix_rank(crosschain.jacobian(at_r0, alpha, gamma)) < 5)


# ------------------------------------------------------------- xi_dot along trajectories of (1)


def _closed_loop_states(x0, mu, alpha, gamma, times):
    """States of (1) with u = mu_to_u(to_xi(x), mu) at the given times (DOP853, rtol 1e-13)."""

    def rhs(_t, x):
        u = crosschain.mu_to_u(crosschain.to_xi(x, alpha, gamma), mu, alpha)
        a, b = h_fields(x)
        return a * u[0] + b * u[1]

    out = {}
    for t in times:
        sol = solve_ivp(rhs, (0.0, t), x0, method="DOP853", rtol=1e-13, atol=1e-13)
        assert sol.success
        out[t] = sol.y[:, -1]
    return out


MU_TABLE = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (0.6, -0.8), (-0.3, 0.5)]


@pytest.mark.parametrize("mu", MU_TABLE, ids=[f"mu={m}" for m in MU_TABLE])
@pytest.mark.parametrize("gamma", GAMMAS, ids=["gamma=0", "gamma=pi"])
def test_xi_dot_matches_finite_difference_of_to_xi(gamma, mu):
    rng = np.random.default_rng(SEED + 5)
    h = 1e-3
    for alpha in (0.5, 1.0, 2.0):
        for xi0 in random_xi(rng, 4, gamma, margin=0.2, r_range=(0.3, 2.0)):
            x0 = crosschain.to_x(xi0, alpha, gamma)
            states = _closed_loop_states(x0, mu, alpha, gamma, (h, 2 * h, -h, -2 * h))
            xi_t = {t: crosschain.to_xi(x, alpha, gamma) for t, x in states.items()}
            fd = (-xi_t[2 * h] + 8 * xi_t[h] - 8 * xi_t[-h] + xi_t[-2 * h]) / (12 * h)  # O(h^4)
            expected = crosschain.xi_dot(xi0, mu, alpha, gamma)
            # integration error ~1e-13 |x| divided by 12 h, plus h^4 truncation: ~1e-11 |x|
            assert_allclose(fd, expected, rtol=0, atol=1e-9 * size(x0))


# -------------------------------------------------------------------------------- Lemma 3
# (r_dot, d_dot, phi_dot, z1_dot, z2_dot) at the points of D1 and D2, as derived (the paper's
# (40)-(41) print z1_dot = 3/2 alpha r^2 mu1 on all of D1 and z2_dot = -16/3 alpha r^2 mu1).
# Worked by hand from (1): on D1 (S = S2 = S3 = S4 = 0, C = +-1), (27) gives u = (mu1, 0) and
# x1 = r C, x2 = d, x3 = r d C, so x4_dot = 0, x5_dot = -d^2 mu1, r_dot = C mu1, d_dot = 0. With
# F1 = x4 - z1 = alpha r^3 (S4/24 + S2/6 + 3/2 (phi - gamma_c)) ((16), or (44) for gamma_c = -pi)
# and F2 = x5 - z2 = alpha^2 r^3 k + alpha r^2 d (S3/3 + 3S) - r d^2 C, k = -C5/60 + C3/4 - 11C/6 +- 8/5
# (+8/5 for gamma = 0, -8/5 for gamma = pi, the corrected companion of (44)):
#   z1_dot = -(dF1/dr) r_dot = -(9/2) (phi - gamma_c) C alpha r^2 mu1,
#   z2_dot = -d^2 mu1 - (3 alpha^2 r^2 k - d^2 C) C mu1 = -3 k C alpha^2 r^2 mu1.
# k = 0 at phi = gamma; at the far end k C = -16/5, so z2_dot = (48/5) alpha^2 r^2 mu1.
# On D2 (C = C3 = 0, S = -S3 = +-1): r_dot = 0, d_dot = u2 = +-(4/3) alpha mu1, x3 = +-(4/3) alpha r^2,
# x5_dot = -x3 u2 = -(16/9) alpha^2 r^2 mu1, dF2/dd = +-(8/3) alpha r^2, so
#   z2_dot = -(16/9 + 32/9) alpha^2 r^2 mu1 = -(16/3) alpha^2 r^2 mu1, and z1_dot = 0 (F1 has no d).

P = math.pi


def _row(r_c, d_c, z1_c, z2_c):
    """Expected xi_dot as a function of (r, d, alpha, mu1, mu2)."""
    return lambda r, d, a, m1, m2: np.array([r_c * m1, d_c * a * m1, m2, z1_c * a * r**2 * m1,
                                             z2_c * a**2 * r**2 * m1])


LEMMA3 = [
    # (case, gamma, phi, expected)
    ("D1 phi=gamma: only r moves", 0.0, 0.0, _row(1, 0, 0, 0)),
    ("D1 far end phi=+pi", 0.0, P, _row(-1, 0, 9 * P / 2, 48 / 5)),
    ("D1 far end phi=-pi", 0.0, -P, _row(-1, 0, -9 * P / 2, 48 / 5)),
    ("D2 phi=+pi/2", 0.0, P / 2, _row(0, 4 / 3, 0, -16 / 3)),
    ("D2 phi=-pi/2", 0.0, -P / 2, _row(0, -4 / 3, 0, -16 / 3)),
    ("D1 phi=gamma=-pi: only r moves", P, -P, _row(-1, 0, 0, 0)),
    ("D1 far end phi=0", P, 0.0, _row(1, 0, -9 * P / 2, 48 / 5)),
    ("D1 far end phi=-2pi", P, -2 * P, _row(1, 0, 9 * P / 2, 48 / 5)),
    ("D2 phi=-pi/2", P, -P / 2, _row(0, -4 / 3, 0, -16 / 3)),
    ("D2 phi=-3pi/2", P, -3 * P / 2, _row(0, 4 / 3, 0, -16 / 3)),
]


@pytest.mark.parametrize(("case", "gamma", "phi", "expected"), LEMMA3,
                         ids=[f"{c} (gamma={'0' if g == 0 else 'pi'})" for c, g, _, _ in LEMMA3])
def test_lemma3_on_d1_and_d2(case, gamma, phi, expected):
    rng = np.random.default_rng(SEED + 6)
    n = 200
    r, d, a = rng.uniform(0.05, 2.5, n), rng.uniform(-2, 2, n), rng.uniform(0.3, 2.5, n)
    mu = rng.uniform(-1, 1, (n, 2))
    xi = np.column_stack([r, d, np.full(n, phi), rng.uniform(-2, 2, (n, 2))])
    got = np.array([crosschain.xi_dot(xi[i], mu[i], a[i], gamma) for i in range(n)])  # alpha varies
    want = np.array([expected(r[i], d[i], a[i], mu[i, 0], mu[i, 1]) for i in range(n)])
    # sin(float(pi)) = 1.2e-16, not 0: terms that vanish on D1/D2 leave ~1e-15 * size
    assert_allclose(got, want, rtol=1e-12, atol=1e-13 * np.max(np.abs(want) + 1))


@pytest.mark.parametrize("gamma", GAMMAS, ids=["gamma=0", "gamma=pi"])
def test_lemma3_mu1_zero_moves_phi_alone(gamma):
    """(42), derived: with mu1 = 0 only phi moves, at every phi (z is invariant along loops)."""
    rng = np.random.default_rng(SEED + 7)
    xi = random_xi(rng, 500, gamma, r_range=(0.05, 2.5))
    mu = np.column_stack([np.zeros(500), rng.uniform(-1, 1, 500)])
    got = crosschain.xi_dot(xi, mu, 1.7, gamma)
    want = np.column_stack([np.zeros(500), np.zeros(500), mu[:, 1], np.zeros(500), np.zeros(500)])
    assert_allclose(got, want, rtol=0, atol=1e-13)


# ---------------------------------------------------------------------- (35)-(39) rotation


def test_rotation_invariance_35_39():
    rng = np.random.default_rng(SEED + 8)
    x = rng.uniform(-3, 3, (1000, 5))
    u = rng.uniform(-2, 2, (1000, 2))
    for th in rng.uniform(-math.pi, math.pi, 20):
        c, s = math.cos(th), math.sin(th)
        # (36)-(38) typed by hand: Rot_theta^-1 on (x1, x2) and (x4, x5), x3 kept
        xb_hand = np.column_stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1], x[:, 2],
                                   c * x[:, 3] + s * x[:, 4], -s * x[:, 3] + c * x[:, 4]])
        xb = crosschain.rotate(x, th)
        assert_allclose(xb, xb_hand, rtol=0, atol=1e-15 * 3 * 4)
        ub = np.column_stack([c * u[:, 0] + s * u[:, 1], -s * u[:, 0] + c * u[:, 1]])  # (39)
        # d/dt x_bar = Rot^-1 f(x, u) must be f(x_bar, u_bar): the rotation block is linear
        lhs = crosschain.rotate(crosschain.f(x, u), th)
        rhs = crosschain.f(xb, ub)
        assert_allclose(lhs, rhs, rtol=0, atol=1e-13 * np.max(np.abs(lhs)))
        assert_allclose(crosschain.rotate(xb, -th), x, rtol=0, atol=1e-14)
    # the pre-rotation angle (34) puts q on the positive x1 axis
    for xv in x[:200]:
        xb = crosschain.rotate(xv, crosschain.prerotation_angle(xv))
        assert_allclose(xb[:2], [math.hypot(xv[0], xv[1]), 0.0], atol=1e-14)


# ------------------------------------------------------------------------------ on D, r = 0


@pytest.mark.parametrize("gamma", GAMMAS, ids=["gamma=0", "gamma=pi"])
def test_to_xi_on_d_returns_r_zero_and_z_equal_x45(gamma):
    rng = np.random.default_rng(SEED + 9)
    x = rng.uniform(-3, 3, (500, 5))
    x[:, 0] = 0.0
    x[:, 2] = 0.0  # x1 = x3 = 0: D of (20) (x4^2 + x5^2 != 0 almost surely)
    xi = crosschain.to_xi(x, 1.0, gamma)
    want = np.column_stack([np.zeros(500), x[:, 1], np.full(500, BRANCH_CENTRE[gamma]), x[:, 3], x[:, 4]])
    assert_allclose(xi, want, rtol=0, atol=0)  # exact: no arithmetic happens at r = 0
    assert_allclose(crosschain.to_x(xi, 1.0, gamma), x, rtol=0, atol=1e-15)
