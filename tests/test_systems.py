"""The system contract (crosschain.systems.System), held by every built-in system.

Each check compares two independent paths: the fields against finite differences of the flow,
the generated Hall frame against CasADi's automatic differentiation of the chart fields, the
chart fields against the push-forward of the state fields through to_chart.
"""

from __future__ import annotations

import math

import casadi
import numpy as np
import pytest

from crosschain.systems import MomentumWheelBody, MongeSystem, RollingSphere, System, ThreeLinkSnake, TwoTrailer

SEED = 20260118


def _unit_quaternion(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _far(system: System, rng) -> np.ndarray:
    """A state of the regular region: the singular function bounded away from 0 (stated per system)."""
    while True:
        if isinstance(system, (RollingSphere, MomentumWheelBody)):
            quat = _unit_quaternion(rng)
            return np.concatenate([rng.uniform(-2, 2, 2), quat] if isinstance(system, RollingSphere)
                                  else [quat, rng.uniform(-3, 3, 2)])
        if isinstance(system, ThreeLinkSnake):  # shapes within +-70 deg, |D| >= 0.1
            q = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(-1.2, 1.2, 2)])
        elif isinstance(system, TwoTrailer):  # b1, b2 within +-60 deg, |Sigma| >= 0.02 (d0 = 0.3)
            x1, x2, phi = rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)
            b1, b2 = rng.uniform(-np.pi / 3, np.pi / 3, 2)
            q = np.array([x1, x2, phi, phi - b1, phi - b1 - b2])
        else:  # Monge: the box [-1, 1]^5 with |1 + q| >= 0.2
            q = rng.uniform(-1, 1, 5)
        if abs(system.singular_value(q)) >= 0.02 * (system.params.get("d0", 1.0) ** 2) * (
                5 if isinstance(system, ThreeLinkSnake) else 1) * (10 if isinstance(system, MongeSystem) else 1):
            return q


def sample(system: System, rng, near=None, spread: float = 1.0) -> np.ndarray:
    """A state in the system's regular region (near ``near`` when given: chart coordinates within spread)."""
    if near is None:
        return _far(system, rng)
    scale = np.array([1, 1, 0.3, 0.3, 0.3]) if isinstance(system, RollingSphere) else np.full(5, 0.1)
    return system.from_chart(rng.uniform(-spread, spread, 5) * scale, near)


SYSTEMS = [RollingSphere(), RollingSphere(radius=0.37), ThreeLinkSnake(), ThreeLinkSnake(h0=0.5, h1=1.0, h2=0.8),
           TwoTrailer(), TwoTrailer(d0=0.1, l1=1.0, d1=0.1, l2=1.0), MomentumWheelBody(),
           MomentumWheelBody(J1=2.0, J2=1.0, J3=3.0, I1=0.3, I2=0.2, alpha=1.0), MongeSystem()]
IDS = [repr(s) for s in SYSTEMS]


def ad_hall_frame(system: System, q) -> np.ndarray:
    """The Hall frame at q by CasADi AD of the chart fields at s = 0 ([f, g] = Dg f - Df g)."""
    F = system.casadi_fields()
    s = casadi.SX.sym("s", 5)
    G = F(s, q)
    g1, g2 = G[:, 0], G[:, 1]

    def br(f, g):
        return casadi.jacobian(g, s) @ f - casadi.jacobian(f, s) @ g

    g12 = br(g1, g2)
    H = casadi.horzcat(g1, g2, g12, br(g1, g12), br(g2, g12))
    return np.array(casadi.Function("H", [s], [H])(np.zeros(5)))


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_fields_are_the_derivative_of_the_flow(system):
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        q, u = sample(system, rng), rng.uniform(-1, 1, 2)
        h = 1e-5
        fd = (system.flow(q, u, h) - system.flow(q, u, -h)) / (2 * h)
        # central difference: truncation O(h^2 |q'''|) ~ 1e-10, rounding ~1e-16 / h ~ 1e-11
        np.testing.assert_allclose(fd, system.fields(q) @ u, atol=1e-8)
        np.testing.assert_allclose(system.rhs(q, u), system.fields(q) @ u, atol=1e-14)


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_hall_frame_is_the_brackets_of_the_chart_fields(system):
    rng = np.random.default_rng(SEED + 1)
    for _ in range(4):
        q = sample(system, rng)
        H = system.hall_frame(q)
        # two derivations of the same brackets (SymPy, CasADi AD) in double precision
        np.testing.assert_allclose(H, ad_hall_frame(system, q), rtol=1e-10, atol=1e-10 * np.max(np.abs(H)))


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_chart_fields_are_the_push_forward_of_the_fields(system):
    rng = np.random.default_rng(SEED + 2)
    F = system.casadi_fields()
    for _ in range(4):
        q_ref = sample(system, rng)
        q = sample(system, rng, near=q_ref, spread=0.5)
        s = system.to_chart(q, q_ref)
        np.testing.assert_allclose(system.from_chart(s, q_ref), q, atol=1e-13)
        np.testing.assert_allclose(system.to_chart(q_ref, q_ref), 0.0, atol=1e-15)
        u, h = rng.uniform(-1, 1, 2), 1e-5
        fd = (system.to_chart(system.flow(q, u, h), q_ref) - system.to_chart(system.flow(q, u, -h), q_ref)) / (2 * h)
        np.testing.assert_allclose(fd, np.array(F(s, q_ref)) @ u, atol=1e-8)  # central difference, as above


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_regularity_is_a_normalised_determinant(system):
    rng = np.random.default_rng(SEED + 3)
    qs = np.array([sample(system, rng) for _ in range(6)])
    reg = system.regularity(qs)
    H = system.hall_frame(qs)
    expect = np.abs(np.linalg.det(H)) / (np.linalg.norm(H[:, :, 0], axis=1) * np.linalg.norm(H[:, :, 1], axis=1))**5
    np.testing.assert_allclose(reg, expect, rtol=1e-12)
    assert np.all(reg > 0)
    assert reg.shape == (6,) and isinstance(system.regularity(qs[0]), float)


def test_regularity_ignores_the_inputs_units():
    # a ball of radius 2 rho has fields / 2 (the inputs in other units) and the same regularity
    q = np.array([0.3, -0.2, 0.8, 0.6, 0, 0])
    assert RollingSphere(radius=2.0).regularity(q) == pytest.approx(RollingSphere(radius=1.0).regularity(q), rel=1e-12)


def test_monge_regularity_vanishes_at_q_minus_one():
    m = MongeSystem()
    regs = [m.regularity([0.1, 0.2, 0.3, -1 + e, 0.5]) for e in (0.5, 0.05, 0.0)]
    assert regs[0] > regs[1] > 0 and regs[2] == 0.0  # det H = -(1 + q): exactly 0 there


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_distance_is_zero_at_the_target_only(system):
    rng = np.random.default_rng(SEED + 4)
    q, qt = sample(system, rng), sample(system, rng)
    assert system.distance(qt, qt) <= 1e-15
    assert system.distance(q, qt) > 1e-3


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_rollout_is_the_flow_segment_by_segment(system):
    rng = np.random.default_rng(SEED + 5)
    q0 = sample(system, rng)
    t = np.cumsum(np.concatenate([[0.0], rng.uniform(0.01, 0.3, 4)]))
    u = rng.uniform(-1, 1, (4, 2))
    out = system.rollout(q0, t, u)
    q = q0
    for k in range(4):
        q = system.flow(q, u[k], t[k + 1] - t[k])
        if isinstance(system, RollingSphere):
            # the sphere's rollout multiplies the holds' rotations in a scan (another association of the
            # same products): equal to rounding, 2 products of unit quaternions per level, 2 levels
            np.testing.assert_allclose(out[k + 1], q, rtol=0, atol=1e-15)
        else:
            np.testing.assert_array_equal(out[k + 1], q)  # the same arithmetic: the same bits


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_contract_attributes(system):
    assert isinstance(system.name, str) and system.name
    assert len(system.state_names) == system.n and len(system.input_names) == 2
    assert system.reference and system.singular_set
    assert all(hasattr(system, k) and getattr(system, k) == v for k, v in system.params.items())
    assert system.flow_tolerance >= 0


@pytest.mark.parametrize(("call", "match"), [
    (lambda s: s.fields([0, 0, 1, 0, 0]), "q: expected shape"),
    (lambda s: s.fields([0, 0, 1, 0, 0, math.nan]), "q: contains NaN"),
    (lambda s: s.flow([0, 0, 1, 0, 0, 0], [1, 0, 0], 1.0), "u: expected shape"),
    (lambda s: s.flow([0, 0, 1, 0, 0, 0], [1, 0], math.inf), "h: must be finite"),
    (lambda s: s.state([0, 0, 2, 0, 0, 0], "q0"), "q0: the quaternion"),
    (lambda s: s.rollout([0, 0, 1, 0, 0, 0], [0, 1, 0.5], [[1, 0], [0, 1]]), "t: expected"),
    (lambda s: s.rollout([0, 0, 1, 0, 0, 0], [0, 1], [[1, 0], [0, 1]]), "u: expected"),
    (lambda s: s.to_chart([0, 0, 1, 0, 0, 0], [0, 0, 1, 0, 0]), "q_ref: expected shape"),
    (lambda s: s.from_chart([0, 0, 1, 0], [0, 0, 1, 0, 0, 0]), "s: expected shape"),
])
def test_bad_input_names_the_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call(RollingSphere())


INTEGRATED = [s for s in SYSTEMS if s.flow_tolerance > 0]


@pytest.mark.parametrize("system", INTEGRATED, ids=[repr(s) for s in INTEGRATED])
def test_integrated_flow_meets_its_stated_error(system):
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(SEED + 6)
    worst = 0.0
    for _ in range(6):
        q, u, h = sample(system, rng), rng.uniform(-1, 1, 2), rng.uniform(0.01, 1.0)
        # the reference: another method (DOP853) at its tightest tolerances, error ~1e-14 here
        ref = solve_ivp(lambda t, x, u=u: system.fields(x) @ u, (0, h), q, method="DOP853", rtol=2.3e-14,
                        atol=1e-15).y[:, -1]
        worst = max(worst, float(np.max(np.abs(system.flow(q, u, h) - ref) / (1 + np.abs(ref)))))
    assert worst <= system.flow_tolerance


EXACT = [s for s in SYSTEMS if s.flow_tolerance == 0 and not isinstance(s, RollingSphere)]


@pytest.mark.parametrize("system", EXACT, ids=[repr(s) for s in EXACT])
def test_exact_flow_agrees_with_the_integrator(system):
    from crosschain.systems._integrate import HeldFlow

    rng = np.random.default_rng(SEED + 7)
    integ = HeldFlow(system._casadi_rhs(), system.n)
    for _ in range(5):
        q, u, h = sample(system, rng), rng.uniform(-1, 1, 2), rng.uniform(-2, 2)
        # the closed form and the extrapolation integrator (per-step error bound 1e-13) over |h| <= 2
        np.testing.assert_allclose(system.flow(q, u, h), integ(q, u, h), atol=1e-11)


def test_a_flow_into_the_singular_set_gives_up_within_a_few_dozen_steps():
    from crosschain.systems._integrate import HeldFlow

    # a hold of the unequal snake that runs into D = 0 at t ~ 0.031 (met by a plan of make steer-sweep):
    # theta grows like log |D| and the step creeps on geometrically; without the step floor it took
    # 20,000 steps (2 s) before giving up
    snake = ThreeLinkSnake(h0=0.5, h1=1.0, h2=0.8)
    flow = HeldFlow(snake._casadi_rhs(), snake.n)
    bound, calls = flow._bound(), []  # this thread's buffers of the step: every step triggers them once
    inner = bound.trigger
    bound.trigger = lambda: calls.append(1) or inner()
    q = np.array([-0.7612233882634756, -1.0694752668477572, 1.2485060507574692, 2.59476635977135, -1.6289630763155758])
    with pytest.raises(ValueError, match=r"h: the flow under u = .* does not reach h = 0\.227593"):
        flow(q, np.array([0.6673808203988605, -0.5767077925922781]), 0.22759298692611107)
    assert 0 < len(calls) <= 200  # 82 here: the fields' time scale falls 1e6-fold within ~80 steps
    # and it is the singular set it runs into: D falls from -0.032 to below 2e-3 in magnitude by t = 0.03
    assert abs(snake.singular_value(flow(q, np.array([0.6673808203988605, -0.5767077925922781]), 0.03))) < 2e-3


def test_snake_regularity_vanishes_towards_the_straight_shape():
    snake = ThreeLinkSnake()
    regs = [snake.regularity([0, 0, 0, 0.5 * e, -0.5 * e]) for e in (1.0, 0.1, 0.01)]
    assert regs[0] > regs[1] > regs[2] >= 0  # the five directions become dependent as D -> 0
    assert regs[2] < 1e-3 * regs[0]
    with pytest.raises(ValueError, match="q: the fields are not defined on the singular set D = "):
        snake.fields([0, 0, 0, 0.3, 0.3])  # equal links, an arc: D = 0


def test_trailer_regularity_vanishes_on_sigma_not_at_jackknife():
    tr = TwoTrailer()
    aligned = tr.regularity([0, 0, 0.4, 0.4, 0.4])
    jack = tr.regularity([0, 0, 0, -np.pi / 2, -np.pi / 2])  # b1 = 90 deg, b2 = 0
    assert aligned < 1e-12 and jack > 1e-3


def test_bad_parameters_name_themselves():
    for call, match in [(lambda: ThreeLinkSnake(h1=0.0), "h1"), (lambda: TwoTrailer(d0=-1), "d0"),
                        (lambda: MomentumWheelBody(alpha=0.0), "alpha"), (lambda: MomentumWheelBody(J2="x"), "J2")]:
        with pytest.raises(ValueError, match=match):
            call()
