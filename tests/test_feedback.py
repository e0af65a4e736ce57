"""The switched law of Section III-D, rebuilt on the derived dynamics: each rule moves its target."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import crosschain
from crosschain import flow_constant_input

GAMMAS = [0.0, math.pi]


def _state(gamma, r, d, psi, z1, z2, alpha=1.0):
    """x on the loop of size r at phi = gamma_c + psi."""
    return crosschain.to_x([r, d, crosschain.Gamma.of(gamma).center + psi, z1, z2], alpha, gamma)


def _xi(x, gamma, alpha=1.0):
    return crosschain.to_xi(x, alpha, gamma)


# (where the state is, expected case) — the paper's Cases 0-4
CASES = [
    ("origin", lambda g: np.zeros(5), 0),
    ("sigma1: r = 0, z = 0, d != 0", lambda g: np.array([0.0, 0.7, 0.0, 0.0, 0.0]), 1),
    ("sigma2: z = 0, phi = gamma", lambda g: _state(g, 0.8, 0.3, 0.0, 0.0, 0.0), 2),
    ("generic point of sigma3", lambda g: _state(g, 0.8, 0.3, 0.4, 0.5, -0.2), 3),
    ("far end of D1, z1 != 0", lambda g: _state(g, 0.8, 0.3, math.pi, 0.5, -0.2), 3),
    ("D2 with z1 = 0, z2 != 0", lambda g: _state(g, 0.8, 0.3, math.pi / 2, 0.0, -0.2), 3),
    ("D: x1 = x3 = 0, x4 != 0", lambda g: np.array([0.0, 0.4, 0.0, 0.3, -0.1]), 4),
]


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize(("where", "make", "case"), CASES, ids=[c[0] for c in CASES])
def test_case_selection(gamma, where, make, case):
    K = crosschain.SwitchedFeedback(alpha=1.0, gamma=gamma)
    assert K.case(make(gamma)) == case


def _apply(K, x, tau):
    """Hold the law's input for tau (exact flow of (1) under constant u)."""
    return flow_constant_input(x, K(x), tau)


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("z1", [0.6, -0.6])
def test_far_end_moves_z1_to_zero(gamma, alpha, z1):
    """At the far end of D1 the law's mu1 shrinks |z1| on the branch b = sgn(x4): z1 = x4 - b k r^3."""
    K = crosschain.SwitchedFeedback(alpha=alpha, gamma=gamma)
    x = _state(gamma, 0.9, 0.2, math.pi, z1, 0.3, alpha)
    out = K.law(x)
    assert int(out.mode[0]) == 3
    b = out.branch[0]
    k = crosschain.to_x([1.0, 0.2, crosschain.Gamma.of(gamma).center + b * math.pi, 0.0, 0.0], alpha, gamma)[3]
    z1_before = x[3] - k * 0.9**3
    assert_allclose(out.z1[0], z1_before, rtol=1e-12)  # the law's z1 is the branch value
    x_after = _apply(K, x, 1e-3)
    r_after = _xi(x_after, gamma, alpha)[0]
    z1_after = x_after[3] - k * r_after**3
    assert abs(z1_after) < abs(z1_before)
    # x4 does not move at the far end (derived: z1_dot = -d/dt(k r^3)); 1e-15 is rounding
    assert_allclose(x_after[3], x[3], atol=1e-15)


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("psi", [math.pi / 2, -math.pi / 2])
@pytest.mark.parametrize("z2", [0.4, -0.4])
def test_d2_moves_z2_to_zero_and_keeps_z1_r(gamma, psi, z2):
    """At D2 with z1 = 0: mu1 = sgn(z2) (derived z2_dot = -(16/3) alpha^2 r^2 mu1); r and z1 stay."""
    K = crosschain.SwitchedFeedback(alpha=1.0, gamma=gamma)
    x = _state(gamma, 0.9, 0.2, psi, 0.0, z2)
    assert int(K.law(x).mode[0]) == 4
    xi0, xi1 = _xi(x, gamma), _xi(_apply(K, x, 1e-3), gamma)
    assert abs(xi1[4]) < abs(xi0[4])
    rate = (xi1[4] - xi0[4]) / 1e-3
    # constant u from (27) at D2: z2 changes at the derived rate to O(tau) (r, phi fixed to first order)
    assert_allclose(abs(rate), 16 / 3 * 0.9**2, rtol=1e-2)
    assert_allclose(xi1[[0, 3]], xi0[[0, 3]], atol=1e-5)  # r, z1: O(tau^2) drift only


# (state at psi = phi - gamma, plan (direction, d2_point), expected mode, expected mu2):
# the plan inputs override the law's own choice of the far end and of the point of D2
PLAN_RULES = [
    ("z1 != 0, psi = 0.4, own plan: the nearer end +pi", 0.4, 0.5, -0.2, (0, 0), 5, 1.0),
    ("z1 != 0, psi = 0.4, direction -1: the far end -pi", 0.4, 0.5, -0.2, (-1, 0), 5, -1.0),
    ("z1 != 0, psi = -0.4, direction +1: the far end +pi", -0.4, 0.5, -0.2, (1, 0), 5, 1.0),
    ("z1 = 0 at psi = -pi/2, own plan: steer z2 here", -math.pi / 2, 0.0, -0.2, (0, 0), 4, 0.0),
    ("z1 = 0 at psi = -pi/2, d2_point +1: travel on", -math.pi / 2, 0.0, -0.2, (0, 1), 5, 1.0),
    ("z1 = 0 at psi = +pi/2, d2_point -1: travel back", math.pi / 2, 0.0, -0.2, (0, -1), 5, -1.0),
    ("z1 = 0 at psi = +pi/2, d2_point +1: steer z2 here", math.pi / 2, 0.0, -0.2, (0, 1), 4, 0.0),
    ("z1 = 0 at psi = 0.3 pi, own plan: on to +pi/2", 0.3 * math.pi, 0.0, -0.2, (0, 0), 5, 1.0),
    ("z1 = 0 at psi = 0.3 pi, d2_point -1: back through gamma", 0.3 * math.pi, 0.0, -0.2, (0, -1), 5, -1.0),
]


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize(("where", "psi", "z1", "z2", "plan", "mode", "mu2"), PLAN_RULES,
                         ids=[p[0] for p in PLAN_RULES])
def test_plan_inputs_choose_the_far_end_and_the_point_of_d2(gamma, where, psi, z1, z2, plan, mode, mu2):
    # r = 1.2 keeps the loop large enough that the law does not enlarge it first (mode 7)
    x = _state(gamma, 1.2, 0.2, psi, z1, z2)
    out = crosschain.SwitchedFeedback(gamma=gamma, direction=plan[0], d2_point=plan[1]).law(x)
    assert (int(out.mode[0]), out.mu[0, 1]) == (mode, mu2)


@pytest.mark.parametrize("gamma", GAMMAS)
def test_case2_shrinks_r_and_keeps_z(gamma):
    K = crosschain.SwitchedFeedback(alpha=1.0, gamma=gamma)
    x = _state(gamma, 0.9, 0.2, 0.0, 0.0, 0.0)
    x1 = _apply(K, x, 0.5)
    xi1 = _xi(x1, gamma)
    assert_allclose(xi1[0], 0.4, rtol=1e-12)  # r_dot = -1 exactly on phi = gamma
    assert_allclose(xi1[3:], 0.0, atol=1e-14)  # z stays zero: the derived z_dot vanishes at gamma


def test_case1_realised_in_original_inputs():
    """At r = 0 (27) cannot move d; the law applies u = (0, -sgn(x2)) (rotated by theta)."""
    for theta in (0.0, 0.7):
        K = crosschain.SwitchedFeedback(theta=theta)
        u = K(crosschain.rotate([0.0, 0.7, 0.0, 0.0, 0.0], -theta))
        assert_allclose(u, [math.sin(theta) * 1.0, -math.cos(theta) * 1.0], atol=1e-15)


def test_printed_d1_rule_cannot_move_z1_at_gamma():
    """Why the printed Lemma 3 fails: at phi = gamma mu1 moves r alone, z1 stays where it is.

    The printed (40) says z1_dot = (3/2) alpha r^2 mu1 on all of D1, so the printed law applies
    mu1 = -sgn(z1) at phi = gamma; the derived dynamics say z1_dot = 0 there.
    """
    gamma = 0.0
    x = _state(gamma, 0.9, 0.2, 0.0, 0.5, 0.0)
    u = crosschain.mu_to_u(_xi(x, gamma), [-1.0, 0.0])  # printed rule: mu1 = -sgn(z1)
    x_after = flow_constant_input(x, u, 0.3)
    xi_after = _xi(x_after, gamma)
    assert_allclose(xi_after[0], 0.6, rtol=1e-12)  # r moved
    assert_allclose(xi_after[3], 0.5, rtol=1e-12)  # z1 did not


def test_batch_equals_single():
    rng = np.random.default_rng(3)
    X = rng.uniform(-2, 2, size=(50, 5))
    K = crosschain.SwitchedFeedback()
    U = K(X)
    assert U.shape == (50, 2)
    # one state takes the generated scalar kernel: the same operations, but NumPy's SIMD pow, arccos and
    # arctan2 differ from the C library's by an ulp, which moves u by a few ulps of its scale (measured <= 6,
    # tests/test_scalar_kernels.py); the discrete decisions are identical
    eps = np.finfo(float).eps
    for i in range(0, 50, 7):
        assert_allclose(K(X[i]), U[i], rtol=0, atol=16 * eps * np.abs(U).max())
        assert K.case(X[i]) == K.case(X)[i]


def test_inputs_are_bounded():
    """mu in {0, +-1}; |u| is then bounded by the loop size via (27)."""
    rng = np.random.default_rng(4)
    X = rng.uniform(-2, 2, size=(400, 5))
    out = crosschain.SwitchedFeedback().law(X)
    assert set(np.unique(out.mu)) <= {-1.0, 0.0, 1.0}
    assert np.all(np.sum(np.abs(out.mu), axis=1) <= 1)  # never both mu1 and mu2
