"""The digital controller in loops its users write.

Each loop (tools/clients.py) is written as a user would, from the paper alone: the plant
is (1) with h1, h2 copied from Section II-A (not crosschain's generated field), the input
is held for one sample, and the controller is called exactly once per sample. Clients: a plain
zero-order-hold loop, scipy's solve_ivp over each sample, a CasADi integrator over each
sample (u a parameter), and python-control (as_nlsys + interconnect +
input_output_response). "Reached" is ||x||_inf <= 1e-6 at the end, never "the run ended".
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import crosschain
from tools import clients

DigitalController = crosschain.DigitalController

X0 = np.array(crosschain.PAPER_X0)
GAMMAS = [math.pi, 0.0]
DT = 1e-2
REACH = 1e-6  # done means ||x||_inf <= 1e-6, the controller's default tol


def t_limit(x0, gamma: float, dt: float) -> float:
    """The digital controller's time budget: 3x the event-driven (hybrid) reach time + 50 samples."""
    hyb = crosschain.simulate(x0, gamma=gamma, dense=False)
    assert hyb.reached
    return 3.0 * hyb.t_final + 50 * dt


def assert_reached(ctrl, xs: np.ndarray, x0) -> None:
    assert ctrl.done
    assert np.max(np.abs(xs[-1])) <= REACH
    # it moved: an O(1) excursion, not a state that happened to start near 0
    assert np.max(np.abs(xs - np.asarray(x0))) > 0.5


def assert_loop_reaches(propagate, gamma: float) -> None:
    """The user's loop with this plant step reaches from (51) and two seeded states, within the budget."""
    for x0 in [X0, *clients.seeded_states(2)]:
        ctrl = DigitalController(DT, gamma=gamma)
        xs, _ = clients.run_loop(ctrl, x0, t_limit(x0, gamma, DT), propagate)
        assert_reached(ctrl, xs, x0)


# -- scipy.integrate.solve_ivp over each sample -------------------------------------------


@pytest.mark.parametrize("gamma", GAMMAS)
def test_solve_ivp_per_sample_reaches(gamma: float) -> None:
    pytest.importorskip("scipy")
    propagate = clients.solve_ivp_map(DT)
    assert_loop_reaches(propagate, gamma)


# -- a CasADi integrator over each sample, u a parameter ------------------------------------


@pytest.mark.parametrize("gamma", GAMMAS)
def test_casadi_integrator_per_sample_reaches(gamma: float) -> None:
    propagate = clients.casadi_map(DT)
    assert_loop_reaches(propagate, gamma)


# -- python-control ------------------------------------------------------------------------


def test_as_nlsys_is_a_discrete_system_whose_states_are_the_memory() -> None:
    control = pytest.importorskip("control")
    ctrl = DigitalController(DT)
    sys_ = clients.nlsys_of(ctrl)
    assert isinstance(sys_, control.NonlinearIOSystem)
    assert (sys_.ninputs, sys_.noutputs, sys_.nstates) == (5, 2, np.asarray(ctrl.memory).size)
    assert sys_.dt == ctrl.dt and sys_.isdtime(strict=True)
    # evaluating the system does not run the wrapped controller: its memory stays "not started"
    m0 = np.zeros(sys_.nstates)
    u = sys_.output(0.0, m0, X0)
    m1 = sys_.dynamics(0.0, m0, X0)
    assert np.all(np.asarray(ctrl.memory) == 0.0)
    # the first sample starts the controller (non-zero memory) and asks for a non-zero input
    assert np.any(m1 != 0.0) and np.max(np.abs(u)) > 0.0
    # and it is the controller's own first input
    assert np.array_equal(u, DigitalController(DT)(X0))


@pytest.mark.parametrize("gamma", GAMMAS)
def test_python_control_input_output_response_reaches(gamma: float) -> None:
    pytest.importorskip("control")
    t_max = t_limit(X0, gamma, DT)
    x, memory = clients.python_control_run(DigitalController(DT, gamma=gamma), X0, t_max)
    assert np.max(np.abs(x[-1])) <= REACH
    assert np.max(np.abs(x - X0)) > 0.5
    # the same run as the user's plain loop with the same controller: python-control adds nothing
    ref, _ = clients.run_loop(DigitalController(DT, gamma=gamma), X0, t_max, clients.exact_zoh(DT))
    k = len(ref)
    assert np.allclose(x[:k], ref, rtol=0.0, atol=1e-12)
    assert np.allclose(x[k:], ref[-1], rtol=0.0, atol=1e-12)  # u = 0 once done: the state rests
    # the memory in python-control's state says done from the sample after the one that was done
    assert DigitalController.done_of(memory[k]) and not DigitalController.done_of(memory[k - 1])


def test_as_nlsys_rejects_a_non_controller() -> None:
    with pytest.raises(ValueError, match="ctrl"):
        crosschain.as_nlsys(object())
