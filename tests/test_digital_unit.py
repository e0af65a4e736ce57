"""The unit-input law u = K/||K|| in the digital controller (DigitalController(dt, unit_input=True)).

The same phases, protocol and memory as the paper's law, each sample planned on the unit clock
((1) is driftless: u / ||u|| runs the same path, dt_unit = ||u_law|| dt_law): done to tol in a plain
zero-order-hold loop, ||u|| <= 1 at every sample, as fast as the continuous-time unit-input law up
to what sampling costs, and the C struct, the NumPy batch and the Python step agree along a run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import crosschain
from crosschain import Design, DigitalController, flow_constant_input

STATES = [np.array(crosschain.PAPER_X0), *np.random.default_rng(3).uniform(-2.0, 2.0, (2, 5))]


def _run(ctrl, x0, limit=100_000):
    """(samples, peak ||u||, final state, inputs) of a plain ZOH loop."""
    x, peak, us = np.array(x0, dtype=float), 0.0, []
    while not ctrl.done and len(us) < limit:
        u = ctrl(x)
        us.append(u)
        peak = max(peak, math.hypot(*u))
        x = flow_constant_input(x, u, ctrl.dt)
    return len(us), peak, x, us


@pytest.mark.parametrize("dt", [1e-2, 1e-3])
@pytest.mark.parametrize("i", range(len(STATES)))
def test_the_unit_input_law_is_done_to_tol_at_unit_norm(dt, i):
    n, peak, x, _ = _run(DigitalController(dt, unit_input=True), STATES[i])
    assert np.abs(x).max() <= 1e-6  # measured on the plant's state, not the controller's word
    assert peak <= 1.0 + 1e-12  # the norm of a sent input is one division away from 1 (rounding)
    assert n * dt < 60.0


def test_it_runs_on_the_unit_clock():
    """At dt = 1e-3 the digital unit-input law takes the continuous-time one's time to within 5 % (the
    residual cycles and the landing samples; measured 2 % from (51)), and at equal authority it beats
    the paper's law (whose reach time scales by its peak ||u|| to run at ||u|| <= 1)."""
    dt = 1e-3
    n_unit, _, _, _ = _run(DigitalController(dt, unit_input=True), STATES[0])
    t_cont = crosschain.simulate(STATES[0], design=Design(unit_input=True), dt=1e-3).t_final
    assert t_cont <= n_unit * dt <= 1.05 * t_cont
    n_paper, peak_paper, _, _ = _run(DigitalController(dt), STATES[0])
    assert n_unit * dt < 0.8 * n_paper * dt * peak_paper


def test_the_keyword_and_the_design_are_one_law():
    a = _run(DigitalController(1e-2, unit_input=True), STATES[1])[3]
    b = _run(DigitalController(1e-2, design=Design(unit_input=True)), STATES[1])[3]
    paper = _run(DigitalController(1e-2), STATES[1])[3]
    assert len(a) == len(b) and all(np.array_equal(u, v) for u, v in zip(a, b, strict=True))
    assert len(paper) != len(a) or any(not np.array_equal(u, v) for u, v in zip(a, paper, strict=True))


def test_bad_unit_input_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="unit_input"):
        DigitalController(1e-2, unit_input=1)
    with pytest.raises(ValueError, match="unit_input"):
        DigitalController(1e-2, unit_input=True, design=Design(alpha=2.0))


def test_the_c_struct_and_the_numpy_batch_give_the_same_inputs():
    """Printed from one SymPy program: the same u along a unit-input run, the batch row by row as the
    Python step (C: 1e-12, the same formulas rounded in another order; the batch 1e-10: its closing
    hold solves the 2x2 Gramian of derive/digital/_drift.py, whose determinant may fall to KAPPA = 1e-2
    of its diagonal's product, so the batch's other rounding order is amplified up to 1e2; 4e-12 measured)."""
    from crosschain._law.cdigital import CDigitalController

    dt = 1e-2
    py, c = DigitalController(dt, unit_input=True), CDigitalController(dt, unit_input=True)
    x, m, err_c, err_b = np.array(STATES[2]), np.zeros(len(py.memory)), 0.0, 0.0
    while not py.done:
        u = py(x)
        err_c = max(err_c, float(np.abs(c(x) - u).max()))
        ub, mb = crosschain.digital_step_batch(x[None], m[None], dt=dt, unit_input=True)
        err_b, m = max(err_b, float(np.abs(ub[0] - u).max())), mb[0]
        x = flow_constant_input(x, u, dt)
    assert c.reached and err_c <= 1e-12 and err_b <= 1e-10


@pytest.mark.parametrize("i", range(3))
def test_the_closing_travel_ends_the_run_in_its_first_cycle(i):
    """On make bench's states (seed 20240, [-2, 2]^5) and their fine-tuned unit-input designs at
    dt = 1e-2: the closing travel holds both z on 0 onto gamma (the derived drift pre-aimed) and lands
    there within the floor, so Case 2 and Case 1 end the run to tol without a residual cycle (memory
    "cycle" is 2: the run ends on the second cycle's first sample), within 20 samples of the
    continuous-time unit-input law's reach time on the same design (6-8 measured on these three: the
    phases' last samples; a residual cycle alone costs ~50)."""
    from crosschain._law.digital import MEMORY_FIELDS
    from crosschain.montecarlo import draw_states
    from crosschain.tuning import tune

    x0 = draw_states(100, 20240, 2.0)[i]
    choice = tune(x0, objective="normalized", search="fine", unit_input=True)
    dt = 1e-2
    ctrl = DigitalController(dt, design=choice.design)
    n, peak, x, _ = _run(ctrl, x0)
    assert ctrl.reached and np.abs(x).max() <= 1e-6
    assert ctrl.memory[MEMORY_FIELDS.index("cycle")] == 2
    assert n * dt <= choice.t_final + 20 * dt and peak <= 1 + 1e-12
