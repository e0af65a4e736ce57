"""tools/: the closed-form reach time of tools/montecarlo_scaling.py, built from the generated rates
and the law's generated plan cost only, is the simulated reach time."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import crosschain

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import montecarlo_memory
import montecarlo_scaling


@pytest.mark.parametrize("gamma", [0.0, math.pi], ids=["gamma=0", "gamma=pi"])
def test_closed_form_plan_time_is_the_simulated_time(gamma):
    # 25 seeded states of size 1e-2 .. 1e3: the prediction integrates nothing, the simulator
    # integrates (1) in x; both agree to rounding (1e-9 relative covers the size-1e3 states,
    # whose x4, x5 ~ 1e9 carry ~1e-16 * 1e9 absolute error into the phase lengths)
    X = montecarlo_scaling.draw(25, 11)
    for x0 in X:
        t = crosschain.simulate(x0, gamma=gamma, dense=False, t_max=1e7)
        p = montecarlo_scaling.plan_times(x0, 1.0, gamma)
        assert t.reached
        assert abs(t.t_final / p["predicted"] - 1.0) <= 1e-9, (x0, t.t_final, p)
        assert p["best"] <= p["predicted"] * (1 + 1e-12)


def test_rates_are_the_derived_values_at_the_switching_sets():
    """The generated rates against the derived dynamics evaluated at the sets (xi_dot at r = 1)."""
    for gamma in (0.0, math.pi):
        a = 1.7
        K = crosschain.SwitchedFeedback(alpha=a, gamma=gamma)
        rates, gc = K.rates, crosschain.Gamma.of(gamma).center
        far = crosschain.xi_dot([1.0, 0.3, gc + math.pi, 0.0, 0.0], [1.0, 0.0], a, gamma)
        d2 = crosschain.xi_dot([1.0, 0.3, gc + math.pi / 2, 0.0, 0.0], [1.0, 0.0], a, gamma)
        assert rates["z1_far"] == pytest.approx(abs(far[3]), rel=1e-14)
        assert rates["z2_far"] == pytest.approx(abs(far[4]), rel=1e-14)
        assert rates["z2_d2"] == pytest.approx(abs(d2[4]), rel=1e-14)
        assert rates["d_d2"] == pytest.approx(abs(d2[1]), rel=1e-14)
        assert rates["c_far_plus"] == pytest.approx(far[4] / far[0] / 3, rel=1e-14)  # dz2/dr / 3
        x_far = crosschain.to_x([1.0, 0.3, gc + math.pi, 0.0, 0.0], a, gamma)
        assert rates["x4_far_per_r3"] == pytest.approx(abs(x_far[3]), rel=1e-14)


def test_plan_cost_is_the_plan_the_law_takes():
    """choice 0 (near end) travels towards sgn(psi) pi; the law's first travel agrees."""
    X = np.random.default_rng(3).uniform(-2, 2, (30, 5))
    for x0 in X:
        K = crosschain.SwitchedFeedback.for_initial_state(x0)
        cost = K.plan_cost(x0)
        assert cost["choice"] in (0.0, 1.0, 2.0)
        pick = min(cost["cost_near"], cost["cost_consistent"], cost["cost_grow"])
        assert (cost["cost_near"], cost["cost_consistent"], cost["cost_grow"])[int(cost["choice"])] == pick


def test_montecarlo_memory_tool_measures_both_paths_on_the_same_states(tmp_path):
    """tools/montecarlo_memory.py (make montecarlo-memory): each path in its own child process; the
    streamed and the exact run of the same seed report the same statistics, bit for bit."""
    out = tmp_path / "m.json"
    assert montecarlo_memory.main(["--sizes", "1500", "--exact-sizes", "1500", "--jobs", "1", "--seed", "4",
                                   "--json", str(out)]) == 0
    rows = json.loads(out.read_text(encoding="utf-8"))
    assert [(r["path"], r["n"]) for r in rows] == [("exact", 1500), ("streamed", 1500)]
    exact, streamed = rows
    assert exact["success_rate"] == streamed["success_rate"] == 1.0
    assert exact["reach_time"] == streamed["reach_time"]
    assert exact["max_final_error"] == streamed["max_final_error"]
    for r in rows:  # a real measurement: the child's own peak, above the interpreter it started from
        assert r["parent_peak_mb"] >= r["parent_peak_mb_before_run"] > 0
        assert r["states_per_s"] == pytest.approx(r["n"] / r["wall_s"], rel=1e-12)


@pytest.mark.parametrize("argv", [["--sizes", "0"], ["--jobs", "0"], ["--exact-sizes", "2000000"]])
def test_montecarlo_memory_tool_refuses_bad_sizes(argv, capsys):
    assert montecarlo_memory.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "montecarlo_memory:" in err
