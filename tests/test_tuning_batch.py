"""tune on the closed-form batch engine: the grid is the candidate loop, the fine search reproduces."""

from __future__ import annotations

import math

import numpy as np
import pytest

import crosschain
from crosschain import Design
from crosschain.tuning import DEFAULT_ALPHAS, FINE_ALPHA_RANGE, default_thetas, tune

STATES = np.random.default_rng(20240).uniform(-2, 2, size=(3, 5))
PLANS = [(dr, d2) for dr in (0, 1, -1) for d2 in (0, 1, -1)]


def _score(x0, th, a, g, plan, objective):
    tr = crosschain.simulate(x0, design=Design(alpha=a, gamma=g, theta=th, direction=plan[0], d2_point=plan[1]),
                             dense=False)
    if not tr.reached:
        return math.inf, tr
    return (tr.t_final * _exact_peak(x0, tr) if objective == "normalized" else tr.t_final), tr


def _exact_peak(x0, tr):
    from crosschain._sim.hybrid import run_phases

    K = crosschain.SwitchedFeedback.for_initial_state(x0, design=tr.design)
    return run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps,
                      direction=K.direction, d2_point=K.d2_point).u_peak


@pytest.mark.parametrize("objective", ["time", "normalized"])
def test_grid_is_the_candidate_loop(objective):
    """The batched grid picks what simulating its candidates one by one picks (ties to the earliest)."""
    x0 = STATES[0]
    thetas = default_thetas(x0)[:4]
    c = tune(x0, thetas=thetas, refine=3, objective=objective)
    cells = [(th, a, g) for th in thetas for a in DEFAULT_ALPHAS for g in (0.0, math.pi)]
    first = [_score(x0, *cell, (0, 0), objective)[0] for cell in cells]
    keep = [cells[i] for i in sorted(np.argsort(first, kind="stable")[:3])]
    cands = [(cell, (0, 0)) for cell in cells] + [(cell, p) for p in PLANS[1:] for cell in keep]
    scores = first + [_score(x0, *cell, p, objective)[0] for cell, p in cands[len(cells):]]
    best = min(range(len(scores)), key=lambda i: (scores[i], i))
    (th, a, g), (dr, d2) = cands[best]
    assert (c.theta, c.alpha, float(c.gamma), c.direction, c.d2_point) == (th, a, g, dr, d2)
    assert c.n_evaluated == len(cands) and c.t_first_plan == min(first)
    assert c.score == scores[best]  # the same bits: simulate and the batch run the same closed forms


def test_fine_search_reproduces_and_is_no_worse_than_the_grid():
    for x0 in STATES[:2]:
        f = tune(x0, objective="normalized", search="fine")
        g = tune(x0, objective="normalized")
        tr = crosschain.simulate(x0, design=f.design)
        assert tr.reached and tr.t_final == f.t_final and _exact_peak(x0, tr) == f.u_peak
        # its grid holds tune's first stage (alphas 0.5..4 and the 12 angles are among its own)
        assert f.score <= g.t_first_plan
        assert f.score <= f.t_first_plan <= f.t_default
        assert FINE_ALPHA_RANGE[0] <= f.alpha <= FINE_ALPHA_RANGE[1]
        assert f.n_evaluated == 739


def test_fine_search_refuses_grid_arguments():
    with pytest.raises(ValueError, match="search"):
        tune(STATES[0], search="fine", alphas=(1.0,))
    with pytest.raises(ValueError, match="search"):
        tune(STATES[0], search="fine", method="sampled")
    with pytest.raises(ValueError, match="search"):
        tune(STATES[0], search="coarse")
