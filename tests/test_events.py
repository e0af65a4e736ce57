"""The static law as solve_ivp events: why it needs them, and that they reach the origin."""

from __future__ import annotations

import doctest
import itertools
import math
import subprocess
import sys

import numpy as np
import pytest

import crosschain
import crosschain._law.events
from crosschain import flow_constant_input

pytest.importorskip("scipy")

X0 = np.array(crosschain.PAPER_X0)
# The law's switching tolerance: the state solve_ivp returns at an event is on the set to
# ~rtol |x| = 1e-12 * 10; 1e-9 (times scale^k, scale = 1 + |x0|_hom) leaves a factor ~100.
LAW_TOL = 1e-9
# "Reached": the law picks mode 0 only when |x1_bar|, |x2_bar| <= eps_r ~ 3e-9 and
# |x4|, |x5| <= eps_z ~ 2e-8 (eps = tol scale^k); the runs end 100x below that (measured
# 3e-11 at worst), so 1e-9 is the tightest bound that does not test rounding.
REACH_TOL = 1e-9


def _seeded_states(n: int) -> np.ndarray:
    # seed 3 contains two states whose mode-3 phase passes through r = 0 unless the phase's
    # horizon stops the integrator first (the regression that SwitchingPhase.horizon fixes)
    return np.random.default_rng(3).uniform(-2.0, 2.0, (n, 5))


def test_static_law_in_a_plain_zoh_loop_stalls() -> None:
    """Why the static law needs events: sampled at dt, u = K(x) never sees a zero-width set.

    From (51) the law travels to the far end of D1 (mode 5); in a user's ZOH loop
    x <- flow(x, K(x), dt) psi steps over psi = +-pi and the law keeps travelling back and
    forth, so the state never comes near the origin (||x|| ~ 4 at every dt).
    """
    K = crosschain.SwitchedFeedback.for_initial_state(X0)
    dt = 1e-2
    x, modes, closest = X0.copy(), set(), math.inf
    for _ in range(int(8.0 / dt)):  # 8 s > 5.63 s, the hybrid reach time from (51)
        out = K.law(x)
        modes.add(int(out.mode[0]))
        x = flow_constant_input(x, out.u[0], dt)
        closest = min(closest, float(np.max(np.abs(x))))
    assert modes == {5}  # only "travel": no sample ever lands on a switching set
    assert closest > 1.0  # and the state stays O(1) away from the origin (measured 2.3)


@pytest.mark.parametrize("gamma", [math.pi, 0.0])
def test_solve_switched_reaches_origin_from_paper_state(gamma: float) -> None:
    K = crosschain.SwitchedFeedback.for_initial_state(X0, alpha=1.0, gamma=gamma, tol=LAW_TOL)
    sol = crosschain.solve_switched(K, X0, tol=REACH_TOL)
    hyb = crosschain.simulate(X0, gamma=gamma, dense=False)
    assert sol.reached, sol.message
    assert np.max(np.abs(sol.x_final)) <= REACH_TOL
    # the same solution as the event-driven simulator: its phases are exact, solve_ivp's
    # events are located to ~1e-12 s per phase, 8 phases
    assert sol.t_final == pytest.approx(hyb.t_final, abs=1e-8)
    assert sol.n_switches == hyb.n_switches == 7
    # the trajectory actually moved: it left the start by O(1) before coming back
    assert np.max(np.abs(sol.x - X0)) > 1.0


@pytest.mark.parametrize("gamma", [math.pi, 0.0])
def test_solve_switched_reaches_origin_from_seeded_states(gamma: float) -> None:
    for x0 in _seeded_states(4):
        K = crosschain.SwitchedFeedback.for_initial_state(x0, alpha=1.0, gamma=gamma, tol=LAW_TOL)
        sol = crosschain.solve_switched(K, x0, tol=REACH_TOL)
        assert sol.reached, (x0, sol.message)
        hyb = crosschain.simulate(x0, gamma=gamma, dense=False)
        assert sol.t_final == pytest.approx(hyb.t_final, abs=1e-8)


# on D (x1 = x3 = 0: exit first), on the x1 axis (gamma = pi: the far end of D1 where
# z1 = 0 only at r = 0, so its event touches zero at the horizon without crossing), x3 alone,
# a large state and a small one
SPECIAL = [(0.0, 0.5, 0.0, 1.0, -1.0), (0.0, 0.0, 0.0, 1.0, 0.0), (1.0, 0.0, 0.0, 0.0, 0.0),
           (0.0, 0.7, 0.0, 0.0, 0.0), (0.0, 0.0, 0.5, 0.0, 0.0), (5.0, -3.0, 10.0, -40.0, 60.0),
           (1e-3, 2e-3, -1e-6, 1e-9, 2e-9)]


@pytest.mark.parametrize("gamma", [math.pi, 0.0])
def test_solve_switched_reaches_origin_from_special_states(gamma: float) -> None:
    for x0 in SPECIAL:
        K = crosschain.SwitchedFeedback.for_initial_state(x0, alpha=1.0, gamma=gamma, tol=LAW_TOL)
        sol = crosschain.solve_switched(K, x0, tol=REACH_TOL)
        assert sol.reached, (x0, sol.message)
        hyb = crosschain.simulate(x0, gamma=gamma, dense=False)
        assert sol.t_final == pytest.approx(hyb.t_final, abs=1e-8), x0


def test_events_are_terminal_and_vanish_where_each_phase_ends() -> None:
    K = crosschain.SwitchedFeedback.for_initial_state(X0, tol=LAW_TOL)
    sol = crosschain.solve_switched(K, X0, tol=REACH_TOL)
    phases = sol.phases
    assert [p.mode for p in phases] == [5, 3, 5, 4, 5, 2, 1, 0]  # the paper's sequence, Section IV
    for ph, nxt in itertools.pairwise(phases):
        (g,) = ph.events
        assert g.terminal is True
        assert g.direction in (-1.0, 1.0)
        g0, g1 = g(0.0, ph.x_start), g(0.0, nxt.x_start)
        # the event function starts on the side opposite to its crossing direction ...
        assert g0 * g.direction < 0
        # ... and is zero, to the integrator's accuracy, at the next phase's start
        assert abs(g1) <= 1e-9 * max(1.0, abs(g0))
    assert phases[-1].events == ()


def test_switching_events_rejects_bad_input() -> None:
    K = crosschain.SwitchedFeedback()
    with pytest.raises(ValueError, match="K"):
        crosschain.switching_events(object(), X0)
    with pytest.raises(ValueError, match="x"):
        crosschain.switching_events(K, [1.0, 2.0])
    with pytest.raises(ValueError, match="x"):
        crosschain.switching_events(K, [math.nan] * 5)
    with pytest.raises(ValueError, match="t_max"):
        crosschain.solve_switched(K, X0, t_max=-1.0)
    with pytest.raises(ValueError, match="method"):
        crosschain.solve_switched(K, X0, method="euler")


def test_docstring_examples_run() -> None:
    result = doctest.testmod(crosschain._law.events, raise_on_error=False)
    assert result.attempted > 0 and result.failed == 0


def test_optional_clients_are_imported_only_when_used() -> None:
    # the runtime needs numpy and casadi only: scipy (solve_switched) and python-control
    # (as_nlsys) are imported lazily
    code = ("import sys, crosschain; crosschain.switching_events(crosschain.SwitchedFeedback(), "
            "crosschain.PAPER_X0); print('scipy' in sys.modules, 'control' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False False"
