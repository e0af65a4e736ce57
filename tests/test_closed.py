"""The closed-form phases (derive/phases.py -> crosschain_step_<g>) and the event engine on them.

References: the spectral hybrid it replaces (bench/hybrid_spectral.py: hand-written
durations, Chebyshev integration of the travel phases) and an independent replay of every
phase by scipy's DOP853 on (1) in x under the feedback u = K(x) itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

import crosschain
from bench.hybrid_spectral import spectral_hybrid
from crosschain._core.modes import Mode
from crosschain._law.feedback import SwitchedFeedback, homogeneous_size
from crosschain._sim.batch import run_batch
from crosschain._sim.closed_form import I_XEND, end_state, step_one, travel_states
from crosschain._sim.hybrid import phase_samples, run_phases

GAMMAS = (0.0, math.pi)
ALPHAS = (0.5, 1.0, 2.0)
PLANS = [(dr, d2) for dr in (0, 1, -1) for d2 in (0, 1, -1) if (dr, d2) != (0, 0)]


def _states(n: int, seed: int, box: float) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-box, box, size=(n, 5))


STATES = np.vstack([[crosschain.PAPER_X0], _states(7, 101, 2.0), _states(2, 102, 10.0)])


def _closed(K: SwitchedFeedback, x0, t_max=1e4):
    return run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps,
                      direction=K.direction, d2_point=K.d2_point, t_max=t_max)


def _compare(K, x0):
    old = spectral_hybrid(K, x0, t_max=1e4, dense=False)
    new = _closed(K, x0)
    modes = [p.mode for p in new.phases]
    assert modes == old["modes"], f"x0 = {x0.tolist()}"
    assert new.reached and old["reached"]
    # both are exact up to rounding (closed form vs ~1e-14 spectral): 1e-9 on every event time
    assert_allclose([p.t for p in new.phases], old["starts"], rtol=0, atol=1e-9)
    assert abs(new.t_final - old["t_final"]) <= 1e-9
    # the hybrid's success criterion (crosschain.montecarlo): ||x_final|| <= 1e-9 + 1e-12 ||x0||^3
    assert np.linalg.norm(new.x_final) <= 1e-9 + 1e-12 * np.linalg.norm(x0) ** 3


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("alpha", ALPHAS)
def test_same_phases_as_the_spectral_hybrid(alpha, gamma):
    for x0 in STATES:
        _compare(SwitchedFeedback.for_initial_state(x0, alpha=alpha, gamma=gamma), x0)


@pytest.mark.parametrize("gamma", GAMMAS)
def test_same_phases_as_the_spectral_hybrid_forced_plans(gamma):
    for dr, d2 in PLANS:
        for x0 in STATES[:3]:
            _compare(SwitchedFeedback.for_initial_state(x0, gamma=gamma, direction=dr, d2_point=d2), x0)


def _input_of_phase(ph, K):
    """u(t) of a phase from the law's decision at its start: constant, or along a travel the
    derived (27) at xi0 + (0, 0, mu2 t, 0, 0) rotated by (39) -- not the closed-form path x(xi)."""
    if ph.mode != Mode.TRAVEL:
        return lambda _t: ph.u
    c, s = math.cos(K.theta), math.sin(K.theta)

    def u(t):
        xi = ph.xi0.copy()
        xi[2] += ph.mu[1] * t
        ub = crosschain.mu_to_u(xi, [0.0, ph.mu[1]], K.alpha)
        return np.array([c * ub[0] - s * ub[1], s * ub[0] + c * ub[1]])

    return u


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("alpha", ALPHAS)
def test_every_phase_replayed_by_solve_ivp(alpha, gamma):
    """Replay each phase's inputs on (1) in x with DOP853: the closed form gives the same state at
    the end, and along the replay the feedback K(x) is the input replayed (the law's own)."""
    for x0 in STATES[[0, 3, 8]]:
        K = SwitchedFeedback.for_initial_state(x0, alpha=alpha, gamma=gamma)
        par = (K.alpha, K.theta, *K.eps, K.direction, K.d2_point)
        run = _closed(K, x0)
        scale = 1.0 + homogeneous_size(x0)
        for ph in run.phases[:-1]:
            u = _input_of_phase(ph, K)
            sol = solve_ivp(lambda t, x, u=u: crosschain.f(x, u(t)), (0.0, ph.tau), ph.x, method="DOP853",
                            rtol=1e-12, atol=1e-12 * scale**3, dense_output=True)
            assert sol.success
            row = step_one(ph.x, K.gamma_index, par)
            # DOP853 at rtol 1e-12 over phases of O(1) s: ~1e-10 relative; x4, x5 scale like s^3
            assert_allclose(sol.y[:, -1], row[I_XEND:I_XEND + 5], rtol=0, atol=1e-9 * scale**3,
                            err_msg=f"mode {ph.mode}")
            # inside the phase (away from its end, where the law switches) K(x) is the replayed input
            for frac in (0.25, 0.5, 0.75):
                xt = sol.sol(frac * ph.tau)
                assert_allclose(K(xt), u(frac * ph.tau), rtol=0, atol=1e-7 * scale, err_msg=f"mode {ph.mode}")
                assert int(K.law(xt).mode[0]) == ph.mode


def test_batch_is_the_one_state_run_bit_for_bit():
    """Mixed designs in one batch: every state gets exactly the run it gets alone."""
    X = np.vstack([STATES, _states(30, 103, 2.0)])
    n = len(X)
    rng = np.random.default_rng(7)
    alpha = rng.choice(ALPHAS, n)
    gi = rng.integers(0, 2, n)
    theta = rng.uniform(-math.pi, math.pi, n)
    dr, d2 = rng.integers(-1, 2, n), rng.integers(-1, 2, n)
    B = run_batch(X, alpha=alpha, gamma_index=gi, theta=theta, direction=dr, d2_point=d2, t_max=1e4)
    assert B.reached.all()
    for i, x0 in enumerate(X):
        K = SwitchedFeedback(alpha=alpha[i], gamma=GAMMAS[gi[i]], theta=theta[i], tol=1e-11,
                             scale=1.0 + homogeneous_size(x0), direction=int(dr[i]), d2_point=int(d2[i]))
        one = _closed(K, x0)
        assert one.t_final == B.t_final[i]
        assert np.array_equal(one.x_final, B.x_final[i])
        assert one.u_peak == B.u_peak[i]
        changes = sum(a.mode != b.mode for a, b in zip(one.phases, one.phases[1:], strict=False))
        assert changes == B.n_switches[i]
        assert len(one.phases) == B.n_phases[i]


def test_batch_stops_at_t_max_on_the_closed_form():
    """A run cut by t_max ends where the phase's closed form is at t_max, not at the phase end."""
    x0 = np.array(crosschain.PAPER_X0)
    K = SwitchedFeedback.for_initial_state(x0)
    full = _closed(K, x0)
    for t_cut in (0.1, 1.7, 4.0):  # inside a travel, inside a travel, inside Case 3 at D2... and later
        B = run_batch(x0[None], alpha=1.0, gamma_index=1, t_max=t_cut)
        assert not B.reached[0] and B.t_end[0] == pytest.approx(t_cut, abs=1e-12)
        ph = next(p for p in full.phases if p.t <= t_cut < p.t + p.tau)
        row = step_one(ph.x, 1, (K.alpha, K.theta, *K.eps, 0.0, 0.0))
        assert_allclose(B.x_final[0], end_state(ph.x, row, t_cut - ph.t, 1, K.alpha, K.theta), atol=1e-12)


def test_exact_peak_bounds_the_dense_samples():
    """u_peak of the closed forms is the max of ||u|| over each phase: >= every dense sample, and the
    dense samples approach it to O(dt^2) (the peak sits at a phase end, where ||u|| is stationary)."""
    for x0 in STATES[:4]:
        K = SwitchedFeedback.for_initial_state(x0, alpha=2.0)
        run = _closed(K, x0)
        dense = max(np.max(np.hypot(*phase_samples(run, ph, 1e-3, True)[2].T)) for ph in run.phases[:-1])
        assert dense <= run.u_peak * (1 + 1e-15)
        assert run.u_peak - dense <= 1e-4 * run.u_peak


def test_dense_samples_of_a_run_are_the_samples_phase_by_phase():
    """record's one-pass dense output (all travels' monomials at once) against phase_samples per phase."""
    from crosschain._sim.hybrid import dense_samples, phase_samples

    for x0 in np.random.default_rng(8).uniform(-2, 2, (6, 5)):
        K = crosschain.SwitchedFeedback.for_initial_state(x0)
        run = run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps, t_max=100.0)
        together = dense_samples(run, 1e-3)
        apart = [phase_samples(run, ph, 1e-3, True) for ph in run.phases if ph.mode != crosschain.Mode.ORIGIN]
        assert len(together) == len(apart) == len(run.phases) - 1  # every phase but the origin
        for (t1, x1, u1), (t2, x2, u2) in zip(together, apart, strict=True):
            assert np.array_equal(t1, t2)
            # the same products summed by one matrix product on a slice or on its own: rounding
            assert_allclose(x1, x2, rtol=0, atol=1e-13 * (1 + np.abs(x2).max()))
            assert_allclose(u1, u2, rtol=0, atol=1e-13 * (1 + np.abs(u2).max()))


@pytest.mark.parametrize("gi", [0, 1])
def test_loop_coefficients_times_monomials_is_the_loop_kernel(gi):
    """The dense travel (generated coefficients @ LOOP_MONOMIALS at the samples) against the
    generated one-function loop crosschain_loop_<g>: the same polynomial, summed in another order."""
    from crosschain._generated import numpy_kernels as NK

    loop = NK.crosschain_loop_gpi if gi else NK.crosschain_loop_g0
    rng = np.random.default_rng(31 + gi)
    for _ in range(20):
        xi0 = np.array([rng.uniform(1e-3, 5), rng.uniform(-5, 5), rng.uniform(-4 * math.pi, 4 * math.pi),
                        rng.uniform(-50, 50), rng.uniform(-50, 50)])
        alpha, theta, mu2 = rng.uniform(0.25, 4), rng.uniform(-math.pi, math.pi), rng.choice([-1.0, 1.0])
        ts = np.sort(rng.uniform(0, math.pi / 2, 50))
        x, u = travel_states(xi0, mu2, ts, alpha, gi, theta)
        ref = loop(xi0[2] + mu2 * ts, *xi0[[0, 1, 3, 4]], mu2, alpha, theta)
        # rounding of the two summation orders, relative to the largest term (r^3 alpha^2 |phi|, d^2 r, z)
        size = (1 + xi0[0]) ** 3 * (1 + alpha) ** 2 * (1 + abs(xi0[1])) ** 2 * (1 + abs(xi0[2]) + math.pi)
        size += abs(xi0[3]) + abs(xi0[4])
        assert_allclose(np.hstack([x, u]), ref, rtol=0, atol=1e-14 * size)


@pytest.mark.parametrize("gi", [0, 1])
def test_loop_polynomial_is_the_transform(gi):
    """crosschain_loop_<g> (sin/cos of multiple angles expanded) against the forward transform and (27)."""
    rng = np.random.default_rng(11 + gi)
    gamma = GAMMAS[gi]
    for _ in range(5):
        xi0 = np.array([rng.uniform(0.1, 3), rng.uniform(-2, 2), rng.uniform(-2 * math.pi, 0.5), rng.uniform(-5, 5),
                        rng.uniform(-5, 5)])
        alpha, theta, mu2 = rng.uniform(0.25, 4), rng.uniform(-math.pi, math.pi), rng.choice([-1.0, 1.0])
        ts = np.linspace(0.0, 2.0, 9)
        x, u = travel_states(xi0, mu2, ts, alpha, gi, theta)
        xis = np.repeat(xi0[None], ts.size, axis=0)
        xis[:, 2] += mu2 * ts
        x_ref = crosschain.rotate(crosschain.to_x(xis, alpha, gamma), -theta)
        ub = crosschain.mu_to_u(xis, np.broadcast_to([0.0, mu2], (ts.size, 2)), alpha)
        c, s = math.cos(theta), math.sin(theta)
        u_ref = ub @ np.array([[c, s], [-s, c]])
        # a rewrite of the same polynomial: rounding only, relative to the size of the terms (r^3, alpha^2)
        size = (1 + xi0[0]) ** 3 * (1 + alpha) ** 2 * (1 + abs(xi0[1])) ** 2
        assert_allclose(x, x_ref, rtol=0, atol=1e-13 * size)
        assert_allclose(u, u_ref, rtol=0, atol=1e-13 * size)


def test_forced_plan_state_with_large_d_reaches_the_origin():
    """At |d| = 128 on r = 0.067 phi(x) rounds by ~5e-11, above eps_phi = 1e-11 (scaled by x0 only): the law's
    angle tolerance is never below the rounding of phi(x) (derive/law.py, _phi_tolerance), so the run does
    not chatter at phi = gamma (it made 10,000 vanishing travels there) but reaches the origin."""
    x0 = [0.24693993507172474, 0.14068479167257975, -0.6193734255195129, -1.8163162665439652, 0.3204995377073421]
    tr = crosschain.simulate(x0, gamma=0.0, direction=1, d2_point=0, t_max=3e4, dense=False)
    assert tr.reached and np.max(np.abs(tr.x_final)) <= 1e-6
    assert tr.n_switches <= 20  # a short finite sequence (14 phases), not a chatter


@pytest.mark.parametrize("gamma", GAMMAS)
def test_a_state_on_sigma2_is_at_gamma_whatever_its_offset(gamma):
    """x(r, d, phi = gamma, z = 0), rotated by a random theta: on sigma2 by construction, so the law's mode is
    R_TO_ZERO (Case 2), also where |d| / r is large and phi(x) is resolved only to ~u |x| |d| / r^2.

    With the tolerances simulate uses (eps_phi = 1e-11), 569 of 4,000 such states (both gamma) were sent
    travelling by rounding alone; the tolerance in force now covers that rounding."""
    rng = np.random.default_rng(7 + int(gamma))
    gc = 0.0 if gamma == 0.0 else -math.pi
    for _ in range(500):
        r, d = 10 ** rng.uniform(-2, 0), rng.choice([-1, 1]) * 10 ** rng.uniform(0, 2.3)
        theta = rng.uniform(-math.pi, math.pi)
        x = crosschain.rotate(crosschain.to_x([r, d, gc, 0.0, 0.0], 1.0, gamma), -theta)
        K = SwitchedFeedback(alpha=1.0, gamma=gamma, theta=theta, tol=1e-11, scale=1.0 + homogeneous_size(x))
        assert int(K.law(x).mode[0]) == crosschain.Mode.R_TO_ZERO, (r, d, theta)
