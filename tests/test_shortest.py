"""Short plans: the shortest plans of (1), their table, the SQP, landing on the sphere and refine=True.

Every plan is checked by what it does: (1)'s exact flow of its constant pieces (and scipy's
integration of (1), an independent model), the sphere's independent replay (tools/sphere_sweep.py:
rotation matrices and Rodrigues' formula), and lengths against the bounds they must respect.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import crosschain
from crosschain._law.feedback import homogeneous_size
from crosschain.systems import RollingSphere
from crosschain.systems._landing import error_state, land_plan, sides, sphere_end_map
from crosschain.systems._normal_form import (
    law_inputs,
    normal_form_inputs,
    plan_of,
    polygon_map,
    shortest_unit_plan,
)
from crosschain.systems._plan_table import (
    REFLECT_SIDE,
    REFLECT_STATE,
    WEIGHTS,
    rotate_sides,
    rotate_state,
    start_of,
    table,
)
from crosschain.systems._refine import refine_plan
from crosschain.systems._sphere import normal_form_state
from crosschain.systems._sqp import min_energy

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # tools/ is not a package
from sphere_sweep import near_state, random_state, replay_errors

SEED = 20261219


def _replay(q0, qt, holds, inputs, rho: float = 1.0) -> float:
    """The larger of (position error / rho, angle) of the plan on the independent model."""
    return max(replay_errors(q0, qt, np.concatenate([[0.0], np.cumsum(holds)]), inputs, rho))


def _near_pair(seed: int, disc: float, pos: float, angle: float):
    """(rng, q0, q_target): a seeded target in a disc and a start near it (tools/sphere_sweep.py's near set)."""
    rng = np.random.default_rng(seed)
    qt = random_state(rng, disc)
    return rng, near_state(rng, qt, pos, angle), qt


def _unit_states(n: int, seed: int) -> np.ndarray:
    g = np.random.default_rng(seed).normal(size=(n, 5))
    return np.array([x / homogeneous_size(x) ** WEIGHTS for x in g])


def _scipy_end(xi, d) -> np.ndarray:
    """(1) integrated by scipy (DOP853) along the pieces, each input d_k held for unit time."""
    x = np.asarray(xi, dtype=float)
    for a, b in np.asarray(d).reshape(-1, 2):
        x = solve_ivp(lambda _t, y, a=a, b=b: crosschain.f(y, [a, b]), (0.0, 1.0), x, method="DOP853",
                      rtol=1e-12, atol=1e-14).y[:, -1]
    return x


def test_polygon_map_is_the_flow_of_1():
    # the end map of the SQP is (1)'s flow: against crosschain.flow_constant_input and against scipy
    rng = np.random.default_rng(SEED)
    P = polygon_map(8)
    for _ in range(3):
        xi, d = rng.normal(size=5), rng.normal(scale=0.4, size=16)
        x = xi.copy()
        for a, b in d.reshape(-1, 2):
            x = crosschain.flow_constant_input(x, [a, b], 1.0)
        end = P.residual(xi, d)
        np.testing.assert_allclose(end, x, rtol=0, atol=1e-13)  # the same polynomial, rounding only
        np.testing.assert_allclose(end, _scipy_end(xi, d), rtol=0, atol=1e-9)  # DOP853 at rtol 1e-12


def test_start_of_is_the_backward_flow():
    rng = np.random.default_rng(SEED + 1)
    for _ in range(5):
        d = rng.normal(scale=0.3, size=32)
        np.testing.assert_allclose(polygon_map(16).residual(start_of(d), d), 0.0, atol=1e-14)


@pytest.mark.parametrize("angle", [0.3, -2.0, math.pi])
def test_rotation_and_reflection_are_symmetries_of_1(angle):
    # the table's plans are reused rotated by (35)-(39) and reflected (x1, -x2, -x3, -x4, x5), u2 -> -u2:
    # both map plans of (1) onto plans of (1)
    rng = np.random.default_rng(SEED + 2)
    P = polygon_map(16)
    xi, d = rng.normal(size=5), rng.normal(scale=0.3, size=32)
    end = P.residual(xi, d)
    np.testing.assert_allclose(P.residual(rotate_state(xi, angle), rotate_sides(d, angle)),
                               rotate_state(end, angle), atol=1e-12)
    reflected = (d.reshape(-1, 2) * REFLECT_SIDE).ravel()
    np.testing.assert_allclose(P.residual(xi * REFLECT_STATE, reflected), end * REFLECT_STATE, atol=1e-12)


def test_sqp_solves_problems_with_known_minima():
    import casadi as ca

    from crosschain.systems._sqp import EndMap

    # min 1/2 |d|^2 s.t. d1 d2 = 1 (p = 1): the minima +-(1, 1), from a start off the hyperbola
    p, d = ca.SX.sym("p"), ca.SX.sym("d", 2)
    shot = min_energy(EndMap(p, d, d[0] * d[1] - p), [1.0], [3.0, 0.2], tol=1e-13)
    assert shot.converged and np.allclose(shot.d, [1.0, 1.0], atol=1e-10)
    # a linear constraint A d = b: the least-norm solution A^T (A A^T)^-1 b, multipliers -(A A^T)^-1 b
    rng = np.random.default_rng(SEED + 3)
    A, b = rng.normal(size=(3, 6)), rng.normal(size=3)
    q, x = ca.SX.sym("q", 3), ca.SX.sym("x", 6)
    shot = min_energy(EndMap(q, x, ca.mtimes(ca.DM(A), x) - q), b, rng.normal(size=6), tol=1e-13)
    np.testing.assert_allclose(shot.d, A.T @ np.linalg.solve(A @ A.T, b), atol=1e-12)
    np.testing.assert_allclose(shot.lam, -np.linalg.solve(A @ A.T, b), atol=1e-12)


def test_the_shortest_plan_from_a_pure_translation_is_the_straight_line():
    # from (a, b, 0, 0, 0) the straight roll to the origin keeps x3 = x4 = x5 = 0 and is the shortest
    # path (length >= |(x1, x2)|)
    xi = np.array([0.6, -0.8, 0.0, 0.0, 0.0])
    h, v = normal_form_inputs(xi, 1e-2)
    assert h.sum() == pytest.approx(1.0, abs=1e-9)
    # the length is stationary at the line (J loses rank there): the directions are fixed only to
    # ~sqrt of the length's tolerance, 1e-5 here
    np.testing.assert_allclose(v, np.tile([-0.6, 0.8], (len(h), 1)), atol=1e-5)


def test_shortest_plans_land_exactly_and_beat_the_law():
    for unit in _unit_states(6, SEED + 4):
        shot = shortest_unit_plan(unit)
        assert shot.converged and np.abs(polygon_map(16).residual(unit, shot.d)).max() <= 1e-12
        h, v = law_inputs(unit, 1e-2)
        law_length = float(np.sum(h * np.hypot(v[:, 0], v[:, 1])))
        # the law's figure-8 loops are longer: a 16-piece shortest plan below it, above |(x1, x2)|
        assert math.hypot(unit[0], unit[1]) < shot.length < law_length


@pytest.mark.slow  # ~10 s: IPOPT's minimum time from several guesses
def test_shortest_plan_is_near_the_minimum_time():
    from crosschain.optimal import min_time_norm

    unit = _unit_states(1, SEED + 5)[0]
    ref = min_time_norm(unit, 1.0)
    shot = shortest_unit_plan(unit)
    # 16 pieces against 60: ~1 % longer; a local optimum of either may be the shorter one
    assert ref.success and 0.95 * ref.T <= shot.length <= 1.03 * ref.T


def test_normal_form_inputs_keep_their_contract():
    # holds > 0, unit-speed inputs that take xi to the origin of (1); homogeneity: the plan from the
    # dilated state is the same inputs at holds times the dilation
    rng = np.random.default_rng(SEED + 6)
    xi = rng.normal(scale=0.3, size=5)
    h, v = normal_form_inputs(xi, 1e-2)
    assert np.all(h > 0) and np.allclose(np.hypot(v[:, 0], v[:, 1]), 1.0)
    x = xi.copy()
    for hk, vk in zip(h, v, strict=True):
        x = crosschain.flow_constant_input(x, vk, hk)
    assert np.all(np.abs(x) <= 1e-12 * homogeneous_size(xi) ** WEIGHTS)
    c = 2.5
    h2, v2 = normal_form_inputs(xi * c**WEIGHTS, 1e-2)
    np.testing.assert_allclose(h2, c * h, rtol=1e-9)
    np.testing.assert_allclose(v2, v, atol=1e-9)


def test_normal_form_inputs_law_objective_is_the_law():
    xi = np.array([0.3, -0.2, 0.05, 0.01, -0.02])
    h, v = normal_form_inputs(xi, 1e-2, objective="law")
    x = xi.copy()
    for hk, vk in zip(h, v, strict=True):
        x = crosschain.flow_constant_input(x, vk, hk)
    # the travel inputs averaged on the grid: the end within O(dt^2) of the origin (relative to the size)
    assert homogeneous_size(x) <= 0.05 * homogeneous_size(xi)
    assert len(h) > 100  # hundreds of pieces, where the shortest plan has 16
    assert h @ np.hypot(v[:, 0], v[:, 1]) > normal_form_inputs(xi, 1e-2)[0].sum()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"xi": [0.0] * 5}, "xi: the origin"),
    ({"xi": [math.nan, 0, 0, 0, 0]}, "xi"),
    ({"xi": [1, 2, 3]}, "xi"),
    ({"dt": 0.0}, "dt"),
    ({"objective": "time"}, "objective"),
    ({"pieces": 2}, "pieces"),
    ({"pieces": 16.0}, "pieces"),
])
def test_normal_form_inputs_bad_input(kwargs, match):
    args = {"xi": [0.2, 0.1, 0.0, 0.0, 0.0], "dt": 1e-2}
    args.update(kwargs)
    xi, dt = args.pop("xi"), args.pop("dt")
    with pytest.raises(ValueError, match=match):
        normal_form_inputs(xi, dt, **args)


def test_table_entries_are_shortest_plans_of_size_one():
    # each stored plan (float32) lands from its recomputed start of size 1 and is a KKT point up to the
    # rounding: the SQP from it converges in a few iterations and changes its length by ~1e-6 at most
    tab = table()
    rng = np.random.default_rng(SEED + 7)
    for e in rng.choice(len(tab.X), size=8, replace=False):
        assert homogeneous_size(tab.X[e]) == pytest.approx(1.0, rel=1e-12)
        np.testing.assert_allclose(polygon_map(16).residual(tab.X[e], tab.D[e]), 0.0, atol=1e-13)
        shot = min_energy(polygon_map(16), tab.X[e], tab.D[e], lam0=tab.L[e], tol=1e-12)
        length = np.sum(np.hypot(tab.D[e, 0::2], tab.D[e, 1::2]))
        assert shot.converged and shot.iterations <= 4 and shot.length == pytest.approx(length, rel=1e-5)


def test_table_is_what_its_builder_writes():
    # the builder's first pass on the first states gives plans no shorter than the table's (the later
    # passes only shorten an entry): the table file is the builder's output, not stale
    import shortest_table

    tab = table()
    for i, unit in enumerate(shortest_table.states(3, 21)):
        row = shortest_table.first_pass((unit, 16))
        first = np.sum(np.hypot(row[:32:2], row[1:32:2]))
        stored = np.sum(np.hypot(tab.D[i, 0::2], tab.D[i, 1::2]))
        np.testing.assert_allclose(tab.X[i], unit, atol=1e-6)  # float32 sides: the start to ~1e-7
        assert stored <= first * (1 + 1e-6)


def test_sphere_end_map_is_the_sphere_flow():
    rng = np.random.default_rng(SEED + 8)
    ball = RollingSphere(radius=0.7)
    q0, qt = random_state(rng, 2.0), random_state(rng, 2.0)
    d = rng.normal(scale=0.4, size=32)
    h, u = plan_of(d, ball.radius)
    q = ball.rollout(q0, np.concatenate([[0.0], np.cumsum(h)]), u)[-1]
    e = error_state(ball, q, qt)
    F = sphere_end_map(16).residual(error_state(ball, q0, qt), d)
    # the map composes the same rotations on e0 = q0 * conj(q_t): the same quaternion, not its negative
    np.testing.assert_allclose(F, np.concatenate([e[:2], e[3:]]), atol=1e-13)


def test_sphere_end_map_hessian_is_the_automatic_one():
    import casadi as ca

    from crosschain.systems._landing import roll

    # the structured Hessian of lam . F (products of the rolls) against casadi.hessian through the chain
    pieces = 6
    e0, d, lam = ca.SX.sym("e0", 6), ca.SX.sym("d", 2 * pieces), ca.SX.sym("lam", 5)
    q = e0
    for k in range(pieces):
        q = roll(q, d[2 * k], d[2 * k + 1])
    F = ca.vertcat(q[0], q[1], q[3], q[4], q[5])
    auto = ca.Function("auto", [e0, d, lam], [ca.hessian(ca.dot(lam, F), d)[0]])
    fast = sphere_end_map(pieces)
    rng = np.random.default_rng(SEED + 12)
    for scale in (3.0, 0.3, 1e-7):  # long rolls, short ones, and turns in the Taylor branch (|d|^2 < 1e-12)
        e = error_state(RollingSphere(), random_state(rng, 2.0), random_state(rng, 2.0))
        dd, ll = rng.normal(scale=scale, size=2 * pieces), rng.normal(size=5)
        H = fast.kkt(e, dd, ll)[2]
        # the same values to the rounding of ~40 products of unit quaternions (entries O(1))
        np.testing.assert_allclose(H, np.array(auto(e, dd, ll)), atol=1e-14)
        assert np.abs(H).max() > 1e-3  # not a vacuous comparison of zeros


def test_sides_split_a_short_plan_exactly():
    rng = np.random.default_rng(SEED + 9)
    ball = RollingSphere()
    q0 = random_state(rng, 2.0)
    h, u = rng.uniform(0.1, 2.0, 4), rng.normal(size=(4, 2))
    d = sides(h, u, 16)
    hs, us = plan_of(d)
    end = ball.rollout(q0, np.concatenate([[0.0], np.cumsum(h)]), u)[-1]
    end_split = ball.rollout(q0, np.concatenate([[0.0], np.cumsum(hs)]), us)[-1]
    assert len(hs) == 16
    np.testing.assert_allclose(end_split, end, atol=1e-13)


def test_landed_near_plans_replay_and_are_short():
    rng = np.random.default_rng(SEED + 10)
    ball = RollingSphere()
    for _ in range(4):
        qt = random_state(rng, 5.0)
        q0 = near_state(rng, qt, 0.1, 0.3)
        h, v = normal_form_inputs(normal_form_state(ball, q0, qt), 1e-2)
        landed = land_plan(ball, q0, qt, h, v, tol=1e-8)
        assert landed is not None
        # the SQP stops at an end error of 1e-3 tol, and Newton's last step overshoots it by far
        assert _replay(q0, qt, landed.holds, landed.inputs) <= 1e-11
        np.testing.assert_allclose(landed.states[-1, :2], qt[:2], atol=1e-11)
        # the sphere's and the nilpotent approximation's shortest plans: equal to first order
        assert abs(landed.length - h.sum()) <= 0.15 * h.sum()


def test_steer_near_is_close_to_the_shortest_path():
    from crosschain.optimal import plan_guess, shortest_path

    rng, q0, qt = _near_pair(SEED + 11, 5.0, 0.1, 0.3)
    ball = RollingSphere()
    res = crosschain.steer(ball, q0, qt)
    best = shortest_path(ball, q0, qt, n=60, guesses=[plan_guess(res, 60), rng.normal(scale=2.0, size=(60, 2))])
    assert res.reached and best.success
    # the landed plan (16 pieces) against IPOPT's best (60): about 1 % longer, never 1.5x
    assert res.rolled_distance <= 1.05 * best.length


def test_refine_is_never_longer_and_replays():
    rng = np.random.default_rng(SEED + 12)
    ball = RollingSphere()
    q0, qt = random_state(rng, 3.0), random_state(rng, 3.0)
    plain = crosschain.steer(ball, q0, qt)
    res = crosschain.steer(ball, q0, qt, refine=True)
    r = res.refinement
    assert r is not None and r.length_before == pytest.approx(plain.rolled_distance, rel=1e-12)
    assert res.rolled_distance <= plain.rolled_distance
    pe, ae = replay_errors(q0, qt, res.t, res.u, 1.0)
    assert res.reached and pe <= 1e-8 and ae <= 1e-8
    if r.accepted:
        assert res.phases[-1] == "refine" and np.all(res.iteration_index == len(res.phases) - 1)
    # a tolerance no replay meets: the polish is refused and the plan kept as it was
    h = np.diff(plain.t)
    kept = refine_plan(ball, plain.q0, plain.q_target, h, plain.u, tol=1e-300)
    assert not kept.accepted and "replay" in kept.status and np.array_equal(kept.holds, h)


def test_steer_without_refine_has_no_refinement():
    res = crosschain.steer(RollingSphere(), [0.05, -0.04, 0.995, 0.0998, 0, 0], [0, 0, 1, 0, 0, 0])
    assert res.refinement is None and "refine" not in res.phases


class ChartSphere:
    """The sphere seen only through the contract's chart methods: the generic landing's path.

    Its chart is the generated one (x/rho, y/rho, Gibbs vector of q conj(q_ref)) with the generated
    fields in it (divided by rho: the inputs are velocities); its rollout and distance the sphere's.
    """

    def __init__(self, ball: RollingSphere) -> None:
        self.ball = ball

    def state(self, q, name="q"):
        return self.ball.state(q, name)

    def rollout(self, q0, t, u):
        return self.ball.rollout(q0, t, u)

    def to_chart(self, q, q_ref):
        from crosschain._generated.numpy_kernels import crosschain_sphere_error_chart

        return crosschain_sphere_error_chart(q, q_ref, self.ball.radius)

    def distance(self, q, q_ref):
        return max(self.ball.errors(q, q_ref))

    def casadi_fields(self):
        import casadi as ca

        from crosschain._backends.casadi import load_function

        s, q_ref = ca.SX.sym("s", 5), ca.SX.sym("q_ref", 6)
        X = load_function("crosschain_sphere_fields")(s)  # rows flattened, inputs u / rho
        return ca.Function("chart_fields", [s, q_ref], [X / self.ball.radius])


def test_the_generic_landing_lands_through_the_chart():
    # a system known only by to_chart, casadi_fields, rollout and distance lands by Gauss-Newton on
    # its rollout (an RK4 model's Jacobian): the sphere through its chart, against its exact landing
    rng = np.random.default_rng(SEED + 13)
    ball = RollingSphere(radius=0.8)
    generic = ChartSphere(ball)
    for _ in range(3):
        qt = random_state(rng, 3.0)
        q0 = near_state(rng, qt, 0.08, 0.25)
        h, v = normal_form_inputs(normal_form_state(ball, q0, qt), 1e-2)
        u = ball.radius * v
        landed = land_plan(generic, q0, qt, h, u, tol=1e-8)
        exact = land_plan(ball, q0, qt, h, u, tol=1e-8)
        assert landed is not None and exact is not None and not landed.shortest
        assert _replay(q0, qt, landed.holds, landed.inputs, ball.radius) <= 1e-8 and landed.iterations <= 6
        # the least change that lands the nilpotent plan, against the sphere's own shortest plan (the SQP
        # shortens it further): both equal the (1)-plan to first order in the error's size (~0.3 here)
        assert exact.length <= landed.length * 1.01
        assert abs(landed.length - ball.radius * h.sum()) <= 0.15 * ball.radius * h.sum()


def test_the_generic_refine_is_never_longer_and_lands():
    # refine through the chart model (IPOPT, then Gauss-Newton on the rollout): verified like the plan
    _, q0, qt = _near_pair(SEED + 14, 3.0, 0.08, 0.25)
    ball = RollingSphere()
    plan = crosschain.steer(ball, q0, qt)
    h = np.diff(plan.t)
    r = refine_plan(ChartSphere(ball), q0, qt, h, plan.u, tol=1e-8, intervals=24)
    assert r.length_after <= r.length_before
    assert _replay(q0, qt, r.holds, r.inputs) <= 1e-8
    # from a 16-piece shortest plan of the sphere, 24 pieces are shorter by the discretisation (~0.5 %)
    assert r.accepted and r.length_after >= 0.98 * r.length_before, r.status
