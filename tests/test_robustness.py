"""The digital controller on a machine: the small seeded version of ``make robustness``.

tools/imperfections.py runs every imperfection on 14 states at three sample times; here, at
dt = 1e-2, the targets on (51), two seeded states of [-2, 2]^5 and a state on sigma2, in Python
and in C (the C controller on the measured states of each Python run gives the same inputs); and
the input-limit / measurement-noise study of tools/robustness.py from (51).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import crosschain
from crosschain.montecarlo import special_states
from tools.imperfect import Imperfection, run
from tools.robustness import hom_size, noisy_zoh_run

X51 = np.array(crosschain.PAPER_X0)
DT = 1e-2
STATES = [X51, *np.random.default_rng(1).uniform(-2.0, 2.0, (2, 5)),
          dict(special_states())["sigma2, d > 0"]]
# the bounds the controller states (docs/robustness.md): cycles of a run that reaches tol (make
# robustness measures at most 6 on the target rows; 15 leaves room on these states, yet fails any
# residual livelock, which ran hundreds to thousands of cycles), and the safety ball: the run
# ends before its next input would take |x|_hom beyond K_BALL |x0|_hom
# (derive/digital K_BALL = 16; the law's own excursion reaches 8.6); an input it does not know is
# still in flight (an untold delay) or the decay of an untold lag moves the plant one sample more.
# The ball is a homogeneous size of the pre-rotated state (36)-(38) (Run.sup_ball); in x itself the
# rotation by theta changes that size by up to sqrt(2) either way
CYCLE_BOUND = 15
K_BALL = 16.0
K_BALL_UNTOLD = 17.0

TARGETS = {  # the imperfections of the targets: every run done to 1e-6
    "gains (0.8, 0.8)": Imperfection(gains=(0.8, 0.8)),
    "gains (1.25, 1.25)": Imperfection(gains=(1.25, 1.25)),
    "gains (0.8, 1.25)": Imperfection(gains=(0.8, 1.25)),
    "gains (1.2, 0.85)": Imperfection(gains=(1.2, 0.85)),
    "jitter 5 % untold": Imperfection(jitter=0.05),
    "jitter 20 % time stamps": Imperfection(jitter=0.2, tell_time=True),
    "delay 1 told": Imperfection(delay=1, tell_delay=True),
    "delay 2 told": Imperfection(delay=2, tell_delay=True),
    "bias 1e-3": Imperfection(bias=(1e-3, -1e-3)),
    "lag dt told": Imperfection(lag=DT, tell_lag=True),
}


@pytest.fixture(scope="module")
def nominal():
    """Reach time of each state on the perfect loop: the budget is 5 x it + 100 dt."""
    return [run(x0, Imperfection(), dt=DT, t_max=200.0).t_end for x0 in STATES]


@pytest.mark.parametrize("name", list(TARGETS))
def test_every_target_imperfection_is_done_to_1e6_in_budget(name, nominal):
    imp = TARGETS[name]
    for i, x0 in enumerate(STATES):
        budget = 5.0 * nominal[i] + 100 * DT
        r = run(x0, imp, dt=DT, t_max=budget, seed=100 + i)
        assert r.reached and r.err <= 1e-6, (name, i, r.status, r.err)  # measured on the plant's state
        assert r.t_end <= budget, (name, i)
        assert r.cycles <= CYCLE_BOUND, (name, i, r.cycles)
        assert r.sup_hom <= K_BALL * hom_size(x0), (name, i)


@pytest.mark.parametrize("which", [2, 7], ids=["box 1#1", "box 1#6"])
def test_a_told_short_lag_at_a_large_sample_time_still_contracts(which):
    """Lag dt/5 told at dt = 5e-2 (the two states of make robustness whose residual cycles stopped
    contracting at 3.2e-6 when a phase could be as short as 2 samples = 10 lag time constants: the
    lag's transient bends each phase's path by ~ lag / phase length): done to 1e-6 in budget, in
    Python, and the C controller gives the same inputs along the run."""
    from crosschain._law.cdigital import CDigitalController
    from tools.imperfect import states

    dt = 5e-2
    _, x0 = states(11)[which]
    imp = Imperfection(lag=dt / 5, tell_lag=True)
    budget = 5.0 * run(x0, Imperfection(), dt=dt, t_max=200.0).t_end + 100 * dt
    r = run(x0, imp, dt=dt, t_max=budget, seed=1000 + which, trace=True)
    assert r.reached and r.err <= 1e-6, (r.status, r.err)
    assert r.t_end <= budget and r.cycles <= CYCLE_BOUND, (r.t_end, budget, r.cycles)
    c = CDigitalController(dt, lag=dt / 5)
    err = max(max(abs(u - v) for u, v in zip(c(row[1:6]), row[6:8], strict=True)) for row in r.trace)
    assert err <= 1e-12 and c.reached  # the same formulas rounded in another order (as above)


QUANTUM = 1e-3
C_CASES = {name: (TARGETS[name], {}) for name in ("gains (0.8, 1.25)", "jitter 20 % time stamps", "delay 2 told",
                                                  "lag dt told")}
C_CASES["quantum told"] = (Imperfection(quantum=QUANTUM), {"u_min": QUANTUM})


@pytest.mark.parametrize("name", list(C_CASES))
def test_the_c_controller_gives_the_same_inputs_along_each_imperfect_run(name):
    """The C struct and the scalar Python kernel are printed from one program: on the measured states
    (and stamps) of a Python run under the imperfection, the same u at every sample (to 1e-12: the
    same formulas, rounded in another order; a quantized input is a multiple of the quantum in both)."""
    from crosschain._law.cdigital import CDigitalController

    imp, ctrl_kw = C_CASES[name]
    kw = {"delay": imp.delay} if imp.tell_delay else {}
    kw.update({"lag": imp.lag} if imp.tell_lag else {})
    kw.update(ctrl_kw)
    r = run(STATES[1], imp, dt=DT, t_max=60.0, seed=7, trace=True, **ctrl_kw)
    assert r.reached or (ctrl_kw and r.status == "5")  # the quantum ends BOUNDED (its own test below)
    c = CDigitalController(DT, **kw)
    err = 0.0
    for row in r.trace:
        u = c(row[1:6], t=row[0]) if imp.tell_time else c(row[1:6])
        err = max(err, abs(u[0] - row[6]), abs(u[1] - row[7]))
    assert err <= 1e-12
    assert c.done and str(c.status) == r.status


def test_a_bias_leaves_nothing_and_a_quantum_the_stated_bound():
    """A quantum q told as u_min leaves max|x_i| <= 2 q dt: what is sent is a multiple of q with the
    remainder carried into the next sample, so the input integrated over any samples errs by at most
    q/2 dt, and no phase is slowed below q: the controller's floor is q dt (the smallest step the
    actuator makes) and the last step of a phase lands within one step of it; the controller ends
    BOUNDED there (or REACHED by chance), never STALLED (make robustness: at most 1.0 q dt).
    (An untold bias is measured and compensated: test_every_target_imperfection_is_done_to_1e6.)"""
    q = QUANTUM
    for i, x0 in enumerate(STATES):
        r = run(x0, Imperfection(quantum=q), dt=DT, t_max=200.0, seed=i, u_min=q)
        assert math.isfinite(r.t_end) and r.status in ("1", "5"), (i, r.status)
        assert r.err <= 2 * q * DT, (i, r.err)


@pytest.mark.parametrize("imp", [Imperfection(delay=1), Imperfection(lag=DT), Imperfection(quantum=1e-3)],
                         ids=["untold delay 1", "untold lag dt", "untold quantum"])
def test_what_the_controller_is_not_told_never_takes_it_away(imp):
    """Imperfections it is not told: it may not reach tol, but it ends, and sup |x|_hom stays within
    K_BALL times the start plus what the untold imperfection does after the stop (the safety property;
    unguarded, such runs grew to 1,790 and beyond)."""
    for i, x0 in enumerate(STATES):
        r = run(x0, imp, dt=DT, t_max=1000.0, seed=i)
        assert math.isfinite(r.t_end), (i, r.status)
        assert r.sup_ball <= K_BALL_UNTOLD, (i, r.sup_ball)


# --- measurement noise and the input limit (tools/robustness.py) -----------------------------

NOISY = (1e-6, 1e-4, 1e-2)


@pytest.fixture(scope="module")
def noisy():
    return {s: noisy_zoh_run(X51, dt=DT, sigma=s, gamma=math.pi, u_max=1.0, t_run=30.0, t_tail=10.0, seed=17)
            for s in (0.0, *NOISY)}


def test_input_limit_holds_at_every_sample(noisy) -> None:
    for sigma, r in noisy.items():
        assert r.u_peak <= 1.0 + 1e-12, sigma  # u_max = 1: only rounding may exceed it


def test_noiseless_run_with_input_limit_is_done(noisy) -> None:
    r = noisy[0.0]
    assert r.done
    assert r.bound_inf <= 1e-6  # the controller's tol: the state rests there (u = 0 once done)


def test_noise_never_makes_the_loop_unbounded(noisy) -> None:
    # the excursion is set by the first cycle's loops; noise of size sigma << |x0|_hom changes
    # their sizes by O(sigma^(1/3)): a factor 2 over the noiseless excursion is already a failure
    for sigma in NOISY:
        assert noisy[sigma].sup <= 2.0 * noisy[0.0].sup, sigma


def test_noisy_runs_are_ultimately_bounded_by_the_noise_homogeneous_size(noisy) -> None:
    # the controller cannot see below the noise: the noise alone has |n|_hom up to
    # (4.7 sigma)^(1/3) = 1.7 sigma^(1/3) (max of 5 Gaussians over 3000 samples); a bound
    # within 3x of that (5 sigma^(1/3)) is what "ultimately bounded by the noise" means, and it
    # is below |x0|_hom = 1.6 for every sigma here, so it also says the state contracted
    assert 5.0 * 1e-2 ** (1 / 3) < hom_size(X51)
    for sigma in NOISY:
        assert noisy[sigma].bound_hom <= 5.0 * sigma ** (1 / 3), (sigma, noisy[sigma].bound_hom)


def test_mode_changes_per_second_stay_bounded_under_noise(noisy) -> None:
    for sigma in NOISY:
        r = noisy[sigma]
        # a cycle has at most 12 mode changes (docs/control_law.md item 9) and travels at least
        # half a loop (pi rad) at <= 4 rad/s (docs/digital.md): <= 12 / (pi / 4) = 15.3 per second
        assert r.rate <= 16.0, (sigma, r.rate)
        # and never two mode changes in successive samples: <= 1 / (2 dt) in any second
        assert r.peak_rate <= 0.5 / DT, (sigma, r.peak_rate)
