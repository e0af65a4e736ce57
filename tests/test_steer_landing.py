"""The exact landings of the body and Monge's system: their end maps, and far pairs planned in one iteration.

The body's end map is written from its motion under held wheel rates (crosschain.systems._exact_maps)
and checked here against the system's own flow; Monge's composes its derived closed-form flow and is
checked against an integration of its fields. The far pairs are the sweep sets' (tools/
steer_regions.py, seed 18) whose error lies beyond the goal's local radius: each is one landed
iteration (a chain of waypoints, each landed on its own, makes such pairs 2.0-3.7x the shortest).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import crosschain
from crosschain._model.rotation import quat_conj, quat_mul
from crosschain.systems import MomentumWheelBody, MongeSystem
from crosschain.systems._exact_maps import body_end_function, body_end_map, body_error_state, monge_end_function
from crosschain.systems._iteration import map_at
from crosschain.systems._landing import land_plan
from crosschain.systems._normal_form import PIECES, plan_of

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # tools/ is not a package
import steer_regions
import steer_sweep

SEED = 20261220
# law / refined: the refinement is IPOPT's 60-piece polish from the law's plan (its basin or a shorter one);
# a local shortest plan of 16 pieces is ~1 % above the 60-piece one in the same basin (docs/performance.md),
# measured 1.004-1.013 on these pairs; the chains of waypoints these pairs took (2.0-3.7x) fail it
LAW_OVER_REFINED = 1.05


def _pair(name: str, k: int):
    spec = steer_regions.SETS[name]
    system = spec.system()
    q0, qt = spec.draw(np.random.default_rng([18, steer_regions.SET_INDEX[name], k]), system)
    return system, q0, qt


@pytest.mark.parametrize("body", [MomentumWheelBody(),
                                  MomentumWheelBody(J1=2.0, J2=1.0, J3=3.0, I1=0.3, I2=0.2, alpha=1.0)])
def test_the_body_end_map_is_the_error_of_its_own_rollout(body):
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        q0 = np.concatenate([rng.normal(size=4), rng.uniform(-3, 3, 2)])
        qt = np.concatenate([rng.normal(size=4), rng.uniform(-3, 3, 2)])
        q0[:4] /= np.linalg.norm(q0[:4])
        qt[:4] /= np.linalg.norm(qt[:4])
        d = rng.normal(scale=3.0, size=2 * PIECES)  # wheel displacements of a few radians a piece, both signs
        h, u = plan_of(d)
        end = body.rollout(q0, np.concatenate([[0.0], np.cumsum(h)]), u)[-1]
        e = quat_mul(quat_conj(qt[:4]), end[:4])
        expected = np.concatenate([e[1:], end[4:] - qt[4:]])
        F = np.asarray(body_end_function(body, PIECES)(body_error_state(q0, qt), d)).ravel()
        # 16 quaternion products of unit factors and sums of O(10) wheel radians: rounding ~1e-14
        np.testing.assert_allclose(F, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("body", [MomentumWheelBody(),
                                  MomentumWheelBody(J1=2.0, J2=1.0, J3=3.0, I1=0.3, I2=0.2, alpha=1.0)])
def test_the_body_end_map_hessian_is_the_automatic_one(body):
    import casadi as ca

    # the structured Hessian of lam . F (the turns' products, as the sphere's) against casadi.hessian
    p, d, lam = ca.SX.sym("p", 6), ca.SX.sym("d", 2 * PIECES), ca.SX.sym("lam", 5)
    F = body_end_function(body, PIECES)(p, d)
    auto = ca.Function("auto", [p, d, lam], [ca.hessian(ca.dot(lam, F), d)[0]])
    rng = np.random.default_rng(SEED + 2)
    for scale in (3.0, 0.3, 1e-7):  # long turns, short ones, and turns in the Taylor branch (|phi|^2 < 1e-12)
        q0 = np.concatenate([rng.normal(size=4), rng.uniform(-3, 3, 2)])
        qt = np.concatenate([rng.normal(size=4), rng.uniform(-3, 3, 2)])
        q0[:4] /= np.linalg.norm(q0[:4])
        qt[:4] /= np.linalg.norm(qt[:4])
        e, dd, ll = body_error_state(q0, qt), rng.normal(scale=scale, size=2 * PIECES), rng.normal(size=5)
        H = body_end_map(body, PIECES).kkt(e, dd, ll)[2]
        expected = np.array(auto(e, dd, ll))
        # the same values to the rounding of ~40 products of unit quaternions (entries 1e-3 to 1e-1)
        np.testing.assert_allclose(H, expected, rtol=0, atol=1e-15)
        assert np.abs(expected).max() > 1e-4  # not a vacuous comparison of zeros


def test_the_monge_end_map_is_the_integral_of_its_fields():
    """The end map composes the derived closed-form flow; the yardstick integrates the generated fields
    (the right-hand side, derived apart from the flow) piece by piece with DOP853 at rtol = atol = 1e-13,
    so agreement to 1e-10 (the sizes here are O(10)) checks the flow's derivation and its composition."""
    from scipy.integrate import solve_ivp

    monge, rng = MongeSystem(), np.random.default_rng(SEED + 1)
    for _ in range(5):
        q0, qt = rng.uniform(-1, 1, 5), rng.uniform(-1, 1, 5)
        d = rng.normal(size=2 * PIECES)
        q = q0.copy()
        for k in range(PIECES):
            u = d[2 * k:2 * k + 2]
            q = solve_ivp(lambda t, y, u=u: monge.rhs(y, u), (0.0, 1.0), q, method="DOP853",
                          rtol=1e-13, atol=1e-13).y[:, -1]
        F = np.asarray(monge_end_function(monge, PIECES)(np.concatenate([q0, qt]), d)).ravel()
        np.testing.assert_allclose(F, q - qt, rtol=0, atol=1e-10)


@pytest.mark.parametrize(("name", "k"), [("body", 0), ("body", 3), ("body", 4), ("body", 7), ("monge", 2)])
def test_a_far_pair_is_one_landed_iteration_near_the_refined_length(name, k):
    system, q0, qt = _pair(name, k)
    res = crosschain.steer(system, q0, qt, tol=1e-8)
    assert res.sizes[0] > map_at(system, qt).local_radius  # beyond the goal's local radius: a far pair
    assert res.reached and res.phases == ["local"]
    assert steer_sweep.replay_distance(name, q0, qt, res.t, res.u) <= 1e-8  # DOP853 on independent fields
    refined = crosschain.steer(system, q0, qt, tol=1e-8, refine=True)
    assert refined.reached and refined.path_length <= res.path_length
    assert res.path_length <= LAW_OVER_REFINED * refined.path_length


def test_the_body_landing_is_shorter_than_its_seed_and_ends_within_tol():
    # the seed is the normal form's plan for pair 0's error (beyond the local radius): the landing changes
    # it into a local shortest plan of the body, verified by the body's own rollout
    from crosschain.systems._iteration import _law_plan, error_state

    system, q0, qt = _pair("body", 0)
    lmap = map_at(system, qt)
    t, v = _law_plan(system, qt, lmap, error_state(system, lmap, q0, qt, 1e-8), 1e-2, 1.0)
    landing = land_plan(system, q0, qt, np.diff(t), v, tol=1e-8)
    assert landing is not None and landing.shortest
    assert system.distance(landing.states[-1], qt) <= 1e-8
    replayed = system.rollout(q0, np.concatenate([[0.0], np.cumsum(landing.holds)]), landing.inputs)[-1]
    assert system.distance(replayed, qt) <= 1e-8
    seed_length = float(np.sum(np.diff(t) * np.hypot(v[:, 0], v[:, 1])))
    assert landing.length < 0.8 * seed_length  # measured 0.61: the landing shortens, not only re-aims


def test_the_second_start_joins_only_the_first_starts_local_minimum(monkeypatch):
    # a second SQP start that comes within JOIN of the first's converged plan stops there; the landed length
    # must then be the one both starts run to the end give (the same minimum, to the SQP's stationarity
    # tolerance 1e-5: measured <= 8e-8 relative in length), on far pairs where the starts join and where they
    # part (body 3 and 7: the second start's minimum is 10-25 % shorter, lost by a join everywhere, JOIN = 10)
    from crosschain.systems import _landing, _sqp
    from crosschain.systems._iteration import _law_plan, error_state

    joined = []
    min_energy = _landing.min_energy

    def spy(*args, **kwargs):
        shot = min_energy(*args, **kwargs)
        joined.append(shot.joined)
        return shot

    monkeypatch.setattr(_landing, "min_energy", spy)
    join = _sqp.JOIN
    for name, k in [("body", 1), ("body", 3), ("body", 7), ("monge", 2), ("monge", 9)]:
        system, q0, qt = _pair(name, k)
        lmap = map_at(system, qt)
        t, v = _law_plan(system, qt, lmap, error_state(system, lmap, q0, qt, 1e-8), 1e-2, 1.0)
        with_join = land_plan(system, q0, qt, np.diff(t), v, tol=1e-8)
        monkeypatch.setattr(_sqp, "JOIN", 0.0)  # no joining: both starts to the end
        both = land_plan(system, q0, qt, np.diff(t), v, tol=1e-8)
        monkeypatch.setattr(_sqp, "JOIN", join)
        assert with_join is not None and both is not None
        assert system.distance(with_join.states[-1], qt) <= 1e-8
        assert abs(with_join.length - both.length) <= 2e-7 * both.length
    assert any(joined)  # the join is exercised
