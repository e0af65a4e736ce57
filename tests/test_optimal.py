"""Tests for crosschain.optimal: minimum-time steering of (1) under box and norm input bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import crosschain
from crosschain import flow_constant_input
from crosschain.optimal import min_time, min_time_norm, switched_bounds

# IPOPT converges to tol = 1e-10 on a problem scaled to O(1); 1e-6 leaves room for the
# scaling of the states and is far below any discretisation effect we check against
T_TOL = 1e-6
# the solver's own feasibility threshold on the exact end point (crosschain.optimal._mintime)
END_TOL = 1e-6


def apply_inputs(x0, u, T):
    """The state after holding each u[k] for T / N, by the exact constant-input flow of (1)."""
    h = T / u.shape[0]
    x = np.asarray(x0, dtype=float)
    for uk in u:
        x = flow_constant_input(x, uk, h)
    return x


@pytest.mark.parametrize(
    ("x0", "u_max", "theta", "t_exact"),
    [
        # x2 must travel 1 with |u2| <= 1: T >= 1, and u = (0, -1) does it without moving x3..x5
        ((0.0, 1.0, 0.0, 0.0, 0.0), (1.0, 1.0), 0.0, 1.0),
        # the same in x1 with |u1| <= 2: T = 1/2
        ((1.0, 0.0, 0.0, 0.0, 0.0), (2.0, 1.0), 0.0, 0.5),
        # pre-rotated by pi/2, x2 = 1 becomes x1_bar = 1: the u1 bound (1) applies, not u2's (0.25)
        ((0.0, 1.0, 0.0, 0.0, 0.0), (1.0, 0.25), 0.5 * math.pi, 1.0),
    ],
)
def test_straight_moves_have_exact_minimum_time(x0, u_max, theta, t_exact):
    res = min_time(x0, *u_max, theta=theta, N=20)
    assert res.success
    assert_allclose(res.T, t_exact, rtol=0, atol=T_TOL)
    assert np.all(np.abs(res.u) <= np.array(u_max) + 1e-12)
    x_bar0 = crosschain.rotate(np.asarray(x0, dtype=float), theta)
    assert_allclose(apply_inputs(x_bar0, res.u, res.T), np.zeros(5), atol=END_TOL)


@pytest.fixture(scope="module")
def paper():
    tr = crosschain.simulate(crosschain.PAPER_X0, dt=1e-3)
    bounds = switched_bounds(tr)
    return tr, bounds, min_time(crosschain.PAPER_X0, *bounds, theta=tr.theta, guesses=[tr])


def test_paper_case_optimum_beats_the_switched_law_within_its_bounds(paper):
    tr, bounds, res = paper
    assert tr.reached and res.success
    # the switched trajectory is feasible for the same bounds, so the optimum is no longer
    assert res.T <= tr.t_final
    # and no shorter than moving x1_bar, x2_bar alone at full speed
    x_bar0 = crosschain.rotate(np.asarray(crosschain.PAPER_X0), tr.theta)
    assert res.T >= max(abs(x_bar0[0]) / bounds[0], abs(x_bar0[1]) / bounds[1])
    assert np.all(np.abs(res.u) <= np.array(bounds) + 1e-12)
    # applying the returned inputs exactly reaches the origin, and the returned states are that path
    assert_allclose(apply_inputs(x_bar0, res.u, res.T), np.zeros(5), atol=END_TOL)
    assert_allclose(res.x[0], x_bar0, atol=1e-12)
    h = res.T / res.u.shape[0]
    xs = [x_bar0]
    for uk in res.u:
        xs.append(flow_constant_input(xs[-1], uk, h))
    assert_allclose(np.array(xs), res.x, atol=1e-6)


def test_paper_case_in_the_original_frame_reaches_the_origin(paper):
    # (1) is rotation invariant: u = Rot_theta u_bar steers the unrotated x0 to the origin as well
    _tr, _bounds, res = paper
    x, u = res.in_original_frame()
    assert_allclose(x[0], crosschain.PAPER_X0, atol=1e-12)
    assert_allclose(apply_inputs(crosschain.PAPER_X0, u, res.T), np.zeros(5), atol=END_TOL)


@pytest.mark.parametrize(
    ("x0", "u_max"),
    [
        # a straight line in (x1, x2) keeps x3 = x4 = x5 = 0 (their rates vanish on it), so the
        # lower bound ||(x1, x2)|| / u_max is attained: T = 1 / 2 here
        ((0.6, 0.8, 0.0, 0.0, 0.0), 2.0),
        ((-0.3, 0.0, 0.0, 0.0, 0.0), 1.0),
    ],
)
def test_norm_bound_straight_moves_have_exact_minimum_time(x0, u_max):
    res = min_time_norm(x0, u_max, N=20)
    assert res.success
    assert_allclose(res.T, math.hypot(x0[0], x0[1]) / u_max, rtol=0, atol=T_TOL)
    assert np.all(np.hypot(res.u[:, 0], res.u[:, 1]) <= u_max + 1e-12)
    assert_allclose(apply_inputs(x0, res.u, res.T), np.zeros(5), atol=END_TOL)


@pytest.fixture(scope="module")
def paper_norm():
    tr = crosschain.simulate(crosschain.PAPER_X0, dt=1e-3)
    return tr, min_time_norm(crosschain.PAPER_X0, 1.0, guesses=[tr])


def test_paper_case_at_unit_norm_beats_the_rescaled_switched_law(paper_norm):
    tr, res = paper_norm
    assert res.success and res.theta == 0.0
    # the switched path run at peak norm 1 takes t_final * u_peak and is feasible: an upper bound
    assert res.T <= tr.t_final * tr.u_peak
    x0 = np.asarray(crosschain.PAPER_X0)
    assert res.T >= math.hypot(x0[0], x0[1])
    assert np.all(np.hypot(res.u[:, 0], res.u[:, 1]) <= 1.0 + 1e-12)
    assert_allclose(apply_inputs(x0, res.u, res.T), np.zeros(5), atol=END_TOL)


def test_norm_bound_is_frame_free_and_scales_time(paper_norm):
    _tr, res = paper_norm
    x0 = np.asarray(crosschain.PAPER_X0)
    # (1) and ||u|| are rotation invariant: the rotated state has the same minimum time
    rotated = min_time_norm(crosschain.rotate(x0, 0.7), 1.0)
    assert_allclose(rotated.T, res.T, rtol=1e-6)
    # driftless: twice the authority, half the time (u -> 2u, t -> t/2 on the same path)
    faster = min_time_norm(x0, 2.0)
    assert_allclose(faster.T, res.T / 2.0, rtol=1e-6)


def test_origin_takes_no_time():
    res = min_time(np.zeros(5), 1.0, 1.0)
    assert res.success and res.T == 0.0
    res = min_time_norm(np.zeros(5), 1.0)
    assert res.success and res.T == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x0": [1.0, 2.0], "u1_max": 1.0, "u2_max": 1.0}, "x0"),
        ({"x0": [1.0, 0, 0, 0, 0], "u1_max": 0.0, "u2_max": 1.0}, "u1_max"),
        ({"x0": [1.0, 0, 0, 0, 0], "u1_max": 1.0, "u2_max": -1.0}, "u2_max"),
        ({"x0": [1.0, 0, 0, 0, 0], "u1_max": 1.0, "u2_max": 1.0, "N": 1}, "N"),
        ({"x0": [1.0, 0, 0, 0, 0], "u1_max": 1.0, "u2_max": 1.0, "theta": math.nan}, "theta"),
        ({"x0": [1.0, 0, 0, 0, 0], "u1_max": 1.0, "u2_max": 1.0, "guesses": [(1.0, [0.0], [0.0])]}, "guesses"),
    ],
)
def test_bad_input_is_a_value_error_naming_it(kwargs, match):
    with pytest.raises(ValueError, match=match):
        min_time(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x0": [1.0, 2.0, 3.0]}, "x0"),
        ({"x0": [1.0, 0, 0, 0, 0], "u_max": 0.0}, "u_max"),
        ({"x0": [1.0, 0, 0, 0, 0], "u_max": math.inf}, "u_max"),
        ({"x0": [1.0, 0, 0, 0, 0], "N": 2.0}, "N"),
    ],
)
def test_norm_bad_input_is_a_value_error_naming_it(kwargs, match):
    with pytest.raises(ValueError, match=match):
        min_time_norm(**kwargs)
