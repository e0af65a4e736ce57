"""Tests for crosschain.tuning: per-state choice of alpha, gamma, theta and the law's plan."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import crosschain
from crosschain.tuning import DEFAULT_REFINE, N_THETA, default_thetas, tune

SEED = 5


@pytest.fixture(scope="module")
def paper_choice():
    return tune(crosschain.PAPER_X0)


def test_tuned_choice_reproduces_its_time_and_beats_the_default(paper_choice):
    c = paper_choice
    tr = crosschain.simulate(crosschain.PAPER_X0, design=c.design)
    assert tr.reached
    assert tr.t_final == c.t_final  # the same computation, so exactly the same number
    default = crosschain.simulate(crosschain.PAPER_X0)
    assert c.t_final <= default.t_final
    assert c.t_default == default.t_final
    # first stage: every (theta, alpha, gamma) with the law's own plan; second: the 8 forced
    # plans (direction, d2_point) for the DEFAULT_REFINE fastest of those
    assert c.n_evaluated == 4 * 2 * (N_THETA + 1) + 8 * DEFAULT_REFINE


def test_tune_is_deterministic(paper_choice):
    assert tune(crosschain.PAPER_X0) == paper_choice


PLANS = list(itertools.product((0, 1, -1), (0, 1, -1)))  # (direction, d2_point), tune's order


def test_tuned_time_is_the_least_over_the_candidates():
    # brute force over a small grid with every plan, independently of tune's loop
    x0 = np.random.default_rng(SEED).uniform(-2.0, 2.0, 5)
    alphas, gammas, thetas = (0.5, 2.0), (0.0, math.pi), (0.0, 1.0, -2.0)
    times = {(p, th, a, g): crosschain.simulate(x0, alpha=a, gamma=g, theta=th, direction=p[0], d2_point=p[1],
                                                dense=False).t_final
             for p, th, a, g in itertools.product(PLANS, thetas, alphas, gammas)}
    c = tune(x0, alphas=alphas, gammas=gammas, thetas=thetas, refine=None)
    assert c.t_final == min(times.values())
    assert times[((c.direction, c.d2_point), c.theta, c.alpha, c.gamma)] == c.t_final
    assert c.n_evaluated == len(times) == c.n_reached
    assert math.isnan(c.t_default)  # alpha = 1 is not a candidate
    # the plan search only adds candidates: never slower than the law's own plan alone
    own = tune(x0, alphas=alphas, gammas=gammas, thetas=thetas, directions=(0,), d2_points=(0,))
    assert own.n_evaluated == len(thetas) * len(alphas) * len(gammas)
    assert c.t_final <= own.t_final
    assert c.t_first_plan == own.t_final == own.t_first_plan


def test_refine_tries_the_other_plans_on_the_fastest_first_stage_candidates():
    x0 = np.random.default_rng(SEED + 2).uniform(-2.0, 2.0, 5)
    alphas, gammas, thetas = (0.5, 1.0, 2.0), (0.0, math.pi), (0.0,)
    first = sorted((crosschain.simulate(x0, alpha=a, gamma=g, theta=0.0, dense=False).t_final, a, g)
                   for a, g in itertools.product(alphas, gammas))
    kept = {(a, g) for _, a, g in first[:2]}
    best = min([first[0][0]] + [crosschain.simulate(x0, alpha=a, gamma=g, theta=0.0, direction=p[0], d2_point=p[1],
                                                    dense=False).t_final
                                for p in PLANS[1:] for a, g in kept])
    c = tune(x0, alphas=alphas, gammas=gammas, thetas=thetas, refine=2)
    assert c.n_evaluated == len(first) + 2 * (len(PLANS) - 1)
    assert c.t_final == best


def test_single_candidate_is_the_default_simulation():
    x0 = np.random.default_rng(SEED + 1).uniform(-2.0, 2.0, 5)
    theta = crosschain.prerotation_angle(x0)
    c = tune(x0, alphas=(1.0,), gammas=(math.pi,), thetas=(theta,), directions=(0,), d2_points=(0,))
    assert c.t_final == crosschain.simulate(x0).t_final == c.t_default
    assert (c.alpha, c.gamma, c.theta, c.direction, c.d2_point, c.n_evaluated) == (1.0, math.pi, theta, 0, 0, 1)


def test_ties_go_to_the_earlier_candidate():
    # theta and theta + 2 pi are the same rotation: reach times agree to rounding (~1e-16
    # relative), which is a tie; the first one listed must win in either order
    th = 1.0
    kw = {"alphas": (1.0,), "gammas": (math.pi,)}
    assert tune(crosschain.PAPER_X0, thetas=(th, th + 2 * math.pi), **kw).theta == th
    assert tune(crosschain.PAPER_X0, thetas=(th + 2 * math.pi, th), **kw).theta == th + 2 * math.pi


def test_default_thetas_start_with_the_prerotation_angle():
    x0 = np.array(crosschain.PAPER_X0)
    th = default_thetas(x0)
    assert th[0] == crosschain.prerotation_angle(x0)
    assert len(th) == N_THETA + 1
    assert all(-math.pi < t <= math.pi for t in th[1:])
    assert len(set(np.round(th[1:], 12))) == N_THETA


def _exact_peak(x0, tr) -> float:
    """max ||u|| of the run in closed form (derive/phases.py), what tune's hybrid candidates use."""
    from crosschain._sim.hybrid import run_phases

    K = crosschain.SwitchedFeedback.for_initial_state(x0, design=tr.design)
    return run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps,
                      direction=K.direction, d2_point=K.d2_point).u_peak


def test_normalized_objective_is_the_least_time_at_unit_input_norm():
    # brute force over a small grid: score = t_final * max ||u|| (exact, of the closed forms)
    x0 = np.random.default_rng(SEED + 3).uniform(-2.0, 2.0, 5)
    alphas, gammas, thetas = (0.5, 1.0, 2.0), (0.0, math.pi), (0.0, 2.0)
    runs = {(th, a, g): crosschain.simulate(x0, alpha=a, gamma=g, theta=th)
            for th, a, g in itertools.product(thetas, alphas, gammas)}
    peaks = {k: _exact_peak(x0, tr) for k, tr in runs.items()}
    for k, tr in runs.items():  # the dense output (dt = 1e-3) samples the peak to O(dt^2) from below
        assert tr.u_peak <= peaks[k] * (1 + 1e-15) and peaks[k] - tr.u_peak <= 1e-5 * peaks[k]
    scores = {k: tr.t_final * peaks[k] for k, tr in runs.items()}
    c = tune(x0, alphas=alphas, gammas=gammas, thetas=thetas, directions=(0,), d2_points=(0,),
             objective="normalized")
    key = (c.theta, c.alpha, c.gamma)
    assert c.score == min(scores.values()) == scores[key]
    assert (c.t_final, c.u_peak, c.objective) == (runs[key].t_final, peaks[key], "normalized")
    # the raw-time tuning over the same grid is never slower, and never better at unit norm
    fast = tune(x0, alphas=alphas, gammas=gammas, thetas=thetas, directions=(0,), d2_points=(0,))
    kf = (fast.theta, fast.alpha, fast.gamma)
    assert fast.t_final <= c.t_final
    assert c.score <= runs[kf].t_final * peaks[kf]
    assert fast.u_peak == peaks[kf] and fast.score == fast.t_final  # the peak is reported whatever the objective


def test_paper_case_tuned_at_equal_authority_is_a_smaller_input_choice(paper_choice):
    # the raw-time tuning of the paper's state wins with a larger loop (larger ||u||); at
    # equal authority the tuned law must beat the default law, and pick smaller inputs
    c = tune(crosschain.PAPER_X0, objective="normalized")
    default = crosschain.simulate(crosschain.PAPER_X0)
    assert c.t_default == default.t_final * _exact_peak(crosschain.PAPER_X0, default)
    assert c.score < c.t_default
    fast = crosschain.simulate(crosschain.PAPER_X0, alpha=paper_choice.alpha, gamma=paper_choice.gamma,
                               theta=paper_choice.theta, direction=paper_choice.direction,
                               d2_point=paper_choice.d2_point)
    assert c.u_peak < fast.u_peak
    tr = crosschain.simulate(crosschain.PAPER_X0, design=c.design)
    assert (tr.alpha, tr.gamma, tr.theta, tr.t_final) == (c.alpha, c.gamma, c.theta, c.t_final)
    assert _exact_peak(crosschain.PAPER_X0, tr) == c.u_peak


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x0": [1.0, 2.0]}, "x0"),
        ({"x0": crosschain.PAPER_X0, "alphas": ()}, "alphas"),
        ({"x0": crosschain.PAPER_X0, "alphas": (1.0, -1.0)}, "alphas"),
        ({"x0": crosschain.PAPER_X0, "gammas": (1.0,)}, "gamma"),
        ({"x0": crosschain.PAPER_X0, "thetas": (math.inf,)}, "thetas"),
        ({"x0": crosschain.PAPER_X0, "method": "euler"}, "method"),
        ({"x0": crosschain.PAPER_X0, "directions": (2,)}, "directions"),
        ({"x0": crosschain.PAPER_X0, "directions": ()}, "directions"),
        ({"x0": crosschain.PAPER_X0, "d2_points": (0.5,)}, "d2_points"),
        ({"x0": crosschain.PAPER_X0, "d2_points": (True,)}, "d2_points"),
        ({"x0": crosschain.PAPER_X0, "refine": 0}, "refine"),
        ({"x0": crosschain.PAPER_X0, "refine": 1.5}, "refine"),
        ({"x0": crosschain.PAPER_X0, "t_max": 0.0}, "t_max"),
        ({"x0": crosschain.PAPER_X0, "objective": "fast"}, "objective"),
        ({"x0": crosschain.PAPER_X0, "objective": None}, "objective"),
    ],
)
def test_bad_input_is_a_value_error_naming_it(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tune(**kwargs)


def test_no_candidate_reaching_is_a_runtime_error():
    with pytest.raises(RuntimeError, match="t_max"):
        tune(crosschain.PAPER_X0, alphas=(1.0,), gammas=(math.pi,), thetas=(0.0,), t_max=0.1)
