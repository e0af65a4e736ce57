"""The digital controller's protocol on a machine: delay, time stamps, status, the C struct from many threads.

Every loop here is written as a user writes it from docs/digital.md; the imperfect loops are the
seeded machine of tools/imperfect.py.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

import crosschain
from crosschain import DigitalController
from crosschain._law.digital import DT_MAX, N_MEMORY, DigitalStatus, step_batch
from tools.imperfect import Imperfection, hold_flow, hom_size, run

X51 = np.array(crosschain.PAPER_X0)
BOX = np.random.default_rng(1).uniform(-2.0, 2.0, (2, 5))  # two seeded states of [-2, 2]^5


def perfect_inputs(x0, dt=1e-2, t_max=60.0, **kw):
    """u of every sample of a perfect loop, and the measured states."""
    ctrl = DigitalController(dt, **kw)
    x, us, xs = list(map(float, x0)), [], []
    while not ctrl.done and len(us) * dt < t_max:
        xs.append(x)
        u = ctrl(x)
        us.append(u)
        x = hold_flow(x, u, dt)
    assert ctrl.reached
    return np.array(us), np.array(xs)


@pytest.mark.parametrize("delay", [1, 2])
@pytest.mark.parametrize("x0", [X51, BOX[0]])
def test_a_told_delay_changes_nothing_in_a_perfect_delayed_loop(x0, delay):
    """u computed from x_k is applied from t_{k+delay}: told the delay, the controller predicts the state
    there with the exact hold flow of the inputs in flight, so it sends the perfect loop's inputs,
    `delay` samples early: the same mode at every sample and the same u. Not to the last bit: the
    prediction and the plant round the same flow differently (1e-16), a landing sample divides a
    remaining time by dt (1e-14 of u after the first cycle's travels, measured 1.0e-12 on |u| = 0.14)
    and the residual cycles decide on x4, x5 of 1e-3..1e-9 through cube roots (measured 2.3e-10): u
    to 1e-11 through the first cycle, 1e-9 over the whole run."""
    u_ref, _ = perfect_inputs(x0)
    ref = DigitalController(1e-2)
    modes_ref, cycles_ref = [], []
    x = list(map(float, x0))
    for u in u_ref:
        ref(x)
        modes_ref.append(int(ref.mode))
        cycles_ref.append(ref.cycle)
        x = hold_flow(x, u, 1e-2)
    ctrl = DigitalController(1e-2, delay=delay)
    x, queue, us, modes = list(map(float, x0)), [(0.0, 0.0)] * delay, [], []
    while not ctrl.done:
        us.append(ctrl(x))
        modes.append(int(ctrl.mode))
        queue.append(tuple(us[-1]))
        x = hold_flow(x, queue.pop(0), 1e-2)
    assert ctrl.reached
    us = np.array(us)
    assert modes == modes_ref  # the same phases at the same samples
    first = cycles_ref.index(2)
    assert np.abs(us[:first] - u_ref[:first]).max() <= 1e-11
    assert np.abs(us - u_ref).max() <= 1e-9
    for u in queue:  # what is still in flight when it says done ends the run within tol
        x = hold_flow(x, u, 1e-2)
    assert max(abs(v) for v in x) <= 1e-6


def test_time_stamps_and_the_machine_options_change_nothing_in_a_perfect_loop():
    """t = k dt is what the controller assumes without stamps, delay = 0 and no lag or quantum what it
    assumes without options: on the perfect loop's measured states, the same u to 1e-12 (k dt and a
    running sum of dt round differently; the stamps enter the measured actuator gains)."""
    u_ref, xs = perfect_inputs(X51)
    ctrl = DigitalController(1e-2, delay=0, lag=None, u_min=None)
    us = np.array([ctrl(x, t=5.0 + k * 1e-2) for k, x in enumerate(xs)])
    assert ctrl.reached
    assert np.abs(us - u_ref).max() <= 1e-12


def test_a_missed_sample_told_by_the_time_stamp_is_measured():
    """One sample held for 2 dt (a missed sample), the stamp says so: the run still reaches 1e-6."""
    r = run(X51, Imperfection(missed=0.05, tell_time=True), dt=1e-2, t_max=60.0, seed=3)
    assert r.reached and r.err <= 1e-6


def test_step_and_call_take_the_same_time_stamps():
    ctrl = DigitalController(1e-2)
    u1, m1 = ctrl.step(ctrl.memory, X51, t=2.0)
    assert np.array_equal(ctrl(X51, t=2.0), u1) and np.array_equal(ctrl.memory, m1)
    with pytest.raises(ValueError, match="t: time stamps must increase"):
        ctrl(X51, t=2.0)
    with pytest.raises(ValueError, match="t: time stamps must increase"):
        ctrl.step(ctrl.memory, X51, t=1.0)
    with pytest.raises(ValueError, match="t: must be finite"):
        ctrl(X51, t=math.inf)


def test_machine_arguments_are_value_errors_naming_them():
    with pytest.raises(ValueError, match=r"dt: must be <= 0\.2"):
        DigitalController(DT_MAX * 1.5)
    with pytest.raises(ValueError, match="dt"):
        DigitalController(10.0)
    for bad in (3, -1, 1.5, True):
        with pytest.raises(ValueError, match="delay"):
            DigitalController(1e-2, delay=bad)
    with pytest.raises(ValueError, match="u_min"):
        DigitalController(1e-2, u_max=0.5, u_min=0.5)
    with pytest.raises(ValueError, match="u_min"):
        DigitalController(1e-2, u_min=-1e-3)
    with pytest.raises(ValueError, match="lag"):
        DigitalController(1e-2, lag=0.0)
    DigitalController(DT_MAX)  # the largest sample time served is accepted


@pytest.mark.parametrize("imp", [Imperfection(delay=2), Imperfection(lag=1e-2), Imperfection(gains=(0.3, 3.0))],
                         ids=["untold delay 2", "untold lag dt", "gains outside [0.8, 1.25]"])
def test_while_not_done_always_ends_and_never_runs_away(imp):
    """Imperfections the controller is not told and cannot serve: the loop `while not ctrl.done` ends
    (at a status that says why, unless it reached), and the state stays within K_BALL = 16 times the
    homogeneous size of the first sample (the safety ball of derive/digital, in the pre-rotated
    coordinates (36)-(38) it decides in), plus one sample of what an untold delay or lag still applies
    after the stop: 17."""
    r = run(X51, imp, dt=1e-2, t_max=3000.0, seed=5)
    assert math.isfinite(r.t_end), "the loop did not end"
    assert r.sup_ball <= 17.0, r.sup_ball
    assert r.reached or r.status != str(int(DigitalStatus.REACHED))


def test_status_and_reason_name_what_happened():
    ctrl = DigitalController(1e-2)
    assert ctrl.status is DigitalStatus.RUNNING and not ctrl.done and not ctrl.reached
    x = X51.copy()
    while not ctrl.done:
        x = crosschain.flow_constant_input(x, ctrl(x), 1e-2)
    assert ctrl.status is DigitalStatus.REACHED and ctrl.reached and ctrl.reason.startswith("REACHED")
    assert np.all(ctrl(x) == 0.0)  # u = 0 once done
    r = run(X51, Imperfection(noise=1e-4), dt=1e-2, t_max=200.0, seed=2)
    assert r.status == str(int(DigitalStatus.BOUNDED))  # noise 1e-4 > tol: ends bounded at the noise, not reached
    assert r.err_hom <= 5 * 1e-4 ** (1 / 3)


@pytest.mark.parametrize("imp", [Imperfection(jitter=0.2, tell_time=True), Imperfection(delay=1, tell_delay=True),
                                 Imperfection(gains=(0.8, 1.25), bias=(1e-3, -1e-3))], ids=["stamps", "delay", "gains"])
def test_numpy_batch_equals_the_scalar_step_along_an_imperfect_run(imp):
    """The vectorised NumPy step and the scalar kernel are printed from one program: the same u and
    memory at every sample of a whole run (to 1e-12; NumPy evaluates every branch, the same formulas)."""
    r = run(BOX[1], imp, dt=1e-2, t_max=60.0, seed=4, trace=True, **({"delay": imp.delay} if imp.tell_delay else {}))
    assert r.reached
    rows = np.array([row[:8] for row in r.trace])
    mem = np.array([row[9:] for row in r.trace])
    m_prev = np.vstack([np.zeros(N_MEMORY), mem[:-1]])
    t = rows[:, 0] if imp.tell_time else None
    U, M = step_batch(rows[:, 1:6], m_prev, dt=1e-2, delay=imp.delay if imp.tell_delay else 0, t=t)
    assert np.abs(U - rows[:, 6:8]).max() <= 1e-12
    assert np.abs(M - mem).max() <= 1e-9 * max(1.0, np.abs(mem).max())  # the least-squares sums are O(1e2)


def test_the_c_controller_is_safe_with_many_instances_and_threads():
    """8 threads x 3 instances of CDigitalController, each run from its own seeded state on the exact
    hold loop, interleaved: every run gives, bit for bit, the inputs of the same C controller run alone
    (C against Python on the same states: test_digital.py)."""
    from crosschain._law.cdigital import CDigitalController

    CDigitalController(1e-2)  # build the library once, before the threads

    x0s = np.random.default_rng(7).uniform(-2.0, 2.0, (24, 5))
    results: dict[int, np.ndarray] = {}
    errors: list[BaseException] = []

    def worker(ids):
        try:
            ctrls = {i: CDigitalController(1e-2) for i in ids}
            xs = {i: list(map(float, x0s[i])) for i in ids}
            us = {i: [] for i in ids}
            for _ in range(400):  # interleave the instances of this thread sample by sample
                for i in ids:
                    u = ctrls[i](xs[i])
                    us[i].append(u)
                    xs[i] = hold_flow(xs[i], u, 1e-2)
            results.update({i: np.array(us[i]) for i in ids})
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=worker, args=(list(range(3 * k, 3 * k + 3)),)) for k in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors, errors
    for i, x0 in enumerate(x0s):
        ctrl, x, us = CDigitalController(1e-2), list(map(float, x0)), []
        for _ in range(400):
            us.append(ctrl(x))
            x = hold_flow(x, us[-1], 1e-2)
        assert np.array_equal(np.array(us), results[i]), i


def test_the_safety_ball_holds_on_the_switching_sets_under_a_gain_error():
    """The states on the switching sets (sigma2, D) under a gain error on one input: reached, and
    sup|x|_hom within the law's own excursion (measured <= 8.6 x on [-2, 2]^5, bound 16)."""
    from crosschain.montecarlo import special_states

    special = dict(special_states())
    for name in ("sigma2, d > 0", "D, x2 = 0 (stays in D)", "z1 = 0, z2 != 0 at phi = gamma"):
        r = run(special[name], Imperfection(gains=(1.0, 0.95)), dt=1e-2, t_max=120.0)
        assert r.reached, (name, r.status)
        assert r.sup_hom <= 16.0 * hom_size(special[name]), name


@pytest.mark.parametrize("kw", [{}, {"gamma": 0.0, "alpha": 0.5}, {"unit_input": True}, {"u_max": 0.7, "theta": 0.3},
                                {"gamma": 0.0, "unit_input": True, "alpha": 2.0}])
def test_the_plain_step_is_the_general_step_without_delay_lag_and_quantum(kw):
    """A controller without delay, lag or u_min runs the step printed with delay = lag = u_min = 0
    substituted (generated/digital_scalar.py, fewer statements a sample): on the same measurements,
    memory and stamps it returns exactly (==) the general step's outputs, along a whole run with
    untold gains, jittered stamps and measurement noise (seeded), so that each branch of the law runs."""
    from crosschain._law import digital as impl

    rng = np.random.default_rng(11)
    ctrl = DigitalController(1e-2, **kw)
    assert ctrl._step is impl._STEP_PLAIN[ctrl.unit_input][ctrl.gamma_index]
    general = impl._STEP[ctrl.gamma_index]
    x, m, t, gains, n = rng.uniform(-2.0, 2.0, 5), (0.0,) * N_MEMORY, 0.0, rng.uniform(0.85, 1.15, 2), 0
    while m[3] < 0.5 and n < 6000:
        t += 1e-2 * (1.0 + 0.05 * rng.uniform(-1.0, 1.0))
        y = (x + 1e-8 * rng.standard_normal(5)).tolist()
        out = ctrl._step(y, m, t, *ctrl._par)
        assert out == general(y, m, t, *ctrl.params)
        m, n = out[2:], n + 1
        x = hold_flow(x, gains * np.array(out[:2]), 1e-2)
    assert DigitalStatus(round(m[3])) is DigitalStatus.REACHED and n > 100
