"""Closed loop in the original coordinates (1): the final judge of every formula."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

import crosschain
from crosschain import flow_constant_input
from crosschain._generated.numpy_kernels import MODE_CASE
from crosschain.tuning import tune

PAPER_SEQUENCE = ["far end of D1 reached", "z1 = 0", "D2 reached", "z2 = 0", "phi = gamma (sigma2)",
                  "r = 0 (sigma1)", "origin reached"]


@pytest.fixture(scope="module")
def paper():
    return crosschain.simulate(crosschain.PAPER_X0, alpha=1.0, gamma=math.pi)


def test_paper_case_reaches_origin(paper):
    assert paper.reached
    # exact phases: only rounding remains (states of size ~3, x4 ~ size^3)
    assert np.linalg.norm(paper.x_final) < 1e-12
    assert [name for _, name in paper.events] == PAPER_SEQUENCE
    assert paper.n_switches == len(PAPER_SEQUENCE)
    assert paper.t_final == paper.events[-1][0]


def test_modes_and_events_come_from_the_generated_table(paper):
    """Mode is the law's mode output; its case and the timeline's events are the table's rows."""
    from crosschain._generated import numpy_kernels as K

    assert [(m.value, m.name, m.case, m.on_enter, m.on_leave, m.label) for m in crosschain.Mode] == [
        tuple(row) for row in K.MODE_TABLE]
    assert set(np.unique(paper.mode)) <= {int(m) for m in crosschain.Mode}
    assert np.array_equal(paper.case, [crosschain.Mode(m).case for m in paper.mode])
    # each event is the leaving event of the mode that ended, else the entering one of the next
    changes = np.nonzero(np.diff(paper.mode))[0]
    names = [crosschain.Mode(paper.mode[i]).on_leave or crosschain.Mode(paper.mode[i + 1]).on_enter
             for i in changes]
    assert names == [n for _, n in paper.events][: len(names)]
    assert crosschain.MODE_NAMES[crosschain.Mode.Z2_AT_D2] == "z2 -> 0 at D2 (Case 3)"


def test_design_is_carried_by_the_trajectory(paper):
    d = paper.design
    assert isinstance(d, crosschain.Design) and d.theta == crosschain.prerotation_angle(crosschain.PAPER_X0)
    assert (paper.alpha, paper.gamma, paper.theta) == (d.alpha, d.gamma, d.theta)
    assert paper.gamma is crosschain.Gamma.PI
    again = crosschain.simulate(crosschain.PAPER_X0, design=d)
    assert again.t_final == paper.t_final and np.array_equal(again.x, paper.x)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.alpha = 2.0  # frozen: one value, never changed on the way down


@pytest.mark.parametrize(("value", "gamma"), [(0, "ZERO"), (0.0, "ZERO"), ("0", "ZERO"), (" Pi ", "PI"),
                                              (math.pi, "PI"), (np.float64(math.pi), "PI")])
def test_gamma_of_accepts_the_spellings_of_0_and_pi(value, gamma):
    g = crosschain.Gamma.of(value)
    assert g is crosschain.Gamma[gamma]
    assert (g.value, g.index, g.center, g.suffix, str(g)) == {
        "ZERO": (0.0, 0, 0.0, "g0", "0"), "PI": (math.pi, 1, -math.pi, "gpi", "pi")}[gamma]
    assert crosschain.Gamma.of(g) is g and g == g.value and f"{g:.3f}" == f"{g.value:.3f}"


def test_paper_phase_lengths_follow_the_derived_dynamics(paper):
    """Event times from the initial xi: travel pi - |psi0|, then |r0 - r*|, pi/2, ..."""
    xb = crosschain.rotate(crosschain.PAPER_X0, paper.theta)
    r0, _, phi0, z10, _ = crosschain.to_xi(xb, 1.0, math.pi)
    psi0 = phi0 + math.pi
    t = [e[0] for e in paper.events]
    assert_allclose(t[0], math.pi - abs(psi0), rtol=1e-12)
    x4_far = z10 + 1.5 * math.pi * r0**3  # z1 is constant while mu1 = 0; x4 at phi = 0 (44)
    r_star = (x4_far / (1.5 * math.pi)) ** (1 / 3)
    assert_allclose(t[1] - t[0], abs(r0 - r_star), rtol=1e-10)
    assert_allclose(t[2] - t[1], math.pi / 2, rtol=1e-12)
    assert_allclose(t[4] - t[3], math.pi / 2, rtol=1e-12)
    assert_allclose(t[5] - t[4], r_star, rtol=1e-10)  # Case 2: r_dot = -1


def test_trajectory_is_a_solution_of_1(paper):
    """Finite differences of the dense output against f(x, u) inside each phase."""
    t, x, u, mode = paper.t, paper.x, paper.u, paper.mode
    same = (mode[1:-1] == mode[:-2]) & (mode[2:] == mode[1:-1]) & (np.diff(t)[1:] > 0) & (np.diff(t)[:-1] > 0)
    i = np.nonzero(same)[0] + 1
    h1, h2 = t[i] - t[i - 1], t[i + 1] - t[i]
    fd = (x[i + 1] - x[i - 1]) / (h1 + h2)[:, None]
    # central differences on the output grid (dt = 1e-3): O(dt^2 |x'''|) ~ 1e-5 for this state
    assert_allclose(fd, crosschain.f(x[i], u[i]), atol=5e-5)
    assert_allclose(paper.x[0], crosschain.PAPER_X0, rtol=0, atol=0)
    assert np.all(np.diff(paper.t) >= 0)
    assert np.array_equal(paper.case, np.asarray(MODE_CASE)[paper.mode])


@pytest.mark.parametrize("gamma", [0.0, math.pi])
@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0])
def test_random_states_reach_origin(gamma, alpha):
    rng = np.random.default_rng(11)
    for x0 in rng.uniform(-2, 2, size=(20, 5)):
        tr = crosschain.simulate(x0, alpha=alpha, gamma=gamma, dense=False, t_max=1e4)
        assert tr.reached, x0
        assert np.linalg.norm(tr.x_final) <= 1e-9 + 1e-12 * np.linalg.norm(x0) ** 3
        assert tr.n_switches <= 10  # travel, z1, travel, z2, travel, Case 2, Case 1 (+ D exit)


def _first_cycle(events):
    """The events up to the start of Case 2 (phi = gamma on sigma2): the hybrid run's plan.

    After it the sampled run steers its residual (new cycles, docs/digital.md), which the
    exact hybrid run has not got."""
    names = [n for _, n in events]
    k = names.index("phi = gamma (sigma2)") + 1
    return events[:k]


@pytest.mark.parametrize("dt", [1e-2, 1e-3])
def test_sampled_has_the_hybrid_event_sequence(paper, dt):
    tr = crosschain.simulate(crosschain.PAPER_X0, method="sampled", dt=dt)
    assert tr.reached and np.abs(tr.x_final).max() <= 1e-6
    ours, theirs = _first_cycle(tr.events), _first_cycle(paper.events)
    assert [n for _, n in ours] == [n for _, n in theirs]
    # each phase ends at the first sample at or after its hybrid instant: < 1 sample late per phase
    assert_allclose([e[0] for e in ours], [e[0] for e in theirs], atol=dt * len(theirs))


@pytest.mark.parametrize(("direction", "d2_point"), [(-1, 1), (1, -1)])
def test_sampled_follows_a_forced_plan_like_the_hybrid(paper, direction, d2_point):
    hybrid = crosschain.simulate(crosschain.PAPER_X0, direction=direction, d2_point=d2_point, dense=False)
    dt = 1e-3
    tr = crosschain.simulate(crosschain.PAPER_X0, method="sampled", dt=dt, direction=direction, d2_point=d2_point,
                             dense=False)
    assert tr.reached and hybrid.reached
    ours, theirs = _first_cycle(tr.events), _first_cycle(hybrid.events)
    assert [n for _, n in ours] == [n for _, n in theirs]
    assert hybrid.t_final > paper.t_final  # a plan other than the law's own: another, longer run
    assert_allclose([e[0] for e in ours], [e[0] for e in theirs], atol=dt * len(theirs))


@pytest.mark.parametrize("dt", [1e-2, 1e-3])
def test_sampled_reaches_the_tolerance_with_bounded_switches(paper, dt):
    """reached means max|x_i| <= 1e-6 measured, at every dt; the residual cycles add a bounded
    number of mode changes (7 per cycle at most here) and little time."""
    tr = crosschain.simulate(crosschain.PAPER_X0, method="sampled", dt=dt)
    assert tr.reached and np.abs(tr.x_final).max() <= 1e-6
    assert tr.n_switches <= 3 * 7
    assert tr.t_final <= 3 * paper.t_final + 50 * dt


def test_sampled_run_is_the_zoh_of_1():
    """Re-integrate the recorded piecewise-constant u with an independent integrator."""
    tr = crosschain.simulate(crosschain.PAPER_X0, method="sampled", dt=1e-2)
    x = np.array(crosschain.PAPER_X0, dtype=float)
    for k in range(len(tr.t) - 1):
        sol = solve_ivp(lambda _t, y, u=tr.u[k]: crosschain.f(y, u), (tr.t[k], tr.t[k + 1]), x,
                        method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
    # ~570 steps with DOP853 at 1e-12 each: accumulated error well below 1e-8
    assert_allclose(x, tr.x[-1], atol=1e-8)


def test_not_reached_within_t_max_says_so():
    tr = crosschain.simulate(crosschain.PAPER_X0, t_max=1.0)
    assert not tr.reached
    assert math.isnan(tr.t_final)
    assert tr.t[-1] <= 1.0 + 1e-12


def test_deterministic_bits():
    a = crosschain.simulate(crosschain.PAPER_X0, method="sampled", dt=1e-2)
    b = crosschain.simulate(crosschain.PAPER_X0, method="sampled", dt=1e-2)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u) and a.events == b.events


@pytest.mark.parametrize("gamma", [0.0, math.pi])
def test_any_prerotation_angle_works(gamma):
    """(1) is invariant under (35)-(39), so the law works for every theta, not only (34)."""
    for theta in np.linspace(-math.pi, math.pi, 9):
        tr = crosschain.simulate(crosschain.PAPER_X0, gamma=gamma, theta=theta, dense=False)
        assert tr.reached and np.linalg.norm(tr.x_final) < 1e-11


def test_tuned_design_is_no_slower_than_the_default():
    """tune searches alpha, gamma, theta and the plan; the default choice is a candidate, and the
    choice's design and feedback run exactly the tuned simulation."""
    default = crosschain.simulate(crosschain.PAPER_X0, dense=False)
    choice = tune(crosschain.PAPER_X0)
    tuned = crosschain.simulate(crosschain.PAPER_X0, design=choice.design, dense=False)
    assert tuned.reached and np.linalg.norm(tuned.x_final) < 1e-11
    assert tuned.t_final <= default.t_final and tuned.t_final == choice.t_final
    assert tuned.design == choice.design
    K = choice.feedback()
    assert K.design == tuned.design
    again = crosschain.simulate(crosschain.PAPER_X0, feedback=K, dense=False)
    assert again.t_final == tuned.t_final and np.array_equal(again.x_final, tuned.x_final)


def test_u_peak_is_the_largest_input_norm_of_the_run():
    # x0 on the x2 axis is Case 1 only: u = (0, -1) until the origin, so max ||u|| = 1 exactly
    assert crosschain.simulate([0.0, 0.5, 0.0, 0.0, 0.0]).u_peak == 1.0
    # on the paper's case the travel phases have u = mu2 r (-S, 2 alpha C2) (27): the peak
    # is at least r times the loop's largest |(-S, 2 alpha C2)| over the travel, and a finer
    # output can only find a larger peak, by O(dt^2) relative (a smooth maximum)
    coarse = crosschain.simulate(crosschain.PAPER_X0, dt=1e-2).u_peak
    fine = crosschain.simulate(crosschain.PAPER_X0, dt=1e-4).u_peak
    assert coarse <= fine <= coarse * (1.0 + 1e-3)
    assert crosschain.simulate(crosschain.PAPER_X0, t_max=1e-3).u_peak > 0.0  # not reached: every sample counts


# the law's plan inputs (direction of travel to the far end of D1, point of D2), as the
# paper leaves them free: 0 = the law's own cost, +-1 = forced
PLANS = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]


@pytest.mark.parametrize("gamma", [0.0, math.pi])
@pytest.mark.parametrize(("direction", "d2_point"), PLANS)
def test_every_plan_reaches_the_origin(gamma, direction, d2_point):
    rng = np.random.default_rng([11, direction + 1, d2_point + 1])
    for x0 in rng.uniform(-2, 2, size=(8, 5)):
        tr = crosschain.simulate(x0, gamma=gamma, direction=direction, d2_point=d2_point, dense=False)
        assert tr.reached, x0
        assert np.linalg.norm(tr.x_final) <= 1e-9
        # exit D, travel, enlarge, travel, z1, travel, enlarge, travel, z2, travel, Case 2,
        # Case 1, origin: 12 mode changes at most, forced plan or not
        assert tr.n_switches <= 12
        assert (tr.direction, tr.d2_point) == (direction, d2_point)


def _law_along(tr):
    K = crosschain.SwitchedFeedback.for_initial_state(tr.x0, design=tr.design)
    return K.law(tr.x)


@pytest.mark.parametrize("gamma", [0.0, math.pi])
@pytest.mark.parametrize("direction", [1, -1])
def test_forced_direction_is_the_travel_into_the_far_end(gamma, direction):
    rng = np.random.default_rng([12, direction + 1])
    for x0 in rng.uniform(-2, 2, size=(6, 5)):
        tr = crosschain.simulate(x0, gamma=gamma, direction=direction)
        first_z1 = int(np.argmax(tr.mode == 3))
        assert tr.mode[first_z1] == 3
        travel = np.flatnonzero(tr.mode[:first_z1] == 5)
        # the travel that ends at the far end of D1 runs in the forced direction
        assert tr.mu[travel[-1], 1] == direction


@pytest.mark.parametrize("gamma", [0.0, math.pi])
@pytest.mark.parametrize("d2_point", [1, -1])
def test_forced_d2_point_is_the_only_place_z2_moves(gamma, d2_point):
    rng = np.random.default_rng([13, d2_point + 1])
    seen = 0
    for x0 in rng.uniform(-2, 2, size=(6, 5)):
        tr = crosschain.simulate(x0, gamma=gamma, d2_point=d2_point)
        at_d2 = tr.mode == 4
        seen += at_d2.sum()
        psi = _law_along(tr).psi[at_d2]
        # psi is held at the set to the law's tolerance (tol scaled to x0, <= 1e-9 here)
        assert_allclose(psi, d2_point * math.pi / 2, atol=1e-9)
    assert seen > 0  # the z2 phase really happened


@pytest.mark.parametrize("alpha", [0.25, 1.0, 4.0])
@pytest.mark.parametrize("gamma", [0.0, math.pi])
@pytest.mark.parametrize(("psi0", "psi1"), [(0.0, math.pi / 2), (math.pi / 2, 0.999 * math.pi),
                                            (0.0, -math.pi / 2), (-math.pi / 2, 0.0)])
def test_sampled_travel_drift_is_within_the_z_allowance(alpha, gamma, psi0, psi1):
    """The drift term of crosschain._sim.sampled.sampled_eps: a held quarter loop moves z by at most
    1.5 dt^2 (alpha + alpha^2) r^3, whatever d (1.41 at alpha = 0.25), and Z_DRIFT covers 4 quarter loops."""
    from crosschain._sim.sampled import Z_DRIFT, held_input

    r, dt = 3.0, 1e-2
    gc = 0.0 if gamma == 0.0 else -math.pi
    mu = np.array([0.0, math.copysign(1.0, psi1 - psi0)])
    bound = 1.5 * dt**2 * (alpha + alpha**2) * r**3
    assert Z_DRIFT >= 4 * 1.5
    drifts = []
    for d in (0.0, 0.5 * r, -2.0 * r):
        x = crosschain.to_x([r, d, gc + psi0, 0.0, 0.0], alpha, gamma)
        for _ in range(round(abs(psi1 - psi0) / dt)):
            x = flow_constant_input(x, held_input(crosschain.to_xi(x, alpha, gamma), mu, alpha, dt, True), dt)
        drifts.append(np.abs(crosschain.to_xi(x, alpha, gamma)[3:]).max())
    assert max(drifts) <= bound
    # and the drift is second order: held at the start of each sample it is 1/dt times larger
    x = crosschain.to_x([r, 0.0, gc + psi0, 0.0, 0.0], alpha, gamma)
    for _ in range(round(abs(psi1 - psi0) / dt)):
        x = flow_constant_input(x, held_input(crosschain.to_xi(x, alpha, gamma), mu, alpha, dt, False), dt)
    assert np.abs(crosschain.to_xi(x, alpha, gamma)[3:]).max() > 3 * bound


def test_sampled_travel_holds_the_loop_to_second_order():
    """Found by the Monte-Carlo: with u held from the start of each sample, z1 drifted by O(dt r^3)
    along the travel from the far end to D2, past the tolerance, and the run cycled between the
    far end and D2 (696 mode changes). Evaluated at the mid-sample phi, the drift is O(dt^2)."""
    x0 = (8.820019504852038, 9.833534339803926, 4.473525093015926, 6.176876180693398, -6.942699537086543)
    tr = crosschain.simulate(x0, alpha=0.5, gamma=0.0, method="sampled", dt=1e-3, t_max=60.0, dense=False)
    assert tr.reached and np.abs(tr.x_final).max() <= 1e-6
    assert tr.n_switches <= 3 * 7  # a bounded number of residual cycles, not a back-and-forth
    assert len(tr.t) <= 2 * tr.n_switches + 2  # dense=False keeps the switching samples only


# --------------------------------------------------------------------------- honest outcomes


def test_reached_only_within_tol(paper):
    """The hybrid run ends ~1e-13 from the origin: reached at the default tol, not at 1e-16."""
    err = float(np.max(np.abs(paper.x_final)))
    assert paper.reached and paper.tol == 1e-6 and err <= paper.tol
    strict = crosschain.simulate(crosschain.PAPER_X0, tol=0.1 * err, dense=False)
    assert not strict.reached and math.isnan(strict.t_final)
    assert np.array_equal(strict.x_final, paper.x_final)  # the same run, judged honestly
    loose = crosschain.simulate(crosschain.PAPER_X0, tol=10 * err, dense=False)
    assert loose.reached and loose.t_final == paper.t_final


def test_tol_cannot_make_a_state_that_did_not_move_reached():
    with pytest.raises(ValueError, match="tol"):
        crosschain.simulate(crosschain.PAPER_X0, tol=1.0)  # > 1e-3 max|x0| = 3.1e-3
    with pytest.raises(ValueError, match="tol"):
        crosschain.simulate(crosschain.PAPER_X0, tol=1e308)


def test_reversals_count_as_switches():
    """n_switches counts every mode change and every reversal of a travel."""
    from crosschain._sim.trajectory import Recorder

    rec = Recorder()
    seq = [(crosschain.Mode.TRAVEL, 1.0), (crosschain.Mode.TRAVEL, 1.0), (crosschain.Mode.TRAVEL, -1.0),
           (crosschain.Mode.Z1_AT_FAR_END, 0.0), (crosschain.Mode.TRAVEL, -1.0), (crosschain.Mode.TRAVEL, 1.0)]
    for k, (mode, direction) in enumerate(seq):
        rec.switch(float(k), mode, direction)
    # a travel past a set in the same direction is no switch; each reversal and mode change is one
    assert [t for t, _ in rec.events] == [2.0, 3.0, 4.0, 5.0]
    assert [n for _, n in rec.events] == ["travel reversed", "far end of D1 reached", "z1 = 0", "travel reversed"]


@pytest.mark.parametrize("gamma", [0.0, math.pi], ids=["gamma=0", "gamma=pi"])
def test_hybrid_travels_never_reverse(gamma):
    """The law's travel directions are static rules: along a hybrid run mu2 never flips between
    two travel phases, and n_switches is exactly the number of mode changes (the reversal
    count of Recorder.switch is zero here, unlike a chattering sampled loop)."""
    for x0 in np.random.default_rng(21).uniform(-2, 2, (30, 5)):
        tr = crosschain.simulate(x0, gamma=gamma, dense=False)
        m, mu2 = tr.mode, np.sign(tr.mu[:, 1])
        travel = (m[1:] == crosschain.Mode.TRAVEL) & (m[:-1] == crosschain.Mode.TRAVEL)
        assert not np.any(travel & (mu2[1:] != mu2[:-1]))
        assert tr.n_switches == np.sum(m[1:] != m[:-1]) and tr.reached
        assert "travel reversed" not in [n for _, n in tr.events]


@pytest.mark.parametrize("gamma", [0.0, math.pi], ids=["gamma=0", "gamma=pi"])
@pytest.mark.parametrize("alpha", crosschain.ALPHA_RANGE, ids=["alpha=min", "alpha=max"])
def test_both_ends_of_the_alpha_range_reach(gamma, alpha):
    """Measured: 149 states ([-2, 2]^5, [-10, 10]^5, the special states) reach for alpha in
    [0.005, 100] with gamma = pi and [0.005, 50] with gamma = 0 (alpha = 200, gamma = 0: 18/20);
    the range [0.01, 50] is checked here on 20 states at each end."""
    for x0 in np.random.default_rng(17).uniform(-2, 2, (20, 5)):
        tr = crosschain.simulate(x0, alpha=alpha, gamma=gamma, dense=False, t_max=1e4)
        assert tr.reached, x0
        assert tr.n_switches <= 11


@pytest.mark.parametrize("alpha", [1e-4, 0.009, 51.0, 200.0, 1e300, 5e-324])
def test_alpha_outside_the_supported_range_is_rejected(alpha):
    for call in (lambda: crosschain.simulate(crosschain.PAPER_X0, alpha=alpha),
                 lambda: crosschain.SwitchedFeedback(alpha=alpha),
                 lambda: crosschain.to_xi(crosschain.PAPER_X0, alpha=alpha),
                 lambda: crosschain.Design(alpha=alpha)):
        with pytest.raises(ValueError, match="alpha"):
            call()


@pytest.mark.parametrize("x0", [[-1e8, 0.0, 0.0, 0.0, 0.0], [1e200] * 5, [0.0, 0.0, 0.0, 1e300, 0.0]])
def test_states_beyond_double_precision_are_rejected(x0):
    """(-1e8, 0, 0, 0, 0) was 'reached' with ||x_final|| = 8.6e8; 1e200 raised OverflowError."""
    with pytest.raises(ValueError, match="x0"):
        crosschain.simulate(x0)


def test_the_largest_steerable_state_reaches():
    """At the size limit 1e5 the rounding of the loops (x4 ~ 1e15 on the way) leaves 1.45, 70 times
    below 1e-3 of the state; at 1e6 it leaves 1460, above 1e-3 (1000): rejected."""
    x0 = [-1e5, 0.0, 0.0, 0.0, 0.0]
    tr = crosschain.simulate(x0, tol=100.0, dense=False, t_max=1e12)
    assert tr.reached and 0 < np.max(np.abs(tr.x_final)) <= 10.0
    with pytest.raises(ValueError, match="x0"):
        crosschain.simulate([-1e6, 0.0, 0.0, 0.0, 0.0], tol=1e3)


def test_law_never_returns_nan_for_finite_input():
    with pytest.raises(ValueError, match="x"):
        crosschain.SwitchedFeedback()([1e308] * 5)


@pytest.mark.parametrize("method", ["hybrid", "sampled"])
def test_tiny_dt_is_rejected_not_run_for_hours(method):
    with pytest.raises(ValueError, match="dt"):
        crosschain.simulate(crosschain.PAPER_X0, method=method, dt=1e-300)
    if method == "sampled":  # 1e9 samples
        with pytest.raises(ValueError, match="dt"):
            crosschain.simulate(crosschain.PAPER_X0, method=method, dt=1e-7, t_max=100.0)


def test_huge_switching_tol_is_rejected():
    with pytest.raises(ValueError, match="tol"):
        crosschain.SwitchedFeedback(tol=1e308)


def test_trajectory_plot_delegates_to_the_plotting_study(paper, monkeypatch):
    """Trajectory.plot(**kw) is plot_trajectory(traj, **kw) (crosschain.plots' function), imported on use."""
    import crosschain.plots
    from crosschain._plotting import figures

    assert crosschain.plots.plot_trajectory is figures.plot_trajectory
    calls = []
    monkeypatch.setattr(figures, "plot_trajectory", lambda tr, **kw: calls.append((tr, kw)) or "fig",
                        raising=False)
    assert paper.plot(log=True) == "fig"
    assert calls == [(paper, {"log": True})]


def test_x0_is_validated_once_per_simulate_call(monkeypatch):
    """x0 is checked once per call (it was checked five times); every module's one_state is counted."""
    import sys

    import crosschain._core.validate as V

    calls = []
    real_check = V.one_state

    def counting(value, name="x0"):
        calls.append(name)
        return real_check(value, name)

    for mod in [m for k, m in sys.modules.items() if k.startswith("crosschain") and hasattr(m, "one_state")]:
        monkeypatch.setattr(mod, "one_state", counting)
    crosschain.simulate(crosschain.PAPER_X0, dense=False)
    crosschain.simulate(crosschain.PAPER_X0, design=crosschain.Design(alpha=2.0), dense=False)
    assert calls == ["x0", "x0"]
