"""Input limit and measurement noise on a user-written exact ZOH loop.

The small seeded version of ``make robustness`` (tools/robustness.py, docs/robustness.md):
from (51), gamma = pi, dt = 1e-2, u_max = 1, sigma in {0, 1e-6, 1e-4, 1e-2}, 30 s runs, the
ultimate bound taken over the last 10 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import crosschain
from tools.robustness import hom_size, noisy_zoh_run

pytestmark = pytest.mark.skipif(not hasattr(crosschain, "DigitalController"),
                                reason="DigitalController (branch digital) not merged")

X0 = np.array(crosschain.PAPER_X0)
DT, T_RUN, T_TAIL = 1e-2, 30.0, 10.0
NOISY = (1e-6, 1e-4, 1e-2)


def run(sigma: float, u_max: float | None = 1.0):
    return noisy_zoh_run(X0, dt=DT, sigma=sigma, gamma=math.pi, u_max=u_max, t_run=T_RUN, t_tail=T_TAIL,
                         seed=17)


@pytest.fixture(scope="module")
def runs():
    return {s: run(s) for s in (0.0, *NOISY)}


def test_input_limit_holds_at_every_sample(runs) -> None:
    for sigma, r in runs.items():
        assert r.u_peak <= 1.0 + 1e-12, sigma  # u_max = 1: only rounding may exceed it


def test_noiseless_run_with_input_limit_is_done(runs) -> None:
    r = runs[0.0]
    assert r.done
    assert r.bound_inf <= 1e-6  # the controller's tol: the state rests there (u = 0 once done)


def test_noise_never_makes_the_loop_unbounded(runs) -> None:
    # the excursion is set by the first cycle's loops; noise of size sigma << |x0|_hom changes
    # their sizes by O(sigma^(1/3)): a factor 2 over the noiseless excursion is already a failure
    for sigma in NOISY:
        assert runs[sigma].sup <= 2.0 * runs[0.0].sup, sigma


def test_noisy_runs_are_ultimately_bounded_by_the_noise_homogeneous_size(runs) -> None:
    # the controller cannot see below the noise: the noise alone has |n|_hom up to
    # (4.7 sigma)^(1/3) = 1.7 sigma^(1/3) (max of 5 Gaussians over 3000 samples); a bound
    # within 3x of that (5 sigma^(1/3)) is what "ultimately bounded by the noise" means, and it
    # is below |x0|_hom = 1.6 for every sigma here, so it also says the state contracted
    assert 5.0 * 1e-2 ** (1 / 3) < hom_size(X0)
    for sigma in NOISY:
        assert runs[sigma].bound_hom <= 5.0 * sigma ** (1 / 3), (sigma, runs[sigma].bound_hom)


def test_mode_changes_per_second_stay_bounded_under_noise(runs) -> None:
    for sigma in NOISY:
        r = runs[sigma]
        # a cycle has at most 12 mode changes (docs/control_law.md item 9) and travels at least
        # half a loop (pi rad) at <= 4 rad/s (docs/digital.md): <= 12 / (pi / 4) = 15.3 per second
        assert r.rate <= 16.0, (sigma, r.rate)
        # and never two mode changes in successive samples: <= 1 / (2 dt) in any second
        assert r.peak_rate <= 0.5 / DT, (sigma, r.peak_rate)
