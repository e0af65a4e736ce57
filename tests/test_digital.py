"""The digital controller in loops users write: u = ctrl(x) once per sample, u held for dt."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import crosschain
from crosschain import DigitalController, flow_constant_input

X51 = np.array(crosschain.PAPER_X0)


def zoh_loop(ctrl: DigitalController, x0, t_max: float):
    """A user's exact zero-order-hold loop: x <- flow of (1) under the held u for dt."""
    x = np.array(x0, dtype=float)
    modes, us = [], []
    for _ in range(math.ceil(t_max / ctrl.dt)):
        u = ctrl(x)
        modes.append(ctrl.mode)
        us.append(u)
        if ctrl.done:
            break
        x = flow_constant_input(x, u, ctrl.dt)
    return x, np.array(modes), np.array(us)


@pytest.mark.parametrize("dt", [1e-2, 1e-3])
@pytest.mark.parametrize("gamma", [0.0, math.pi])
def test_reaches_1e6_from_51_on_a_plain_zoh_loop(dt, gamma):
    ctrl = DigitalController(dt, gamma=gamma)
    x, modes, _ = zoh_loop(ctrl, X51, 60.0)
    assert ctrl.done
    # done is measured, not declared: the state itself is within tol
    assert np.abs(x).max() <= 1e-6
    changes = np.nonzero(modes[1:] != modes[:-1])[0]
    # no mode change in two successive samples
    assert np.all(np.diff(changes) >= 2)


def test_u_is_zero_once_done_and_memory_starts_at_zero():
    ctrl = DigitalController(1e-2)
    assert not ctrl.memory.any() and not ctrl.done
    x, _, _ = zoh_loop(ctrl, X51, 60.0)
    assert ctrl.done
    assert np.all(ctrl(x) == 0.0)
    ctrl.reset()
    assert not ctrl.memory.any()


def test_u_max_bounds_every_sample_and_still_reaches():
    ctrl = DigitalController(1e-2, u_max=0.5)
    x, _, us = zoh_loop(ctrl, X51, 200.0)
    assert ctrl.done and np.abs(x).max() <= 1e-6
    # the bound is exact up to rounding of the rescaling
    assert np.abs(us).max() <= 0.5 * (1 + 1e-12)


def test_pure_step_does_not_mutate_and_matches_call():
    ctrl = DigitalController(1e-2)
    m0 = ctrl.memory
    u_a, m_a = ctrl.step(m0, X51)
    u_b, m_b = ctrl.step(m0, X51)
    assert np.array_equal(u_a, u_b) and np.array_equal(m_a, m_b)
    assert not ctrl.memory.any()
    assert np.array_equal(ctrl(X51), u_a) and np.array_equal(ctrl.memory, m_a)


@pytest.mark.parametrize("x0", [np.zeros(5), np.array([0.0, 0.0, 0.0, 1.0, 0.0]), np.array([0, 0, 1e-3, 0, 0.0])])
def test_singular_and_zero_states_give_finite_inputs(x0):
    ctrl = DigitalController(1e-2)
    x, _, us = zoh_loop(ctrl, x0, 60.0)
    assert np.all(np.isfinite(us))
    assert ctrl.done and np.abs(x).max() <= 1e-6


def test_bad_arguments_are_value_errors_naming_them():
    with pytest.raises(ValueError, match="dt"):
        DigitalController(0.0)
    with pytest.raises(ValueError, match="alpha"):
        DigitalController(1e-2, alpha=-1.0)
    with pytest.raises(ValueError, match="gamma"):
        DigitalController(1e-2, gamma=1.0)
    with pytest.raises(ValueError, match="x"):
        DigitalController(1e-2)([1.0, math.nan, 0, 0, 0])
    with pytest.raises(TypeError):
        DigitalController(1e-2, 1.0)  # design parameters are keyword-only


# --------------------------------------------------------------------------- C = Python, whole runs

ROOT = Path(__file__).resolve().parent.parent
C_EXAMPLE = ROOT / "docs" / "examples" / "digital_main.c"
RNG_STATES = np.random.default_rng(20261216).uniform(-2.0, 2.0, (3, 5))


def _u_sequence(ctrl, x0, t_max=120.0):
    """(u at every sample, the states they were computed from, done) of a user's ZOH loop."""
    x = np.array(x0, dtype=float)
    us, xs = [], []
    for _ in range(math.ceil(t_max / ctrl.dt)):
        u = ctrl(x)
        if ctrl.done:
            break
        us.append(u)
        xs.append(x)
        x = flow_constant_input(x, u, ctrl.dt)
    return np.array(us), np.array(xs), ctrl.done


def _replay(ctrl, xs):
    """The controller's inputs on a given sequence of measured states."""
    return np.array([ctrl(x) for x in xs])


@pytest.mark.parametrize(("x0", "kw"), [
    (X51, {}), (X51, {"gamma": 0.0, "alpha": 0.5}), (X51, {"u_max": 0.7}),
    (RNG_STATES[0], {"alpha": 2.0}), (RNG_STATES[1], {"gamma": 0.0}), (RNG_STATES[2], {"theta": 0.3}),
    (np.array([0.0, 0.0, 0.0, 1.0, -2.0]), {})])
def test_c_and_python_controllers_give_the_same_inputs_along_whole_runs(x0, kw):
    """The C struct (generated/c/crosschain_digital.c, via ctypes) and the scalar Python kernel
    are printed from one SymPy program: on the same measured states, the same u at every sample
    of a whole run, to 1e-12 (the same formulas; C and Python may round a few operations
    differently, and the last sample of a phase divides a remaining time by dt)."""
    from crosschain._law.cdigital import CDigitalController

    u_py, xs, done = _u_sequence(DigitalController(1e-2, **kw), x0)
    assert done
    c = CDigitalController(1e-2, **kw)
    u_c = _replay(c, xs)
    assert np.abs(u_py - u_c).max() <= 1e-12
    c(flow_constant_input(xs[-1], u_c[-1], 1e-2))
    assert c.done  # and the C memory ends where the Python one does


@pytest.fixture(scope="module")
def digital_program(tmp_path_factory):
    """docs/examples/digital_main.c built against generated/c only, as docs/digital.md says."""
    from crosschain._backends.build import GCC

    gcc = shutil.which(GCC)
    assert gcc is not None, f"{GCC} is needed to build the generated C (as for compile_library)"
    exe = tmp_path_factory.mktemp("cdigital") / "digital"
    cdir = ROOT / "generated" / "c"
    cmd = [gcc, "-O2", "-Wall", "-Wno-parentheses", "-Werror=implicit-function-declaration", f"-I{cdir}",
           str(C_EXAMPLE), str(cdir / "crosschain_digital.c"), "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return exe


@pytest.mark.parametrize(("dt", "gamma_pi", "alpha"), [(1e-2, 1, 1.0), (1e-3, 0, 2.0)])
def test_standalone_c_program_reaches_1e6_with_the_python_inputs(digital_program, dt, gamma_pi, alpha):
    proc = subprocess.run([str(digital_program), repr(dt), str(gamma_pi), repr(alpha)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-300:] + proc.stderr  # exit 0: max|x_i| <= 1e-6 reached
    lines = proc.stdout.split("\n")
    last = next(ln for ln in lines if ln.startswith("done")).split()
    assert float(last[2]) <= 1e-6
    rows = np.array([[float(v) for v in ln.split()[1:]] for ln in lines if ln and ln[0].isdigit()])
    u_c, xs = rows[:, :2], rows[:, 3:]
    # the Python controller on the states the C program measured: the same u, to 1e-12
    u_py = _replay(DigitalController(dt, gamma=(0.0, math.pi)[gamma_pi], alpha=alpha), xs)
    assert np.abs(u_c - u_py).max() <= 1e-12
    assert math.isclose(float(last[1]), len(u_c) * dt, rel_tol=1e-9)


# --------------------------------------------------------------------------- the targets, small and seeded


# CI: both gamma and two alphas; the other two configurations run with the slow tests
@pytest.mark.parametrize(("alpha", "gamma", "n2", "n10"), [
    (1.0, math.pi, 16, 4), (0.5, 0.0, 6, 2),
    pytest.param(1.0, 0.0, 16, 4, marks=pytest.mark.slow), pytest.param(2.0, math.pi, 6, 2, marks=pytest.mark.slow)])
def test_targets_on_seeded_suites_at_dt_1e2(alpha, gamma, n2, n10):
    """The digital controller's targets, CI-sized (make digital-sweep runs the full suites): every state done with
    max|x_i| <= 1e-6 within 3 T_hybrid + 50 dt, no mode held for a single sample, mode changes
    bounded (the full sweep's maximum is 29, docs/digital.md)."""
    from crosschain.montecarlo import draw_states, special_states
    from tools.digital_study import hybrid_times, judge, run_zoh_scalar

    dt = 1e-2
    x0s = np.concatenate([draw_states(10_000, 0, 2.0)[:n2], draw_states(1_000, 1, 10.0)[:n10],
                          np.array([x for name, x in special_states(alpha=alpha, gamma=gamma)
                                    if not name.startswith(("size 1e3: x1", "size 1e3: x2", "size 1e3: diag"))])])
    th = hybrid_times(x0s, alpha=alpha, gamma=gamma)
    # one scalar controller per state (~50 states: cheaper than the vectorised NumPy step, which
    # evaluates every branch; test_numpy_batch_equals_the_scalar_step holds the two to each other)
    res = run_zoh_scalar(x0s, dt=dt, alpha=alpha, gamma=gamma, t_max=float(np.nanmax(3 * th + 50 * dt)) + 1.0)
    out = judge(res, th, dt)
    assert out["done"] == out["n"], out["failures"]
    assert out["in_time"] == out["n"], out["failures"]
    assert out["single_sample_mode"] == 0
    assert out["max_mode_changes"] <= 40


# --------------------------------------------------------------------------- a large state on a fine clock

BIG = np.array([1000.0, 0.0, 0.0, 0.0, 0.0])  # a special state of the digital sweep: z1's far end at r = 1000


@pytest.mark.parametrize("alpha", [0.5, 1.0])
def test_the_far_end_z1_phase_of_a_large_state_is_not_stopped_by_rounding(alpha):
    """From (1000, 0, 0, 0, 0) with gamma = pi the law starts z1's phase at the far end, r -> r* ~ 0
    (1,000 s). r*^3 = r^3 + z1_b/(b k4) cancels two 1e9 terms there, so r* carries ~5e-3 of rounding,
    more than 3 samples of progress at dt = 1e-3: the watchdog must allow it (it stopped the phase at
    the 4th sample, and the run was not done by 1.5 x its budget). On the first 2,000 samples: the
    phase runs, x1 falls by dt a sample (u = (-1, 0), exact), and C gives the same inputs to 1e-12."""
    from crosschain._law.cdigital import CDigitalController

    dt = 1e-3
    ctrl = DigitalController(dt, alpha=alpha, gamma=math.pi)
    x, xs, us = BIG.copy(), [], []
    for _ in range(2000):
        xs.append(x)
        us.append(ctrl(x))
        assert ctrl.mode == crosschain.Mode.Z1_AT_FAR_END and ctrl.cycle == 1
        x = flow_constant_input(x, us[-1], dt)
    assert np.allclose(np.array(us), [-1.0, 0.0], atol=0.0)
    assert math.isclose(x[0], 1000.0 - 2000 * dt, rel_tol=1e-12)
    assert np.abs(_replay(CDigitalController(dt, alpha=alpha, gamma=math.pi), xs) - np.array(us)).max() <= 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("gamma", [0.0, math.pi])
def test_a_large_state_is_done_on_a_fine_clock_within_the_hybrid_time(gamma):
    """The whole run from (1000, 0, 0, 0, 0) at dt = 1e-3 (1e6 samples, the C controller): done to 1e-6
    no later than the event-driven law (1,003.1 s with gamma = pi: z1's phase, then a half-loop travel)
    plus 100 samples, in at most 2 cycles."""
    from crosschain._law.cdigital import CDigitalController

    t_hybrid = crosschain.simulate(BIG, gamma=gamma, dense=False, t_max=5000.0, tol=1.0).t_final
    ctrl = CDigitalController(1e-3, gamma=gamma)
    x, _, _ = zoh_loop(ctrl, BIG, t_hybrid + 0.1)
    assert ctrl.reached and np.abs(x).max() <= 1e-6
    assert ctrl.cycle <= 2


@pytest.mark.parametrize("gamma", [0.0, math.pi])
def test_a_case_1_just_above_the_floor_still_lasts_two_samples(gamma):
    """From (0, 0, 1000, 0, 0) with alpha = 2 at dt = 1e-3 the third cycle's Case 2 leaves x2_bar =
    2.3e-7, just above the floor tol/8: Case 1 is planned over 2 samples and removes half of it in the
    first, so an arrival tolerance of the floor would end it there, a phase of one sample. Its arrival
    is no coarser than a quarter of the phase: along the whole run no mode lasts a single sample, and
    the run is done to 1e-6."""
    ctrl = DigitalController(1e-3, alpha=2.0, gamma=gamma)
    _, modes, _ = zoh_loop(ctrl, [0.0, 0.0, 1000.0, 0.0, 0.0], 200.0)
    assert ctrl.reached
    change = np.flatnonzero(modes[1:] != modes[:-1]) + 1  # the samples at which a new mode starts
    assert len(change) > 10 and np.diff(change).min() >= 2
