"""The Monte-Carlo check (crosschain.montecarlo) at CI size, and the special states.

300 states in [-2, 2]^5 and 50 in [-10, 10]^5 for each gamma in {0, pi} and
alpha in {0.5, 1, 2}; every special state for the same grid; determinism and
the parallel path (bit-identical to the serial one); a tiny t_max that must
end in reached = False without hanging. The full suite (10,000 + 1,000 states
per configuration) is ``make montecarlo``.
"""

from __future__ import annotations

import json
import math
import shlex

import numpy as np
import pytest
from numpy.testing import assert_allclose

import crosschain
from crosschain import cli
from crosschain.montecarlo import (
    ABS_TOL,
    REL_TOL,
    MonteCarloReport,
    default_t_max,
    draw_states,
    final_tolerance,
    report_text,
    rerun_command,
    run_montecarlo,
    run_one,
    run_special,
    run_suite,
    special_states,
    succeeded,
)

SEED = 20240917
GRID = [(g, a) for g in (0.0, math.pi) for a in (0.5, 1.0, 2.0)]
GRID_IDS = [f"gamma={'pi' if g else '0'}-alpha={a:g}" for g, a in GRID]
# mode changes of the longest plan the law has (derive/law.py): left D, phi = gamma with the
# loop too small, loop enlarged, far end reached, z1 = 0, D2 reached, z2 = 0, phi = gamma,
# r = 0, origin: 10; one more for an extra travel event. More means the law cycles.
MAX_SWITCHES = 11


def _failures(report: MonteCarloReport) -> str:
    return "\n".join(f"{f['reason']}\n  {f['rerun']}" for f in report.failures[:5])


@pytest.mark.parametrize(("gamma", "alpha"), GRID, ids=GRID_IDS)
def test_random_states_reach_the_origin(gamma, alpha):
    for n, box in ((300, 2.0), (50, 10.0)):
        rep = run_montecarlo(n, SEED, box, alpha=alpha, gamma=gamma, jobs=2, progress=False)
        assert rep.success_rate == 1.0, _failures(rep)
        assert rep.failures == []
        assert rep.max_switches <= MAX_SWITCHES
        # the hybrid criterion on the worst run, with the largest ||x0|| of the box
        assert rep.max_final_error <= ABS_TOL + REL_TOL * (math.sqrt(5) * box) ** 3
        rt = rep.reach_time
        assert 0 < rt["min"] <= rt["median"] <= rt["p95"] <= rt["max"] < rep.t_max


def test_parallel_equals_serial_bit_for_bit():
    """jobs only splits the work: the states are drawn up front and the runs are independent."""
    a = run_montecarlo(40, SEED + 1, 2.0, alpha=1.0, gamma=math.pi, jobs=1, progress=False).to_dict()
    b = run_montecarlo(40, SEED + 1, 2.0, alpha=1.0, gamma=math.pi, jobs=2, progress=False).to_dict()
    a.pop("elapsed_s")
    b.pop("elapsed_s")
    assert a == b  # floats compared with ==: bit for bit


def test_same_seed_same_report_and_different_seed_different_states():
    runs = [run_montecarlo(25, s, 2.0, alpha=2.0, gamma=0.0, progress=False) for s in (7, 7, 8)]
    d = [r.to_dict() for r in runs]
    for x in d:
        x.pop("elapsed_s")
    assert d[0] == d[1]
    assert d[0]["reach_time"] != d[2]["reach_time"]
    assert not np.array_equal(draw_states(25, 7, 2.0), draw_states(25, 8, 2.0))
    assert np.array_equal(draw_states(25, 7, 2.0), np.random.default_rng(7).uniform(-2.0, 2.0, (25, 5)))


def _rerun(cmd: str, capsys) -> tuple[int, dict]:
    """Run a rerun command line through the CLI entry point (JSON output)."""
    argv = shlex.split(cmd)
    assert argv[:2] == ["crosschain", "simulate"]
    capsys.readouterr()
    rc = cli.main([*argv[1:], "--json"])
    return rc, json.loads(capsys.readouterr().out)


def test_tiny_t_max_fails_cleanly_and_reports_a_rerun(capsys):
    rep = run_montecarlo(6, SEED, 2.0, t_max=1e-3, progress=False)
    assert rep.success_rate == 0.0
    assert len(rep.failures) == 6
    states = draw_states(6, SEED, 2.0)
    for fl, x in zip(rep.failures, states, strict=True):
        assert "not reached" in fl["reason"]
        assert fl["x0"] == x.tolist()
        rc, out = _rerun(fl["rerun"], capsys)
        assert rc == 1 and out["reached"] is False  # the rerun fails the same way
        assert out["x0"] == x.tolist()  # full-precision floats: bit for bit
        assert (out["alpha"], out["gamma"], out["method"]) == (1.0, math.pi, "hybrid")
    assert math.isnan(rep.reach_time["median"])
    assert rep.to_dict()["reach_time"]["median"] is None  # JSON-ready


def test_run_one_records_not_reached():
    res = run_one(crosschain.PAPER_X0, alpha=1.0, gamma=math.pi, method="hybrid", dt=1e-3, t_max=0.5)
    assert not res.ok and not res.reached
    assert math.isnan(res.t_final)
    assert res.final_error > 1.0  # still far from the origin after 0.5 s


def test_rerun_reproduces_the_run(capsys):
    """The rerun command of a state simulates the same trajectory (full-precision floats)."""
    x = draw_states(1, SEED, 10.0)[0]
    rc, out = _rerun(rerun_command(x, 0.5, 0.0, "hybrid", 1e3, 1e-3), capsys)
    b = crosschain.simulate(x, alpha=0.5, gamma=0.0, method="hybrid", dt=1e-3, t_max=1e3, dense=False)
    assert rc == 0 and b.reached
    assert out["t_final"] == b.t_final
    assert out["x_final"] == b.x_final.tolist()
    assert out["n_switches"] == b.n_switches


def test_rerun_reproduces_a_forced_plan(capsys):
    x = draw_states(1, SEED + 1, 2.0)[0]
    res = run_one(x, alpha=1.0, gamma=math.pi, method="hybrid", dt=1e-3, t_max=100.0, direction=-1, d2_point=1)
    rc, out = _rerun(rerun_command(x, 1.0, math.pi, "hybrid", 100.0, 1e-3, -1, 1), capsys)
    assert rc == 0 and res.ok
    assert (out["direction"], out["d2_point"], out["t_final"]) == (-1, 1, res.t_final)


def test_success_criterion():
    """max|x_final| <= min(1e-6 max(1, s)^3, 1e-3 s), s = max|x0|: one bound for every method."""
    x0 = np.array([2.0, -1.0, 0.5, 3.0, -2.0])  # s = 3: min(2.7e-5, 3e-3)
    tol = final_tolerance(x0)
    assert tol == min(ABS_TOL * 27.0, REL_TOL * 3.0) == ABS_TOL * 27.0
    assert succeeded(x0, np.full(5, 0.99 * tol))
    assert not succeeded(x0, np.array([0.0, 0, 0, 1.01 * tol, 0]))
    big = np.array([1e4, 0.0, 0.0, 0.0, 0.0])  # s^3 1e12: the relative bound 1e-3 s = 10 is the smaller
    assert final_tolerance(big) == REL_TOL * 1e4
    assert final_tolerance(np.zeros(5)) == 0.0 and succeeded(np.zeros(5), np.zeros(5))


SCALES = [1e-9, 1e-6, 1e-3, 1.0, 1e3, 1e6, 1e9, 1e30]


@pytest.mark.parametrize("scale", SCALES)
def test_a_state_that_did_not_move_never_succeeds(scale):
    """succeeded(x0, x0) is False for every x0 != 0 (it was True for ||x0|| >= 1e6: float rounding)."""
    X = np.random.default_rng(11).uniform(-1, 1, (500, 5)) * scale
    X[:5] = np.eye(5) * scale  # one coordinate only
    assert not any(succeeded(x, x) for x in X)
    assert not any(succeeded(x, 0.5 * x) for x in X)  # halfway is not there either


@pytest.mark.parametrize("method", ["hybrid", "sampled"])
def test_a_run_that_did_not_move_fails_for_both_methods(method):
    """A run stopped before it could move (t_max far below one phase) is neither reached nor ok."""
    for x in draw_states(4, 3, 2.0):
        res = run_one(x, method=method, dt=1e-3, t_max=1e-3)
        assert not res.reached and not res.ok
        assert res.final_error > final_tolerance(x)


def test_reached_is_the_criterion():
    """run_one's ok and simulate's reached agree, and the rerun reaches at the same tolerance."""
    for x in draw_states(10, 4, 2.0):
        res = run_one(x)
        tr = crosschain.simulate(x, tol=final_tolerance(x), dense=False)
        assert res.ok == tr.reached == succeeded(x, tr.x_final)
        assert res.ok


def test_states_beyond_double_precision_fail_honestly():
    """From (-1e8, 0, 0, 0, 0) the run 'reached' with max|x| = 8.6e8 once: now rejected; the
    largest steerable size still succeeds."""
    res = run_one([-1e8, 0.0, 0.0, 0.0, 0.0], t_max=1e12)
    assert not res.ok and "homogeneous size" in res.reason
    for x in ([-1e5, 0.0, 0.0, 0.0, 0.0], [-1e4, 1e4, 0.0, 0.0, 0.0]):
        res = run_one(x, t_max=1e12)
        assert res.ok, res.reason


def test_default_t_max_grows_with_the_box():
    assert default_t_max(10.0) > default_t_max(2.0) >= 1e4
    assert default_t_max(2.0, "sampled") < default_t_max(2.0)


def test_report_text_shows_the_numbers():
    rep = run_montecarlo(5, 1, 2.0, progress=False)
    text = report_text(rep)
    assert "5/5" in text and f"{rep.reach_time['median']:.3f}" in text
    failed = run_montecarlo(2, 1, 2.0, t_max=1e-3, progress=False)
    assert "rerun: crosschain simulate --x0" in report_text(failed)



def test_sampled_runs_meet_the_criterion():
    rep = run_montecarlo(4, 1, 1.0, alpha=2.0, gamma=0.0, method="sampled", dt=1e-2, progress=False)
    assert rep.success_rate == 1.0, _failures(rep)
    assert rep.method == "sampled" and "--dt 0.01" in rerun_command(X_SAMPLED, 2.0, 0.0, "sampled", 1.0, 1e-2)


X_SAMPLED = [4.149911346743547, -9.976006328263427, 0.067279311073289, -1.2666589564869462, -5.934943277708705]


def test_sampled_run_steers_z_for_a_large_loop():
    """Found by a sampled spot check: with a drift allowance of O(dt r^3) the z tolerance was ~5
    at r = 10.8, so the law took |z1| = 4.6, |z2| = 3.4 for 0 and went straight to Case 2."""
    res = run_one(X_SAMPLED, alpha=0.5, gamma=0.0, method="sampled", dt=1e-3, t_max=1100.0)
    assert res.ok, res.reason
    assert res.final_error < 1.0  # z is steered: x4, x5 of x0 were 1.3 and 5.9


# --------------------------------------------------------------------------- special states


@pytest.mark.parametrize(("gamma", "alpha"), GRID, ids=GRID_IDS)
def test_special_states_reach_the_origin(gamma, alpha):
    results = run_special(alpha=alpha, gamma=gamma)
    bad = [f"{r.name}: {r.reason}\n  {r.rerun}" for r in results if not r.ok]
    assert not bad, "\n".join(bad)
    assert max(r.n_switches for r in results) <= MAX_SWITCHES
    assert [r.name for r in results] == [n for n, _ in special_states(alpha=alpha, gamma=gamma)]


@pytest.mark.parametrize("gamma", [0.0, math.pi])
def test_special_states_lie_on_their_sets(gamma):
    """Each named state is what its name says (so the test above covers those sets)."""
    gc = 0.0 if gamma == 0.0 else -math.pi
    states = dict(special_states(alpha=1.0, gamma=gamma))
    assert len(states) == len(special_states())  # names are unique
    for name, x in states.items():
        xi = crosschain.to_xi(x, 1.0, gamma)
        if name.startswith("D"):
            assert x[0] == 0 and x[2] == 0 and (x[3], x[4]) != (0, 0)
        if name.startswith("x1 = x2 = 0"):
            assert x[0] == x[1] == 0
            assert crosschain.prerotation_angle(x) == 0.0
        if name.startswith("zeta = 0"):
            assert x[2] == -x[0] * x[1]
        if name.startswith("r = 1e-8"):
            assert_allclose(xi[0], 1e-8, rtol=1e-6)  # r recovered from the cubic (21) near its double root
        if name.startswith("sigma1"):
            assert x[0] == x[2] == x[3] == x[4] == 0 and x[1] != 0
        if name.startswith("sigma2"):
            assert_allclose(xi[2], gc, atol=1e-12)  # phi = gamma (angle, O(1))
            assert_allclose(xi[3:], 0, atol=1e-12)  # z = 0 (values of size r^3 < 1)
        if name.startswith("z1 = 0"):
            # at the far end phi = gamma +- pi is the branch cut: z1 there is 0 on one side and
            # -+3 pi alpha r^3 on the other (x4 jumps by the half loop (16)); r^3 < 1 here
            jump = 3 * math.pi * xi[0] ** 3
            assert min(abs(xi[3]), abs(abs(xi[3]) - jump)) <= 1e-12
            assert abs(xi[4]) > 0.1
        if name.startswith("size 1e3"):
            assert_allclose(np.linalg.norm(x), 1e3, rtol=1e-15)
    assert not np.any(states["origin"])


def test_special_states_scale_by_the_dilation():
    lam = 0.1
    for (n1, x1), (n2, x2) in zip(special_states(), special_states(lam), strict=True):
        assert n1 == n2
        assert_allclose(x2, x1 * lam ** np.array([1, 1, 2, 3, 3]), rtol=1e-15)


# --------------------------------------------------------------------------- arguments


@pytest.mark.parametrize(("kw", "value"), [
    ("n", 0), ("n", 2.5), ("n", True), ("seed", -1), ("seed", "1"), ("box", 0.0), ("box", math.nan),
    ("alpha", -1.0), ("gamma", 1.0), ("method", "euler"), ("jobs", 0), ("progress", "yes"),
    ("t_max", 0.0), ("t_max", math.inf), ("dt", -1e-3)])
def test_run_montecarlo_rejects_bad_arguments(kw, value):
    args = {"n": 3, "seed": 0, "box": 1.0, "progress": False, kw: value}
    with pytest.raises(ValueError, match=kw):
        run_montecarlo(**args)


def test_run_suite_and_special_reject_bad_arguments():
    with pytest.raises(ValueError, match="name"):
        run_suite("medium")
    with pytest.raises(ValueError, match="jobs"):
        run_suite("small", jobs=0)
    with pytest.raises(ValueError, match="scale"):
        special_states(-1.0)
    with pytest.raises(ValueError, match="gamma"):
        run_special(alpha=1.0, gamma=2.0)
    with pytest.raises(ValueError, match="report"):
        report_text({"n": 1})


def test_small_suite():  # ~1,200 hybrid runs, ~9 s on 2 cores
    reps = run_suite("small", jobs=2, progress=False)
    assert [(r.box, r.gamma, r.alpha) for r in reps[:12]] == [
        (b, g, a) for b in (2.0, 10.0) for g in (0.0, math.pi) for a in (0.5, 1.0, 2.0)]
    assert [r.n for r in reps] == [100] * 6 + [20] * 6 + [20] * 16
    # then every forced plan (direction, d2_point) at alpha = 1 for both gammas
    assert [(r.direction, r.d2_point, r.gamma, r.alpha) for r in reps[12:]] == [
        (dr, d2, g, 1.0) for dr in (0, 1, -1) for d2 in (0, 1, -1) if (dr, d2) != (0, 0) for g in (0.0, math.pi)]
    assert all(r.success_rate == 1.0 for r in reps), "\n".join(_failures(r) for r in reps)


@pytest.mark.parametrize("t_max", [1e4, 3.0])
def test_batch_runner_is_run_one_field_for_field(t_max):
    """Hybrid Monte-Carlo runs go through the closed-form batch engine: every RunResult is the
    one run_one (simulate, one state) gives, bit for bit, also for runs cut by t_max."""
    from crosschain.montecarlo._batch import run_closed

    states = draw_states(40, SEED + 3, 2.0)
    for gamma, alpha, plan in ((math.pi, 1.0, (0, 0)), (0.0, 0.5, (1, -1))):
        design = crosschain.Design(alpha=alpha, gamma=gamma, direction=plan[0], d2_point=plan[1])
        batch = run_closed(states, design, 1e-3, t_max)
        for x0, b in zip(states, batch, strict=True):
            one = run_one(x0, design=design, t_max=t_max)
            assert b == one or (math.isnan(one.t_final) and {**b.__dict__, "t_final": 0} == {**one.__dict__,
                                                                                                "t_final": 0})
