"""The unit-input law u = K(x) / ||K(x)|| (Design(unit_input=True)).

The same switching sets, modes and path as the paper's law, run at ||u|| = 1: (1) is driftless,
so it is the paper's closed loop on another clock, dt_unit = ||K(x)|| dt_law. The judges here:
scipy's solve_ivp through the law's events (crosschain.solve_switched: an adaptive integrator in
x, not the closed forms) reaches the origin at the time the closed forms predict, every phase's
input recovered from the integrated field has norm 1, and a plain zero-order-hold replay of the
closed-form input sequence reaches the origin with an error that shrinks with dt.
"""

from __future__ import annotations

import json
import math
import shlex
import warnings

import numpy as np
import pytest

import crosschain
from crosschain import Design, SwitchedFeedback, cli, simulate, solve_switched
from crosschain._core.modes import Mode
from crosschain._core.unit import unit_inputs
from crosschain._core.validate import ALPHA_RANGE
from crosschain._generated import numpy_kernels as NK
from crosschain._generated import scalar_kernels as SK
from crosschain._sim.batch import run_batch
from crosschain._sim.closed_form import travel_states
from crosschain._sim.hybrid import run_phases
from crosschain._sim.unit_clock import travel_time, travel_times_along
from crosschain.montecarlo import draw_states
from crosschain.tuning import tune

QUARTER = 0.5 * math.pi
# the paper's case, 3 seeded states of box 2 and 2 of box 1, for both gamma and two alphas
STATES = [np.array(crosschain.PAPER_X0), *draw_states(3, 1011, 2.0), *draw_states(2, 1012, 1.0)]
DESIGNS = [Design(unit_input=True), Design(alpha=0.5, gamma=0.0, unit_input=True),
           Design(alpha=2.5, unit_input=True)]


def _paper(d: Design) -> Design:
    return Design(alpha=d.alpha, gamma=d.gamma, theta=d.theta, direction=d.direction, d2_point=d.d2_point)


# --------------------------------------------------------------------------- the option


@pytest.mark.parametrize("bad", [1, 0, "yes", None, 1.0])
def test_unit_input_must_be_a_bool(bad):
    with pytest.raises(ValueError, match="unit_input"):
        Design(unit_input=bad)
    with pytest.raises(ValueError, match="unit_input"):
        tune(crosschain.PAPER_X0, unit_input=bad)


def test_default_is_the_papers_law():
    assert Design().unit_input is False
    x = STATES[1]
    K0 = SwitchedFeedback.for_initial_state(x)
    assert np.array_equal(K0(x), SwitchedFeedback.for_initial_state(x, design=Design(unit_input=False))(x))


def test_feedback_is_the_papers_direction_at_unit_norm():
    rng = np.random.default_rng(5)
    X = rng.uniform(-2, 2, (300, 5))
    for d in DESIGNS:
        Ku = SwitchedFeedback(design=Design(**{**d.__dict__, "theta": 0.3}))
        Kp = SwitchedFeedback(design=_paper(Ku.design))
        up, uu = Kp(X), Ku(X)
        n = np.hypot(up[:, 0], up[:, 1])
        assert np.all(n > 0)  # no state here is the origin
        # one division per component: the norm is 1 and the direction the paper's, to rounding
        np.testing.assert_allclose(np.hypot(uu[:, 0], uu[:, 1]), 1.0, rtol=0, atol=4e-16)
        np.testing.assert_allclose(uu * n[:, None], up, rtol=1e-15, atol=1e-15)
        # the one-state path (scalar kernel) and the batch kernel agree, and the law's other outputs are the paper's
        for x in X[:20]:
            np.testing.assert_allclose(Ku(x), Ku(x[None])[0], rtol=0, atol=1e-15)
        lu, lp = Ku.law(X), Kp.law(X)
        assert np.array_equal(lu.mode, lp.mode) and np.array_equal(lu.mu, lp.mu)
        np.testing.assert_array_equal(lu.u, uu)


def test_feedback_is_zero_at_the_origin():
    K = SwitchedFeedback(design=Design(theta=0.0, unit_input=True))
    assert np.array_equal(K(np.zeros(5)), np.zeros(2))
    assert np.array_equal(K.law(np.zeros((2, 5))).u, np.zeros((2, 2)))


def test_the_sampled_engine_runs_the_unit_input_law_and_tune_refuses_to_tune_it_there():
    """simulate(method="sampled") runs DigitalController(design=...), which has the unit-input law
    (tests/test_digital_unit.py); tune's sampled search tunes the paper's law only."""
    tr = simulate(crosschain.PAPER_X0, design=Design(unit_input=True), method="sampled", dt=1e-2)
    assert tr.reached and np.abs(tr.x[-1]).max() <= 1e-6
    assert np.hypot(tr.u[:, 0], tr.u[:, 1]).max() <= 1.0 + 1e-12
    with pytest.raises(ValueError, match="unit_input"):
        tune(crosschain.PAPER_X0, method="sampled", unit_input=True)


# --------------------------------------------------------------------------- the travel integrand


def test_generated_travel_norm_is_the_norm_of_the_law_on_a_travel():
    """crosschain_travel_norm (derived) against ||(27)(xi, (0, +-1))|| (the generated mu -> u), both gamma."""
    rng = np.random.default_rng(8)
    xi = np.column_stack([rng.uniform(0, 3, 400), rng.uniform(-2, 2, 400), rng.uniform(-7, 7, 400),
                          rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400)])
    for alpha in (0.01, 0.3, 1.0, 7.0, 50.0):
        for m2 in (1.0, -1.0):
            u = NK.crosschain_mu_to_u(xi, np.array([0.0, m2]), alpha)
            # rounding: the norm of O(r alpha) terms, a few ulps of each
            np.testing.assert_allclose(NK.crosschain_travel_norm(xi[:, 2], xi[:, 0], alpha),
                                       np.hypot(u[:, 0], u[:, 1]), rtol=1e-13, atol=1e-14)
    fn = crosschain.load_function("crosschain_travel_norm")  # the CasADi backend, same derivation
    for phi, r, a in zip(xi[:50, 2], xi[:50, 0], rng.uniform(0.01, 50, 50), strict=True):
        assert abs(float(fn(phi, r, a)) - float(NK.crosschain_travel_norm(phi, r, a))) <= 1e-13 * (1 + r * a)


def test_travel_time_matches_adaptive_quadrature():
    """The fixed Gauss-Legendre rule against scipy's adaptive quad, over ALPHA_RANGE.

    quad is asked for 2e-14 relative (its floor); the rule, 16 nodes on 10 graded panels, measures
    <= 1e-14 on these intervals; 1e-12 leaves a margin for quad's own error estimate (which it only
    bounds) while still failing any rule that lost its spectral accuracy (16 nodes on one panel:
    ~1e-3 at alpha = 50)."""
    from scipy.integrate import quad

    rng = np.random.default_rng(3)
    alphas = np.geomspace(ALPHA_RANGE[0], ALPHA_RANGE[1], 9)
    for alpha in alphas:
        k = int(rng.integers(-4, 4))
        intervals = [(0.0, 1.0), (0.0, 0.5), (0.5, 1.0), (0.49, 0.51), (0.001, 0.002), *rng.uniform(0, 1, (4, 2))]
        for a, b in intervals:
            pa, pb = (k + a) * QUARTER, (k + b) * QUARTER
            r = float(rng.uniform(0.1, 3.0))
            cuts = ((k + f) * QUARTER for f in (0.5, 0.01, 0.99, 0.49, 0.51))
            pts = [p for p in cuts if min(pa, pb) < p < max(pa, pb)]
            ref, _ = quad(lambda p, alpha=alpha, r=r: float(NK.crosschain_travel_norm(p, r, alpha)), min(pa, pb),
                          max(pa, pb), epsabs=0.0, epsrel=2e-14, limit=500, points=pts or None)
            got = float(travel_time(pa, pb, r, alpha))
            assert abs(got - ref) <= 1e-12 * ref, (alpha, a, b, got, ref)
    # the dense output's cumulative form agrees with the rule at every sample (to rounding of the sums:
    # 3000 panels, each to ~1e-16 of the total)
    for alpha in (0.01, 1.0, 50.0):
        for m2, phi0 in ((1.0, 0.3 - 4 * QUARTER), (-1.0, 1.4)):
            ts = np.arange(3000) * (1.2 / 3000)
            ref = travel_time(phi0, phi0 + m2 * ts, 1.7, alpha)
            np.testing.assert_allclose(travel_times_along(phi0, m2, ts, 1.7, alpha), ref, rtol=0,
                                       atol=1e-13 * ref[-1])
    # direction does not matter, and a batch gives each row's own value
    assert float(travel_time(1.2, 0.4, 2.0, 1.0)) == float(travel_time(0.4, 1.2, 2.0, 1.0))
    B = travel_time(np.array([0.0, 0.3]), np.array([QUARTER, 1.0]), np.array([1.0, 2.0]), np.array([0.5, 3.0]))
    assert B[1] == float(travel_time(0.3, 1.0, 2.0, 3.0))


# --------------------------------------------------------------------------- the closed forms


def _run(x0, d, unit):
    K = SwitchedFeedback.for_initial_state(x0, design=d)
    return run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps,
                      direction=K.direction, d2_point=K.d2_point, unit_input=unit)


@pytest.mark.parametrize("d", DESIGNS, ids=["default", "a0.5-g0", "a2.5"])
def test_same_phases_and_path_on_the_unit_clock(d):
    for x0 in STATES:
        ru, rp = _run(x0, d, True), _run(x0, d, False)
        assert ru.reached and rp.reached
        assert [p.mode for p in ru.phases] == [p.mode for p in rp.phases]
        for pu, pp in zip(ru.phases, rp.phases, strict=True):
            assert np.array_equal(pu.x, pp.x)  # the same path, bit for bit: the clock does not enter the state
            assert pu.tau_law == pp.tau
            if pu.mode == Mode.TRAVEL:
                # each travel lies in one quarter [k, k + 1] pi/2 of phi (up to the law's 2 eps_phi past a set)
                phi0, phi1 = pu.xi0[2], pu.xi0[2] + pu.mu[1] * pu.tau_law
                k = math.floor(0.5 * (phi0 + phi1) / QUARTER)
                assert min(phi0, phi1) >= k * QUARTER - 1e-10 and max(phi0, phi1) <= (k + 1) * QUARTER + 1e-10
            elif pu.mode != 0:
                np.testing.assert_allclose(pu.tau, np.hypot(*pu.u_law) * pu.tau_law, rtol=1e-15)
        assert ru.u_peak == 1.0
        # the unit-input run takes sum ||u|| dt_law: between min and max ||u|| times the paper's time
        assert ru.t_final <= rp.t_final * rp.u_peak * (1 + 1e-12)


def test_batch_engine_gives_the_one_state_run():
    X = np.array(STATES)
    for d in DESIGNS[:2]:
        B = run_batch(X, alpha=d.alpha, gamma_index=d.gamma.index, unit_input=True)
        for i, x0 in enumerate(X):
            r = _run(x0, d, True)
            assert B.reached[i] and B.t_final[i] == r.t_final and B.u_peak[i] == 1.0
    # mixed per state: the paper's law where unit_input is False
    mix = run_batch(X, unit_input=[True, False] * 3)
    paper = run_batch(X)
    assert np.array_equal(mix.t_final[1::2], paper.t_final[1::2])
    assert np.all(mix.t_final[::2] != paper.t_final[::2])


def test_t_max_cuts_on_the_unit_clock():
    x0 = STATES[0]
    full = simulate(x0, design=Design(unit_input=True))
    for frac in (0.3, 0.77):  # inside a travel and inside a constant-input phase, or wherever they fall
        t_cut = frac * full.t_final
        tr = simulate(x0, design=Design(unit_input=True), t_max=t_cut)
        assert not tr.reached and tr.t[-1] == pytest.approx(t_cut, abs=1e-12)
        B = run_batch(x0[None], unit_input=True, t_max=t_cut)
        # the state at the cut is on the full run's path: interpolate the full run's dense output there
        i = np.searchsorted(full.t, t_cut)
        near = full.x[max(i - 1, 0):i + 1]
        assert np.min(np.abs(near - B.x_final[0]).max(axis=1)) <= 2e-3  # within one dt = 1e-3 of motion at ||u|| = 1
        np.testing.assert_allclose(B.x_final[0], tr.x_final, rtol=0, atol=1e-12)


def test_simulate_records_unit_inputs_on_the_unit_clock():
    for x0 in STATES[:3]:
        tr = simulate(x0, design=Design(unit_input=True))
        tp = simulate(x0)
        assert tr.reached and tr.design.unit_input
        assert abs(tr.u_peak - 1.0) <= 4e-16
        n = np.hypot(tr.u_applied[:, 0], tr.u_applied[:, 1])
        np.testing.assert_allclose(n, 1.0, rtol=0, atol=4e-16)
        assert np.all(np.diff(tr.t) >= 0)
        # the same events in path terms: the same sequence of what was reached
        assert [e[1] for e in tr.events] == [e[1] for e in tp.events]
        # the recorded clock is the state's: within a phase x_{k+1} - x_k = f(x_k, u_k) dt_k + O(dt^2)
        # (dt <= 1e-3 at ||u|| = 1; the O(dt^2) term is the travel's curvature, relative ~dt)
        same = (tr.mode[:-1] == tr.mode[1:]) & (np.diff(tr.t) > 0)
        k = np.flatnonzero(same)
        step = tr.x[k + 1] - tr.x[k]
        pred = crosschain.f(tr.x[k], tr.u[k]) * np.diff(tr.t)[k, None]
        rel = np.linalg.norm(step - pred, axis=1) / np.linalg.norm(pred, axis=1)
        assert k.size > 1000 and float(rel.max()) <= 2e-2, float(rel.max())


# --------------------------------------------------------------------------- the final judge


def _inputs_of_field(fun, t, x):
    """u with fun(t, x) = H(x) u: H has full column rank, so least squares recovers u exactly."""
    H = NK.crosschain_vector_fields(x)
    u, *_ = np.linalg.lstsq(H, fun(t, x), rcond=None)
    return u


@pytest.mark.parametrize("d", DESIGNS, ids=["default", "a0.5-g0", "a2.5"])
def test_solve_ivp_through_the_events_reaches_the_origin_at_the_predicted_time(d):
    """solve_ivp (DOP853, rtol = atol = 1e-12) on (1) with the unit-input law's phases, restarted at its events.

    Tolerances: the integrator's error at an event is ~1e-11 on these sizes, and the law's
    tolerance 1e-9 (for_initial_state(tol=1e-9)) exceeds it; the reach time then agrees with the
    closed forms to 1e-8 (the event times accumulate ~1e-11 per phase), the final state is at the
    origin to 1e-6 (the reach tolerance of simulate)."""
    pytest.importorskip("scipy")
    for x0 in STATES[:4] if d == DESIGNS[0] else STATES[:2]:  # 4 states on the default design, 2 on the others
        K = SwitchedFeedback.for_initial_state(x0, design=d, tol=1e-9)
        sol = solve_switched(K, x0)
        pred = simulate(x0, design=d)
        paper = simulate(x0, design=_paper(d))
        assert sol.reached and pred.reached
        assert float(np.max(np.abs(sol.x_final))) <= 1e-6
        assert abs(sol.t_final - pred.t_final) <= 1e-8 * (1.0 + pred.t_final)
        assert sol.t_final != pytest.approx(paper.t_final, rel=1e-3)  # the clock did change
        # every phase's input, recovered from the integrated field along the run, has norm 1
        for ph, t0 in zip(sol.phases[:-1], sol.event_t[:-1], strict=True):
            y = ph.x_start + 1e-3 * (ph.fun(t0, ph.x_start))  # a point just inside the phase
            for z in (ph.x_start, y):
                assert abs(np.linalg.norm(_inputs_of_field(ph.fun, t0, z)) - 1.0) <= 1e-12


def _unit_input_of_time(run):
    """u(t) of a unit-input closed-form run: the phase's constant u, or a travel's u at the law time
    whose unit-input time is t (the smooth increasing map inverted on a fine grid: its
    interpolation error, ~(tau / 4000)^2, is far below the hold's O(dt))."""
    phases = [p for p in run.phases if p.mode != 0]
    starts = np.array([p.t for p in phases])

    def u_at(t):
        out = np.zeros((t.size, 2))
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(phases) - 1)
        for j, ph in enumerate(phases):
            sel = np.flatnonzero(k == j)
            if ph.mode != Mode.TRAVEL:
                out[sel] = ph.u
                continue
            s_grid = np.linspace(0.0, ph.tau_law, 4001)
            t_grid = travel_time(ph.xi0[2], ph.xi0[2] + ph.mu[1] * s_grid, ph.xi0[0], run.alpha)
            s = np.interp(t[sel] - ph.t, t_grid, s_grid)
            _, us = travel_states(ph.xi0, ph.mu[1], s, run.alpha, run.gamma_index, run.theta)
            out[sel] = unit_inputs(us)
        return out

    return u_at


def test_zero_order_hold_replay_of_the_unit_inputs_converges_with_dt():
    """A plain ZOH loop (the exact flow of (1) under each held input) replaying the unit-input
    law's input sequence u(t), each sample holding u at its middle, for the predicted reach time.

    The hold costs O(dt) at each switch that falls inside a sample (its constant depends on where
    the switch falls, so the decrease is not exactly 10x per decade): the error must decrease with
    dt and be 10x smaller at dt = 1e-4 than at 1e-2 (measured 1.5e-2, 1.1e-3, 5.1e-4 on the
    paper's state). Had the clock been wrong (e.g. the paper's law times with unit inputs) the
    final error would be O(1) at every dt. ||u|| = 1 at every sample."""
    x0 = STATES[0]
    run = _run(x0, Design(unit_input=True), True)
    u_at = _unit_input_of_time(run)
    errs = []
    for dt in (1e-2, 1e-3, 1e-4):
        n = math.ceil(run.t_final / dt)
        U = u_at(np.minimum((np.arange(n) + 0.5) * dt, run.t_final))
        np.testing.assert_allclose(np.hypot(U[:, 0], U[:, 1]), 1.0, rtol=0, atol=4e-16)
        x = x0.tolist()
        for k in range(n):  # the exact flow under a held u: x + h f(x, u), (1) is affine in t for constant u
            h = min(dt, run.t_final - k * dt)
            x = [a + h * b for a, b in zip(x, SK.crosschain_f(x, U[k].tolist()), strict=True)]
        errs.append(float(np.max(np.abs(x))))
    assert errs[0] > errs[1] > errs[2], errs
    assert errs[2] <= errs[0] / 10, errs


# --------------------------------------------------------------------------- tuning


def test_tune_searches_the_unit_input_law():
    x0 = STATES[1]
    c = tune(x0, objective="normalized", search="fine", unit_input=True)
    assert c.unit_input and c.design.unit_input and c.u_peak == 1.0
    tr = simulate(x0, design=c.design)
    assert tr.reached and tr.t_final == c.t_final  # the same computation, reproduced exactly
    # never worse than its own default design, and the objectives agree for a unit-input law
    assert c.score <= c.t_default
    ct = tune(x0, objective="time", search="fine", unit_input=True)
    assert ct.t_final == pytest.approx(c.t_final, rel=1e-12)
    # grid search too, every candidate a unit-input design
    g = tune(x0, unit_input=True)
    assert g.design.unit_input and simulate(x0, design=g.design).t_final == g.t_final
    # at equal authority the unit-input law is at least as fast as the paper's on the same design
    p = tune(x0, objective="normalized", search="fine")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        same = simulate(x0, design=Design(**{**p.design.__dict__, "unit_input": True}))
    assert same.t_final <= p.score * (1 + 1e-12)


def test_montecarlo_runs_the_unit_input_law(capsys):
    """run_montecarlo / run_streamed with a unit-input design: the batch engine's unit-input times,
    the same as simulate's one state at a time; the same successes as the paper's law (same paths)."""
    from crosschain.montecarlo import run_montecarlo
    from crosschain.montecarlo._distributed import run_streamed
    from crosschain.montecarlo._report import rerun_command

    n, seed, box = 40, 77, 2.0
    d = Design(unit_input=True)
    rep = run_montecarlo(n, seed, box, design=d, progress=False)
    paper = run_montecarlo(n, seed, box, progress=False)
    assert rep.unit_input and rep.design == d and "unit-input" in crosschain.montecarlo.report_text(rep)
    assert rep.success_rate == paper.success_rate == 1.0
    times = [simulate(x0, design=d, dense=False, t_max=1e4).t_final for x0 in draw_states(n, seed, box)]
    assert rep.reach_time["median"] == float(np.median(times)) and rep.reach_time["max"] == max(times)
    assert rep.reach_time["median"] != paper.reach_time["median"]
    par = run_montecarlo(n, seed, box, design=d, progress=False, jobs=2)
    assert par.reach_time == rep.reach_time
    streamed = run_streamed(n, seed, box, design=d, progress=False, chunk_size=16).report
    assert streamed.unit_input and streamed.reach_time == rep.reach_time
    with pytest.raises(ValueError, match="unit_input"):
        run_montecarlo(2, 1, 1.0, design=d, method="sampled", progress=False)
    # a failure's rerun line reproduces the run, bit for bit, through the command line's --unit-input
    x0 = draw_states(1, seed, box)[0]
    cmd = rerun_command(x0, 1.0, math.pi, "hybrid", 50.0, 1e-3, unit_input=True)
    argv = shlex.split(cmd)
    assert argv[:2] == ["crosschain", "simulate"] and argv[-1] == "--unit-input"
    capsys.readouterr()
    assert cli.main([*argv[1:], "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["unit_input"] is True and out["reached"] is True and out["t_final"] == times[0]
