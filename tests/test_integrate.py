"""The exact constant-input flow of (1) (crosschain.flow_constant_input) and the spectral baseline
(bench/_spectral.py)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from bench._spectral import SpectralArc, integrate_inputs
from crosschain import f as rhs
from crosschain import flow_constant_input

SEED = 20240611


def h_fields(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h1, h2 of eq. (1), written out independently of the module for one state."""
    x1, x2, x3 = x[0], x[1], x[2]
    h1 = np.array([1.0, 0.0, -x2, -x3 - x1 * x2, -(x2**2)])
    h2 = np.array([0.0, 1.0, x1, x1**2, -x3 + x1 * x2])
    return h1, h2


def reference(x0, u_of_t, tau, t_eval=None):
    """DOP853 reference solution (rtol = atol = 1e-13) using the independent h_fields."""

    def f(t, x):
        h1, h2 = h_fields(x)
        u = np.asarray(u_of_t(np.array([t])))[0]
        return h1 * u[0] + h2 * u[1]

    sol = solve_ivp(
        f, (0.0, tau), x0, method="DOP853", rtol=1e-13, atol=1e-13, t_eval=t_eval, dense_output=True
    )
    assert sol.success
    return sol


def constant(u):
    u = np.asarray(u, dtype=float)
    return lambda t: np.tile(u, (len(t), 1))


def smooth_input(r, a, phi0):
    """The project's smooth input family u(t) = (-r sin(phi0+t), 2 a r cos(2 (phi0+t)))."""
    return lambda t: np.column_stack(
        [-r * np.sin(phi0 + t), 2.0 * a * r * np.cos(2.0 * (phi0 + t))]
    )


def scale(y: np.ndarray) -> float:
    return float(np.max(np.abs(y)))


# --------------------------------------------------------------------------- rhs


def test_rhs_matches_h_fields_and_batches():
    rng = np.random.default_rng(SEED)
    x = rng.normal(size=(12, 5))
    u = rng.normal(size=(12, 2))
    out = rhs(x, u)
    assert out.shape == (12, 5)
    for i in range(12):
        h1, h2 = h_fields(x[i])
        # a handful of flops on O(1) numbers: agreement to a few ulps
        assert_allclose(out[i], h1 * u[i, 0] + h2 * u[i, 1], rtol=1e-14, atol=1e-14)
    assert rhs(x[0], u[0]).shape == (5,)


# ------------------------------------------------------------ flow_constant_input


def test_flow_matches_dop853():
    rng = np.random.default_rng(SEED + 1)
    for _ in range(10):
        x0 = rng.normal(size=5)
        u = rng.normal(size=2)
        t = rng.uniform(0.1, 3.0)
        sol = reference(x0, constant(u), t)
        # DOP853 at rtol=atol=1e-13 reaches ~1e-14 relative here; 1e-12 leaves 100x headroom
        # while any wrong coefficient in the closed form gives O(1) errors.
        assert_allclose(
            flow_constant_input(x0, u, t), sol.y[:, -1], rtol=0, atol=1e-12 * scale(sol.y)
        )


def test_flow_derivative_equals_rhs():
    rng = np.random.default_rng(SEED + 2)
    x0 = rng.normal(size=(6, 5))
    u = rng.normal(size=(6, 2))
    t, h = 0.7, 1e-3
    xp, xm = flow_constant_input(x0, u, t + h), flow_constant_input(x0, u, t - h)
    # the exact flow is affine in t, so the central difference has no truncation error; what
    # remains is cancellation ~ eps * |x| / h ~ 1e-13, hence 1e-11 for headroom.
    assert_allclose((xp - xm) / (2 * h), rhs(flow_constant_input(x0, u, t), u), rtol=0, atol=1e-11)


def test_flow_semigroup():
    rng = np.random.default_rng(SEED + 3)
    x0 = rng.normal(size=(8, 5))
    u = rng.normal(size=(8, 2))
    s, t = rng.uniform(-2.0, 2.0, size=2)
    lhs = flow_constant_input(flow_constant_input(x0, u, s), u, t)
    # two closed-form evaluations on O(10) numbers: a few ulps of the magnitude
    assert_allclose(lhs, flow_constant_input(x0, u, s + t), rtol=1e-13, atol=1e-13)
    # t = 0 is the identity, bit for bit
    assert np.array_equal(flow_constant_input(x0, u, 0.0), x0)


def test_flow_shapes():
    rng = np.random.default_rng(SEED + 4)
    ts = np.linspace(0.0, 1.0, 7)
    x0, u = rng.normal(size=5), rng.normal(size=2)
    assert flow_constant_input(x0, u, 0.5).shape == (5,)
    traj = flow_constant_input(x0, u, ts)
    assert traj.shape == (7, 5)
    xb, ub = rng.normal(size=(4, 5)), rng.normal(size=(4, 2))
    assert flow_constant_input(xb, ub, 0.5).shape == (4, 5)
    assert flow_constant_input(xb, ub[0], 0.5).shape == (4, 5)  # one input for the whole batch
    batch = flow_constant_input(xb, ub, ts)
    assert batch.shape == (7, 4, 5)
    # batched entries equal the unbatched computation (same flops, so exact up to 1 ulp)
    assert_allclose(batch[:, 2], flow_constant_input(xb[2], ub[2], ts), rtol=1e-15, atol=0)
    assert_allclose(traj[3], flow_constant_input(x0, u, ts[3]), rtol=1e-15, atol=0)


# -------------------------------------------------------------- integrate_inputs


def test_spectral_constant_input_matches_flow():
    rng = np.random.default_rng(SEED + 5)
    for n in (8, 48):
        x0, u = rng.normal(size=5), rng.normal(size=2)
        tau = rng.uniform(0.5, 4.0)
        arc = integrate_inputs(x0, constant(u), tau, n=n)
        assert isinstance(arc, SpectralArc)
        assert arc.t.shape == (n + 1,) and arc.x.shape == (n + 1, 5) and arc.u.shape == (n + 1, 2)
        assert arc.t[0] == 0.0 and arc.t[-1] == tau and np.all(np.diff(arc.t) > 0)
        exact = flow_constant_input(x0, u, arc.t)
        # integrands are polynomials of degree <= 1 in t here, integrated exactly by the
        # spectral matrix; only rounding remains (~n eps ~ 1e-14), so 1e-13 relative.
        assert_allclose(arc.x, exact, rtol=0, atol=1e-13 * scale(exact))


@pytest.mark.parametrize("tau", [1.0, 2.0 * np.pi])
def test_spectral_smooth_input_matches_dop853(tau):
    rng = np.random.default_rng(SEED + 6)
    for _ in range(3):
        x0 = rng.normal(size=5)
        uf = smooth_input(rng.uniform(0.5, 2.0), rng.uniform(-1.0, 1.0), rng.uniform(0, 2 * np.pi))
        arc = integrate_inputs(x0, uf, tau)
        sol = reference(x0, uf, tau)
        # n=48 is converged to ~1e-14 on these arcs (measured); DOP853 at 1e-13 tolerance and
        # its dense output are good to ~2e-13, so 1e-11 relative to the state size.
        tol = 1e-11 * scale(sol.y)
        assert_allclose(arc.x[-1], sol.y[:, -1], rtol=0, atol=tol)
        assert_allclose(arc.x, sol.sol(arc.t).T, rtol=0, atol=tol)
        assert_allclose(arc.u, uf(arc.t), rtol=0, atol=0)


def test_spectral_interpolant_off_nodes():
    rng = np.random.default_rng(SEED + 7)
    x0, tau = rng.normal(size=5), 2.0 * np.pi
    uf = smooth_input(1.2, 0.6, 0.3)
    arc = integrate_inputs(x0, uf, tau)
    te = np.sort(rng.uniform(0.0, tau, size=40))
    sol = reference(x0, uf, tau, t_eval=te)
    # barycentric interpolation of a converged degree-48 interpolant adds ~1e-14; the
    # tolerance is set by the DOP853 dense output (~2e-13 measured), hence 1e-11.
    assert_allclose(arc(te), sol.y.T, rtol=0, atol=1e-11 * scale(sol.y))
    # scalar times give one state; node times reproduce the stored values exactly
    assert arc(te[5]).shape == (5,)
    assert np.array_equal(arc(arc.t), arc.x)
    assert np.array_equal(arc(0.0), x0) and np.array_equal(arc(tau), arc.x[-1])


def test_spectral_convergence_long_arc():
    rng = np.random.default_rng(SEED + 8)
    x0, tau = rng.normal(size=5), 20.0
    uf = smooth_input(1.0, 0.8, 0.1)
    sol = reference(x0, uf, tau)
    err = {n: scale(integrate_inputs(x0, uf, tau, n=n).x[-1] - sol.y[:, -1]) for n in (16, 48, 96)}
    # spectral convergence: each refinement must gain at least 3 orders of magnitude on this
    # 20 s arc (measured: 1e1, 2e-6, 8e-13 absolute for |x| ~ 24); an algebraic-order method
    # (e.g. trapezoid, error ~ n^-2) would gain only ~1 order per step and fail.
    assert err[48] < 1e-3 * err[16]
    assert err[96] < 1e-3 * err[48]
    assert err[96] < 1e-10 * scale(sol.y)


def test_spectral_degenerate_arc():
    x0 = np.arange(1.0, 6.0)
    arc = integrate_inputs(x0, constant([1.0, -2.0]), 0.0, n=10)
    assert np.array_equal(arc.x, np.tile(x0, (11, 1)))
    assert np.array_equal(arc.t, np.zeros(11))
    assert np.array_equal(arc(0.0), x0)
    assert np.array_equal(arc(np.zeros(3)), np.tile(x0, (3, 1)))


# ------------------------------------------------------------------- bad inputs

GOOD_X0 = np.zeros(5)
GOOD_U = constant([1.0, 0.5])


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: rhs(np.zeros(4), np.zeros(2)), "x"),
        (lambda: rhs(np.zeros(5), np.zeros(3)), "u"),
        (lambda: rhs(np.full(5, np.nan), np.zeros(2)), "x"),
        (lambda: rhs(np.zeros((3, 5)), np.zeros((4, 2))), "batch"),
        (lambda: flow_constant_input(np.zeros(6), np.zeros(2), 1.0), "x"),
        (lambda: flow_constant_input(np.zeros(5), [np.inf, 0.0], 1.0), "u"),
        (lambda: flow_constant_input(np.zeros(5), np.zeros(2), np.nan), "t"),
        (lambda: flow_constant_input(np.zeros(5), np.zeros(2), np.zeros((2, 2))), "t"),
        (lambda: integrate_inputs(np.zeros((2, 5)), GOOD_U, 1.0), "x0"),
        (lambda: integrate_inputs([0, 0, np.nan, 0, 0], GOOD_U, 1.0), "x0"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, -1.0), "tau"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, np.inf), "tau"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, [1.0, 2.0]), "tau"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, 1.0, n=1), "n"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, 1.0, n=8.0), "n"),
        (lambda: integrate_inputs(GOOD_X0, "not callable", 1.0), "u_of_t"),
        (lambda: integrate_inputs(GOOD_X0, lambda t: np.zeros((len(t), 3)), 1.0), "u_of_t"),
        (lambda: integrate_inputs(GOOD_X0, lambda t: np.zeros((2, len(t))), 1.0), "u_of_t"),
        (lambda: integrate_inputs(GOOD_X0, lambda t: np.full((len(t), 2), np.nan), 1.0), "u_of_t"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, 1.0)(1.5), "times"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, 1.0)(-0.1), "times"),
        (lambda: integrate_inputs(GOOD_X0, GOOD_U, 1.0)(np.zeros((2, 2))), "times"),
    ],
)
def test_bad_inputs_raise(call, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call()
