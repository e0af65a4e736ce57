"""One steering method for every (2, 3, 5) system: the numeric map onto (1), plan_next, steer, the sweeps' engine.

The map onto (1) at a target is evaluated from the fields' 2-jets (crosschain.systems._local_map); it
is checked against the two derivations that exist independently of it: the sphere's generated map
(derive/sphere.py) and the symbolic pipeline (derive/nilpotent.py) on the Monge system. Plans are
replayed by tools/steer_sweep.py's DOP853 on fields written there from their published form.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import crosschain
from crosschain._core.validate import homogeneous_size
from crosschain._generated.numpy_kernels import crosschain_sphere_to_x, crosschain_vector_fields
from crosschain.systems import MomentumWheelBody, MongeSystem, RollingSphere, ThreeLinkSnake, TwoTrailer
from crosschain.systems._iteration import _law_plan, error_state, map_at
from crosschain.systems._landing import land_chart, sides
from crosschain.systems._local_map import field_jets, hall_frame_from_jets, local_map
from crosschain.systems._normal_form import PIECES

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # tools/ is not a package
import steer_regions
import steer_sweep

SEED = 20261218
WEIGHTS = np.array([1, 1, 2, 3, 3])
SNAKE_TARGET = np.array([0.2, -0.1, 0.3, 1.0, -1.0])  # a zig-zag shape: D = -1.7, regular
TRAILER_TARGET = np.array([0.1, 0.2, 1.0, 0.0, 1.0])  # b1 = 1, b2 = -1 rad: off Sigma


def _local_pair(system, qt, size, rng):
    """q0 at homogeneous size ``size`` x the local radius from qt, in qt's map onto (1)."""
    lmap = local_map(system, qt)
    xi = rng.uniform(-1, 1, 5)
    xi = xi / homogeneous_size(xi) ** WEIGHTS * (size * lmap.local_radius) ** WEIGHTS
    return system.from_chart(lmap.from_xi(xi), qt)


@pytest.mark.parametrize("rho", [1.0, 0.37])
def test_numeric_map_is_the_derived_sphere_map(rho):
    # the sphere's map at the identity, derived symbolically, is psi(s) with inputs u / rho; in the
    # system's own inputs it is dilated by rho: (rho x1, rho x2, rho^2 x3, rho^3 x4, rho^3 x5)
    rng = np.random.default_rng(SEED)
    ball = RollingSphere(radius=rho)
    for _ in range(3):
        q = rng.normal(size=4)
        qt = np.concatenate([rng.uniform(-2, 2, 2), q / np.linalg.norm(q)])
        s = rng.uniform(-0.5, 0.5, (6, 5))
        # polynomials of degree 3 with O(10) coefficients and a frame solved numerically: rounding ~1e-14
        np.testing.assert_allclose(local_map(ball, qt).to_xi(s), crosschain_sphere_to_x(s) * rho**WEIGHTS,
                                   atol=1e-12)


def test_numeric_map_is_the_symbolic_pipeline_on_the_monge_system():
    sp = pytest.importorskip("sympy")
    from derive import nilpotent
    from derive.model import X, h1, h2

    s = sp.symbols("s1:6", real=True)
    q = s[3]
    fields = (sp.Matrix([1, s[2], q, 0, q**2 / 2 + q**3 / 6]), sp.Matrix([0, 0, 0, 1, 0]))
    point = (sp.Rational(1, 5), sp.Rational(-1, 3), sp.Rational(1, 2), sp.Rational(3, 10), sp.Rational(-1, 4))
    nil = nilpotent.nilpotent_pipeline(fields, s, point, (h1, h2), X)
    symbolic = sp.lambdify(s, nil.xi_of_x, "numpy")
    qt = np.array([float(v) for v in point])
    lmap = local_map(MongeSystem(), qt)
    rng = np.random.default_rng(SEED + 1)
    for d in rng.uniform(-0.3, 0.3, (5, 5)):
        # exact rational derivation against floating-point jets: rounding of O(1) coefficients
        np.testing.assert_allclose(lmap.to_xi(d), np.array(symbolic(*(qt + d)), dtype=float).ravel(), atol=1e-12)


@pytest.mark.parametrize(("system", "qt"), [(ThreeLinkSnake(), SNAKE_TARGET), (TwoTrailer(), TRAILER_TARGET),
                                            (MongeSystem(), np.array([0.0, 0.1, -0.2, 0.4, 0.3]))])
def test_from_xi_inverts_to_xi(system, qt):
    lmap = local_map(system, qt)
    s = np.random.default_rng(SEED + 2).uniform(-0.05, 0.05, (20, 5))
    # the triangular inverse is exact; rounding grows with the map's coefficients (1 / regularity)
    np.testing.assert_allclose(lmap.from_xi(lmap.to_xi(s)), s, atol=1e-9)


@pytest.mark.parametrize(("system", "qt"), [(ThreeLinkSnake(), SNAKE_TARGET), (TwoTrailer(), TRAILER_TARGET),
                                            (MomentumWheelBody(), np.array([0.8, 0.36, 0.48, 0.0, 0.3, -0.2]))])
def test_in_the_map_the_system_is_the_normal_form_plus_higher_order(system, qt):
    # in xi the fields are h_i of (1) plus terms of weighted order >= w_j in component j: along a
    # dilation eps^w xi the difference in component j, divided by eps^(w_j - 1) (h's own order),
    # falls like eps (halving eps halves it, within 30 %: the next order's share), or is zero up to the
    # central difference's rounding (~1e-9 here: the snake's joint angles are its weight-1 coordinates)
    qt = system.state(qt)
    lmap = local_map(system, qt)
    F = system.casadi_fields()
    xi0 = np.random.default_rng(SEED + 3).uniform(-1, 1, 5)
    xi0 = xi0 / homogeneous_size(xi0) ** WEIGHTS
    rel = []
    for eps in (0.02 * lmap.local_radius, 0.01 * lmap.local_radius):
        xi = xi0 * eps**WEIGHTS
        s = lmap.from_xi(xi)
        step = 1e-6 * eps
        J = np.column_stack([(lmap.to_xi(s + step * e) - lmap.to_xi(s - step * e)) / (2 * step) for e in np.eye(5)])
        G = J @ np.array(F(s, qt)).reshape(5, 2)
        diff = G - crosschain_vector_fields(xi)
        rel.append(np.max(np.abs(diff), axis=1) / eps ** (WEIGHTS - 1))
    exact = rel[1] < 1e-7
    assert np.all((rel[1] < 0.65 * rel[0]) | exact), rel
    assert not exact[2:].any()  # the weight-2 and -3 components do carry higher-order terms


@pytest.mark.parametrize(("system", "q"), [(ThreeLinkSnake(h0=0.5, h1=1.0, h2=0.8), SNAKE_TARGET),
                                           (TwoTrailer(d0=0.1, l1=1.0, d1=0.1, l2=1.0), TRAILER_TARGET),
                                           (MongeSystem(), np.array([0.3, 0.1, -0.2, 0.6, 0.0])),
                                           (MomentumWheelBody(J1=2.0, J2=1.0, J3=3.0, I1=0.3, I2=0.2, alpha=1.0),
                                            np.array([0.6, 0.0, 0.8, 0.0, 1.0, -2.0]))])
def test_hall_frame_from_the_jets_is_the_generated_one(system, q):
    # two routes: the generated brackets (models' derivation) and the 2-jet formulas of the steering
    ours = hall_frame_from_jets(*field_jets(system, system.state(q)))
    np.testing.assert_allclose(ours, system.hall_frame(q), rtol=1e-9, atol=1e-10 * np.abs(ours).max())


def _replayed(set_model, params, q0, goal, res):
    model = steer_regions.REPLAY[set_model]
    end = steer_sweep._dop853(model.rhs_of(params), q0, res.t, res.u)
    return model.distance(end, goal, params)


@pytest.mark.parametrize(("system", "model", "qt"), [
    (ThreeLinkSnake(), "snake", SNAKE_TARGET),
    (ThreeLinkSnake(h0=0.5, h1=1.0, h2=0.8), "snake", SNAKE_TARGET),
    (TwoTrailer(), "trailer", TRAILER_TARGET),
    (MongeSystem(), "monge", np.array([0.2, -0.3, 0.1, 0.5, -0.4])),
    (MomentumWheelBody(), "body", np.array([0.8, 0.36, 0.48, 0.0, 0.3, -0.2]))])
def test_every_machine_is_steered_to_tol_and_the_replay_agrees(system, model, qt):
    rng = np.random.default_rng(SEED + 4)
    q0 = _local_pair(system, qt, 0.2 if model == "body" else 0.4, rng)  # the body's radius is 14 wheel radians
    res = crosschain.steer(system, q0, qt, tol=1e-8)
    assert res.reached and res.distances[-1] <= 1e-8
    assert res.distances[0] > 1e-4  # the state did move
    # a landed iteration ends within tol (the normal form's plan re-aimed on the system): one may suffice
    assert res.iterations >= 1 and set(res.phases) <= {"local", "waypoint"}
    # DOP853 (rtol 1e-12) on independently written fields: the end within tol of the goal
    assert _replayed(model, system.params, q0, qt, res) <= 1e-8
    assert res.t.shape == (len(res.u) + 1,) and np.all(np.diff(res.t) > 0) and res.q.shape == (len(res.t), len(qt))


def test_far_pairs_go_through_waypoints_and_contract_near_the_goal():
    system = MongeSystem()
    # near q = -0.4 (the singular set is q = -1), mostly a weight-3 error: one plan to the goal loops into
    # the singular set (a nearer pair, (0.5, -0.4, 0.3, 0.5, -0.4) -> (-0.2, 0.3, -0.2, 0.1, 0.3), lands in one)
    q0, qt = np.array([-0.4, 0.07, 0.0, -0.37, 0.7]), np.array([-0.77, 0.95, 0.53, -0.46, -0.3])
    res = crosschain.steer(system, q0, qt)
    assert res.reached and "waypoint" in res.phases and res.phases[-1] == "local"
    local = [s for s in res.segments if s.kind == "local"]
    assert all(s.size_after < s.size_before for s in local)
    assert _replayed("monge", {}, q0, qt, res) <= 1e-8


def test_the_sphere_is_steered_without_its_rolls_too():
    ball = RollingSphere()
    q0, qt = np.array([2.0, -1.5, 0.5, 0.5, 0.5, 0.5]), np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    res = crosschain.steer(ball, q0, qt, strategy="waypoints")
    # the generic method alone: a landed local iteration, or waypoints where it does not land
    assert res.reached and "global" not in res.phases and set(res.phases) <= {"local", "waypoint"}
    auto = crosschain.steer(ball, q0, qt)
    assert auto.reached  # the Euler rolls, or local iterations: both honest


def test_steer_is_a_loop_over_plan_next():
    system = ThreeLinkSnake()
    q0 = _local_pair(system, SNAKE_TARGET, 0.6, np.random.default_rng(SEED + 5))
    res = crosschain.steer(system, q0, SNAKE_TARGET)
    q, reach = q0, None
    for seg in res.segments:
        again = crosschain.plan_next(system, q, SNAKE_TARGET, reach=reach)
        assert again.kind == seg.kind
        np.testing.assert_array_equal(again.u, seg.u)  # same bits: plan_next is a function of its arguments
        np.testing.assert_array_equal(again.predicted, seg.predicted)
        q, reach = seg.predicted, seg.reach
    done = crosschain.plan_next(system, res.q[-1], SNAKE_TARGET)
    assert done.kind == "done" and done.u.shape == (0, 2) and done.t.tolist() == [0.0]


@pytest.mark.parametrize(("system", "q_target", "named"), [
    (TwoTrailer(), [0.0, 0.0, 0.3, 0.3, 0.3], "Sigma"),
    (ThreeLinkSnake(), [0.0, 0.0, 0.0, 0.4, 0.4], "D = h0 sin q2"),
    (MongeSystem(), [0.0, 0.0, 0.0, -1.0, 0.0], "q = -1")])
def test_a_target_on_the_singular_set_is_refused_naming_it(system, q_target, named):
    q0 = system.from_chart(np.full(5, 0.01), np.array(q_target, dtype=float))
    with pytest.raises(ValueError, match="q_target: on the singular set") as err:
        crosschain.steer(system, q0, q_target)
    assert named in str(err.value)
    with pytest.raises(ValueError, match=named):
        crosschain.plan_next(system, q0, q_target)


def test_near_singular_stops_at_the_nearest_regular_point_and_says_so():
    system = MongeSystem()
    on_set = np.array([0.0, 0.0, 0.0, -1.0, 0.0])  # F''(q) = 1 + q = 0
    q0 = np.array([0.02, -0.02, 0.01, -0.6, 0.01])
    res = crosschain.steer(system, q0, on_set, near_singular=0.5)
    assert res.reached and system.distance(res.q[-1], res.goal) <= 1e-8
    assert system.regularity(res.goal) > 0 and 0 < system.distance(res.goal, on_set) <= 0.5
    assert "singular set" in res.note and "nearest regular point" in res.note
    assert _replayed("monge", {}, q0, res.goal, res) <= 1e-8
    with pytest.raises(ValueError, match="near_singular: no regular point"):
        crosschain.steer(system, q0, on_set, near_singular=1e-12)


def test_a_state_on_the_singular_set_escapes_into_the_regular_set():
    # an aligned trailer (on Sigma): no local map exists there; a straight hold leaves the set
    system = TwoTrailer()
    aligned = np.array([0.01, -0.01, 0.3, 0.3, 0.3])
    seg = crosschain.plan_next(system, aligned, TRAILER_TARGET)
    assert seg.kind in ("global", "waypoint", "local") and len(seg.u) >= 1
    assert system.regularity(seg.predicted) > 0


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"strategy": "fast"}, "strategy"), ({"near_singular": -1.0}, "near_singular"), ({"dt": 1.0}, "dt"),
    ({"tol": 1.0}, "tol"), ({"min_regularity": 0.0}, "min_regularity"), ({"strategy": "system"}, "strategy")])
def test_bad_options_name_themselves(kwargs, match):
    with pytest.raises(ValueError, match=match):
        crosschain.steer(MongeSystem(), np.zeros(5), np.full(5, 0.1), **kwargs)


def test_plan_next_bad_input():
    with pytest.raises(ValueError, match="system"):
        crosschain.plan_next(object(), np.zeros(5), np.zeros(5))
    with pytest.raises(ValueError, match="q:"):
        crosschain.plan_next(MongeSystem(), [0, 0, math.nan, 0, 0], np.zeros(5))
    with pytest.raises(ValueError, match="reach"):
        crosschain.plan_next(MongeSystem(), np.zeros(5), np.full(5, 0.1), reach=0.0)


def _rows(chunk, jobs=1, scheduler=None):
    cfg = steer_sweep.SweepConfig("sphere", 2, 7, 1e-8, 1e-2, chunk)  # two pairs: one Euler-roll phase each
    rows = steer_sweep.run_set(cfg, jobs=jobs, scheduler=scheduler)[1]
    return [{k: v for k, v in r.items() if k != "wall"} for r in rows]  # all but the wall time


def test_the_sweep_engine_gives_the_same_rows_however_chunked():
    one = _rows(2)
    assert _rows(1) == one and len(one) == 2
    assert all(r["reached"] for r in one)


def test_the_sweep_on_a_dask_cluster_gives_the_same_rows():
    # the workers are other processes: the tool's modules travel by value (tools/ is not installed)
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        assert _rows(1, scheduler=client) == _rows(2)


@pytest.mark.parametrize("name", list(steer_regions.SETS))
def test_the_replay_models_are_the_published_fields_of_the_systems(name):
    # tools/steer_regions.py writes each machine's fields again from the published form; they must be
    # the system's (an independent model that differs would make every replay fail, or pass wrongly)
    spec = steer_regions.SETS[name]
    system = spec.system()
    rng = np.random.default_rng([SEED, steer_regions.SET_INDEX[name]])
    q0, qt = spec.draw(rng, system)
    rhs = steer_regions.REPLAY[spec.model].rhs_of(spec.params)
    for q in (q0, qt):
        u = rng.uniform(-1, 1, 2)
        # the same formulas in another order of operations: rounding of O(1 / |D|) terms
        np.testing.assert_allclose(rhs(q, u.tolist()), system.rhs(q, u), rtol=1e-12, atol=1e-12)


def test_the_sweep_tool_writes_its_report_and_its_table(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("before\n<!-- steer-sweep: begin -->\nold\n<!-- steer-sweep: end -->\nafter\n")
    out = tmp_path / "sweep.json"
    assert steer_sweep.main(["--sets", "sphere", "--n", "2", "--out", str(out), "--doc", str(page)]) == 0
    report = json.loads(out.read_text())
    summary = report["sets"]["sphere"]["summary"]
    assert summary["reached"] == summary["n"] == 2 and summary["replay_max"] <= 1e-8
    text = page.read_text()
    assert "| sphere |" in text and "old" not in text and text.startswith("before") and text.endswith("after\n")


def test_equal_systems_share_their_casadi_models_and_other_parameters_do_not():
    from crosschain.systems._landing import chart_jacobian
    from crosschain.systems._local_map import jets_function

    a, b, c = ThreeLinkSnake(h0=0.5), ThreeLinkSnake(h0=0.5), ThreeLinkSnake(h0=0.6)
    assert chart_jacobian(a, 16) is chart_jacobian(b, 16) and jets_function(a) is jets_function(b)
    assert chart_jacobian(c, 16) is not chart_jacobian(a, 16) and jets_function(c) is not jets_function(a)
    q = np.array([0.1, -0.2, 0.3, 1.0, -1.0])
    # the fields at q differ with h0, and so must the shared models' outputs
    assert not np.allclose(np.array(jets_function(a)(np.zeros(5), q)[0]), np.array(jets_function(c)(np.zeros(5), q)[0]))


def test_beyond_the_local_radius_one_landed_iteration_reaches_the_goal():
    system = ThreeLinkSnake(h0=0.5, h1=0.5, h2=0.5)
    qt = np.array([0.3, -0.2, 0.4, 1.0, -1.0])  # the zig-zag shape of the sweep's region (|D| >= 0.63)
    q0 = qt + np.array([0.01, -0.008, 0.009, -0.01, 0.007])
    res = crosschain.steer(system, q0, qt, tol=1e-8)
    assert res.sizes[0] > map_at(system, qt).local_radius  # a start the waypoints would have taken
    assert res.phases == ["local"] and res.reached
    assert _replayed("snake", system.params, q0, qt, res) <= 1e-8  # DOP853 on independently written fields


def test_a_landing_whose_model_blows_up_is_refused_instead_of_raising():
    # pair 142 of the body's sweep set (seed 18): the generic landing (the RK4 model in the chart) of the law's
    # plan beyond the local radius meets a model Jacobian that overflows (J J^T = inf); it must be refused
    # without a warning, and the body's exact landing (its own motion, no chart model) reaches the goal
    system = MomentumWheelBody()
    q0 = np.array([0.024610364839972542, 0.9686071813645425, 0.10616378405635549, 0.22343614100300616,
                   -0.31397774346644036, -2.4827470913175085])
    qt = np.array([-0.48487077598547085, -0.07623957582345058, -0.16535548772887332, -0.8554211947055403,
                   1.2601768470171386, 1.456357787337427])
    lmap = map_at(system, qt)
    seed = _law_plan(system, qt, lmap, error_state(system, lmap, q0, qt, 1e-8), 1e-2, 1.0)
    with np.errstate(all="raise"):  # no overflow warning leaks out of the landing
        assert land_chart(system, q0, qt, sides(np.diff(seed[0]), seed[1], PIECES), 1e-8) is None
        res = crosschain.steer(system, q0, qt, tol=1e-8)
    assert res.reached
    assert _replayed("body", system.params, q0, qt, res) <= 1e-8
