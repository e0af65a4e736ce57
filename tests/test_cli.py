"""The command-line interface: Section IV reproduction, simulate, montecarlo dispatch, figures, bad input."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import crosschain
from crosschain import cli, paper
from crosschain.cli import _commands
from crosschain.tuning import tune

from conftest import PAPER_ORDER, ROOT

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    status = cli.main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def _subprocess(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "crosschain", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def paper_traj():
    return crosschain.simulate(crosschain.PAPER_X0, alpha=1.0, gamma=math.pi)


# ------------------------------------------------------------------ paper


def test_paper_json_reaches_origin_with_the_papers_events(capsys):
    status, out, err = _run(capsys, "paper", "--json", "--no-plots")
    assert status == 0, err
    data = json.loads(out)
    assert data["reached"] is True
    # the hybrid simulator propagates each phase exactly: only rounding is left
    assert np.linalg.norm(data["x_final"]) < 1e-9
    assert [e["name"] for e in data["events"]] == PAPER_ORDER
    assert data["n_switches"] == len(data["events"])
    times = [e["t"] for e in data["events"]]
    assert times == sorted(times)
    assert data["t_final"] == pytest.approx(times[-1], abs=0.0)  # the last event is the arrival
    assert [e["t"] for e in data["paper_events"]] == list(crosschain.PAPER_EVENT_TIMES)
    assert [e["name"] for e in data["paper_events"]] == PAPER_ORDER
    assert data["figures"] == []
    # every note was computed (none is the placeholder of a missing event)
    assert sorted(data["notes"]) == list("abcdefg")
    assert not any(v.startswith("n/a") for v in data["notes"].values())


def test_paper_timeline_numbers_follow_from_the_derived_dynamics(paper_traj):
    tl = paper.paper_timeline(paper_traj)
    f = tl.facts
    rows = {r.name: r for r in tl.rows}
    assert [r.name for r in tl.rows] == PAPER_ORDER
    for row, tp in zip(tl.rows, crosschain.PAPER_EVENT_TIMES, strict=True):
        assert row.t_paper == tp
        assert row.diff == pytest.approx(row.t - tp, abs=1e-12)
    # hybrid phases are exact, so the durations agree with the closed forms to rounding (1e-9)
    tol = {"rtol": 0, "atol": 1e-9}
    # (a) the far end phi = 0 is |phi0| away at |phi_dot| = 1
    assert_allclose(rows[PAPER_ORDER[0]].phase, abs(f["phi_D1"] - f["phi0"]), **tol)
    # (b) z1 = 0 exactly where r^3 = 2 |x4bar| / (3 pi alpha), reached at unit radial speed
    assert_allclose(f["r_z1"], f["r_star"], **tol)
    assert_allclose(rows["z1 = 0"].phase, f["r0"] - f["r_star"], **tol)
    # (c), (e) quarter turns of phi at unit speed
    assert_allclose(rows["D2 reached"].phase, math.pi / 2, **tol)
    assert_allclose(rows["phi = gamma (sigma2)"].phase, math.pi / 2, **tol)
    # (d) z2 at D2 falls at (16/3) alpha^2 r^2 (ERRATA, III-D Case 3, D2)
    assert_allclose(f["z2_rate"], 16 / 3 * f["r_star"] ** 2, rtol=1e-12)
    assert_allclose(rows["z2 = 0"].phase, abs(f["z2_D2"]) / f["z2_rate"], **tol)
    # (f) Case 2 takes r* at unit speed
    assert_allclose(rows["r = 0 (sigma1)"].phase, f["r_star"], **tol)
    # (g) d moved at -(4/3) alpha during the z2 phase; Case 1 then takes |d| at unit speed
    assert_allclose(f["d_rate"], -4 / 3, rtol=1e-12)
    assert_allclose(f["d_z2"], f["d_D2"] - 4 / 3 * rows["z2 = 0"].phase, **tol)
    assert_allclose(rows["origin reached"].phase, abs(f["d_z2"]), **tol)
    p_z2 = crosschain.PAPER_EVENT_TIMES[3] - crosschain.PAPER_EVENT_TIMES[2]
    assert_allclose(f["d_paper"], f["d_D2"] - 4 / 3 * p_z2, rtol=1e-12)


def test_paper_table_lists_each_event_beside_the_papers_time(capsys):
    status, out, err = _run(capsys, "paper", "--no-plots")
    assert status == 0, err
    lines = out.splitlines()
    for name, tp in zip(PAPER_ORDER, crosschain.PAPER_EVENT_TIMES, strict=True):
        row = [ln for ln in lines if ln.startswith(f"  {name} ")]  # table rows are indented
        assert len(row) == 1, name
        assert f" {tp:.1f} " in row[0]
    for key in "abcdefg":
        assert any(ln.startswith(f"({key}) ") for ln in lines), key
    assert "n/a" not in out


def test_paper_timeline_of_the_sampled_run_uses_its_measured_rates():
    """The sampled run records no mu (zeros): the notes take the rates the run shows, not 0 (which
    divided by zero) and not an assumed 1: they agree with the hybrid's unit rates to O(dt)."""
    traj = paper.paper_run(method="sampled", dt=1e-3)
    assert traj.reached and not traj.mu.any()
    f = paper.paper_timeline(traj).facts
    # r and d move at |mu1| = 1 and (4/3) alpha |mu1| in the digital phases too, up to the
    # sample that ends each phase (dt = 1e-3 over phases of ~0.6 s and ~0.5 s: 1e-2 relative)
    assert f["phi_speed"] == pytest.approx(1.0, rel=1e-2)
    assert f["d_rate"] == pytest.approx(-4 / 3, rel=1e-2)


def test_paper_timeline_marks_a_missing_event():
    # a run that stops before the origin: the paper's later events get no run time and an n/a note
    traj = crosschain.simulate(crosschain.PAPER_X0, t_max=2.0)
    assert not traj.reached
    tl = paper.paper_timeline(traj)
    missing = [r for r in tl.rows if r.t is None]
    assert [r.name for r in missing] == PAPER_ORDER[2:]
    assert all(r.diff is None for r in missing)
    assert tl.notes["g"].startswith("n/a") and not tl.notes["b"].startswith("n/a")


def test_paper_writes_the_figures(capsys, tmp_path):
    import matplotlib.image
    from PIL import Image

    from crosschain.plots import ANIMATION, EXTRA_FIGURES

    out_dir = tmp_path / "figs"
    status, out, err = _run(capsys, "paper", "--json", "--out", str(out_dir))
    assert status == 0, err
    names = ["fig6_projections.png", "fig7_r_d_phi.png", "fig8_z.png", "fig9_mu.png", *EXTRA_FIGURES]
    assert json.loads(out)["figures"] == [str(out_dir / n) for n in [*names, ANIMATION]]
    with Image.open(out_dir / ANIMATION) as gif:
        assert gif.format == "GIF" and gif.n_frames > 1
    for n in names:
        path = out_dir / n
        data = path.read_bytes()
        assert data[:8] == PNG_SIGNATURE, n
        img = matplotlib.image.imread(path)
        assert img.ndim == 3 and min(img.shape[:2]) > 200, n
        assert float(np.std(img)) > 0.01, f"{n} is blank"


def test_trajectory_xi_has_no_branch_jumps(paper_traj):
    # the far end of D1 sits on the branch cut of to_xi: the plotted phi and z1 must stay continuous there
    from crosschain.plots import trajectory_xi

    xi = trajectory_xi(paper_traj)
    far = paper_traj.mode == 3
    assert far.sum() > 10
    phi = xi[:, 2][~np.isnan(xi[:, 2])]
    assert np.max(np.abs(np.diff(phi))) < 0.1  # dt = 1e-3 at |phi_dot| <= 1, far below a 2 pi jump
    z1 = xi[far, 3]
    assert np.all(np.diff(z1) > 0)  # z1 < 0 rises monotonically to 0 at the far end
    # z1 at the end of the far-end phase is the z1 = 0 event
    i = np.searchsorted(paper_traj.t, paper_traj.events[1][0])
    assert abs(xi[i, 3]) < 1e-9


# ------------------------------------------------------------------ simulate


def test_simulate_json_matches_the_library(capsys):
    rng = np.random.default_rng(7)
    x0 = rng.uniform(-1.0, 1.0, 5)
    text = ",".join(repr(float(v)) for v in x0)
    status, out, err = _run(capsys, "simulate", "--x0", text, "--gamma", "0", "--alpha", "0.5", "--json")
    assert status == 0, err
    data = json.loads(out)
    ref = crosschain.simulate(x0, alpha=0.5, gamma=0.0)
    assert data["reached"] is True and ref.reached
    assert_allclose(data["x0"], x0, rtol=0, atol=0)
    assert data["t_final"] == ref.t_final
    assert [(e["t"], e["name"]) for e in data["events"]] == ref.events
    assert np.linalg.norm(data["x_final"]) < 1e-9  # exact phases: rounding only
    assert data["gamma"] == 0.0 and data["alpha"] == 0.5


def test_simulate_table_and_negative_first_component(capsys):
    # "--x0 -1.5,..." must not be read as an option
    status, out, err = _run(capsys, "simulate", "--x0", "-1.5,-0.1,-2.55,-1.58,3.12")
    assert status == 0, err
    assert "origin reached" in out and "t_final =" in out
    ref = crosschain.simulate(crosschain.PAPER_X0)
    assert f"t_final = {ref.t_final:.6f} s" in out


def test_simulate_not_reached_exits_1(capsys):
    status, out, _err = _run(capsys, "simulate", "--x0", "1,0.5,0.2,0.3,0.1", "--t-max", "0.01", "--json")
    assert status == 1
    data = json.loads(out)
    assert data["reached"] is False and data["t_final"] is None


def test_version_is_the_packages(capsys):
    status, out, err = _run(capsys, "--version")
    assert (status, out.strip(), err) == (0, f"crosschain {crosschain.__version__}", "")


def test_default_t_max_follows_the_size_of_x0_and_the_limit_is_named(capsys):
    """(100, ..., 100) needs ~160 s: a fixed limit of 100 s stops it, and says which limit did."""
    x0 = "100,100,100,100,100"
    status, out, err = _run(capsys, "simulate", "--x0", x0, "--t-max", "100")
    assert status == 1, err
    assert "NOT reached: stopped by the time limit --t-max = 100 s" in out and "; 1 mode change\n" in out
    assert "t_final = -" not in out and "1 switches" not in out
    status, out, err = _run(capsys, "simulate", "--x0", x0, "--json")
    data = json.loads(out)
    assert status == 0 and data["reached"], err
    size = 100.0  # homogeneous size of x0: max(100, 100^(1/2), 100^(1/3))
    assert data["t_max"] == 1e4 * (1 + size) and data["t_final"] > 100.0


def test_reached_names_its_tolerance_and_tol_reaches_simulate(capsys):
    x0 = "0.3,-0.2,0.1,0.05,-0.4"
    status, out, err = _run(capsys, "simulate", "--x0", x0)
    assert status == 0 and "<= tol = 1e-06" in out, err
    status, out, err = _run(capsys, "simulate", "--x0", x0, "--tol", "1e-4", "--json")
    assert status == 0 and json.loads(out)["tol"] == 1e-4, err


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_simulate_out_writes_the_trajectory(capsys, tmp_path, suffix):
    x0 = (0.4, 0.3, -0.2, 0.1, 0.05)
    path = tmp_path / f"traj{suffix}"
    status, out, err = _run(capsys, "simulate", "--x0", ",".join(map(repr, x0)), "--out", str(path))
    assert status == 0 and f"trajectory: {path}" in out, err
    ref = crosschain.simulate(x0, t_max=crosschain.montecarlo.state_t_max(x0))
    if suffix == ".csv":
        lines = path.read_text().splitlines()
        assert lines[0] == "t,x1,x2,x3,x4,x5,u1,u2,mode"
        meta = dict(ln[2:].split(": ", 1) for ln in lines if ln.startswith("# "))
        meta = {k: json.loads(v) for k, v in meta.items()}
        table = np.loadtxt(path, delimiter=",", skiprows=1)  # the comment lines are skipped
        assert np.genfromtxt(path, delimiter=",", names=True).dtype.names == tuple(lines[0].split(","))
        t, x, u, mode = table[:, 0], table[:, 1:6], table[:, 6:8], table[:, 8]
    elif suffix == ".json":
        doc = json.loads(path.read_text())
        meta, t, x, u, mode = doc["meta"], *(np.array(doc[k]) for k in ("t", "x", "u", "mode"))
    else:
        with np.load(path) as doc:
            meta, t, x, u, mode = json.loads(str(doc["meta"])), doc["t"], doc["x"], doc["u"], doc["mode"]
    # repr floats in CSV and JSON: the library's run to the bit
    for got, want in ((t, ref.t), (x, ref.x), (u, ref.u), (mode, ref.mode)):
        np.testing.assert_array_equal(got, want)
    assert meta["reached"] is True and meta["tol"] == 1e-6 and meta["mode_names"]["5"] == "TRAVEL"


def test_sphere_out_writes_the_plan_and_the_text_counts_as_the_api(capsys, tmp_path):
    q0 = (0.05, -0.04, 0.9950, 0.0998, 0.0, 0.0)
    path = tmp_path / "plan.csv"
    status, out, err = _run(capsys, "sphere", "--q0", ",".join(map(str, q0)), "--out", str(path))
    assert status == 0, err
    from crosschain.systems import RollingSphere

    ref = crosschain.steer(RollingSphere(radius=1.0), q0, [0, 0, 1, 0, 0, 0])
    assert f"{ref.iterations} local iteration{'' if ref.iterations == 1 else 's'}\n" in out
    assert out.count("  local ") == ref.iterations  # one row per local iteration, numbered as the API counts
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0], ref.t)
    np.testing.assert_array_equal(table[:-1, 1:3], ref.u)  # u[k] held on [t[k], t[k+1])
    np.testing.assert_array_equal(table[-1, 1:3], [0.0, 0.0])
    np.testing.assert_array_equal(table[:, 3:], ref.q)
    status, out, err = _run(capsys, "sphere", "--q0", ",".join(map(str, q0)), "--json")
    plan = json.loads(out)["plan"]
    np.testing.assert_array_equal(plan["t"], ref.t)
    np.testing.assert_array_equal(plan["u"], ref.u)


def test_simulate_plot_writes_a_png(capsys, tmp_path):
    path = tmp_path / "sub" / "summary.png"
    status, _out, err = _run(capsys, "simulate", "--x0", "0.3,-0.2,0.1,0.05,-0.04", "--method", "sampled",
                             "--dt", "0.005", "--plot", str(path))
    # exit 1 (not reached within tol = 1e-6) until the DigitalController replaces the mode-holding
    # sampled realisation, which ends O(dt) from the origin (the controller is done once max|x_i| <= tol is measured)
    assert status == 0, err
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 1000


def test_simulate_no_prerotate_is_passed_on(capsys):
    x0 = "0.4,0.3,-0.2,0.1,0.05"
    _s, out_rot, _e = _run(capsys, "simulate", "--x0", x0, "--json")
    _s, out_raw, _e = _run(capsys, "simulate", "--x0", x0, "--json", "--no-prerotate")
    assert json.loads(out_rot)["theta"] == pytest.approx(math.atan2(0.3, 0.4), abs=1e-15)
    assert json.loads(out_raw)["theta"] == 0.0


def test_simulate_plan_is_passed_on(capsys):
    x0 = (0.4, 0.3, -0.2, 0.1, 0.05)
    text = ",".join(map(str, x0))
    status, out, err = _run(capsys, "simulate", "--x0", text, "--json", "--direction", "-1", "--d2-point", "1")
    assert status == 0, err
    data = json.loads(out)
    ref = crosschain.simulate(x0, direction=-1, d2_point=1)
    assert (data["direction"], data["d2_point"], data["t_final"]) == (-1, 1, ref.t_final)
    assert data["t_final"] != crosschain.simulate(x0).t_final  # the plan really changed the run


def test_simulate_tuned_runs_the_design_tune_chooses(capsys, monkeypatch):
    """--tuned [time|normalized]: the objective reaches tune, and tune's design reaches simulate."""
    import crosschain.tuning

    seen: list = []
    chosen = crosschain.Design(alpha=0.5, gamma=0.0, theta=0.3, direction=-1, d2_point=1)

    def fake_tune(x0, **kwargs):
        seen.append(kwargs["objective"])
        return types.SimpleNamespace(design=chosen)

    monkeypatch.setattr(crosschain.tuning, "tune", fake_tune)
    x0 = (0.4, 0.3, -0.2, 0.1, 0.05)
    ref = crosschain.simulate(x0, design=chosen)
    for extra, objective in ((["--tuned"], "time"), (["--tuned", "normalized"], "normalized")):
        status, out, err = _run(capsys, "simulate", "--x0", ",".join(map(str, x0)), "--json", *extra)
        assert status == 0, err
        data = json.loads(out)
        assert seen[-1] == objective
        assert (data["alpha"], data["gamma"], data["theta"], data["direction"], data["d2_point"]) == (
            0.5, 0.0, 0.3, -1, 1)
        assert data["t_final"] == ref.t_final
    status, _out, _err = _run(capsys, "simulate", "--x0", ",".join(map(str, x0)), "--json")
    assert status == 0 and len(seen) == 2  # without --tuned, no search


@pytest.mark.slow  # two per-state searches (~140 simulations each)
def test_simulate_tuned_is_the_librarys_tuned_run(capsys):
    x0 = (0.4, 0.3, -0.2, 0.1, 0.05)
    text = ",".join(map(str, x0))
    status, out, err = _run(capsys, "simulate", "--x0", text, "--json", "--tuned")
    assert status == 0, err
    data = json.loads(out)
    ref = crosschain.simulate(x0, design=tune(x0).design)
    assert (data["alpha"], data["gamma"], data["theta"], data["t_final"]) == (ref.alpha, ref.gamma, ref.theta,
                                                                              ref.t_final)
    status, out, err = _run(capsys, "simulate", "--x0", text, "--json", "--tuned", "normalized")
    assert status == 0, err
    data = json.loads(out)
    ref = crosschain.simulate(x0, design=tune(x0, objective="normalized").design)
    assert (data["alpha"], data["gamma"], data["theta"], data["t_final"], data["u_peak"]) == (
        ref.alpha, ref.gamma, ref.theta, ref.t_final, ref.u_peak)


# ------------------------------------------------------------------ montecarlo dispatch


class _Report:
    def __init__(self, rate: float, tag: str) -> None:
        self.success_rate = rate
        self.tag = tag

    def to_dict(self) -> dict:
        return {"tag": self.tag, "success_rate": self.success_rate}


@pytest.fixture
def fake_montecarlo(monkeypatch):
    calls: list = []
    mod = types.ModuleType("crosschain.montecarlo")
    mod.rate = 1.0

    def run_montecarlo(n, seed, box, *, design, method="hybrid", jobs=1, progress=True, scheduler=None, dt=1e-3):
        d = design  # the CLI builds the Design (theta None: (34) at each state)
        assert d.theta is None
        calls.append(("run", n, seed, box, d.alpha, float(d.gamma), method, jobs, d.direction, d.d2_point)
                     + ((scheduler,) if scheduler is not None else ()) + ((dt,) if dt != 1e-3 else ())
                     + (("unit_input",) if d.unit_input else ()))
        return _Report(mod.rate, "single")

    def run_suite(name, jobs, progress, scheduler=None):
        calls.append(("suite", name, jobs) + ((scheduler,) if scheduler is not None else ()))
        return [_Report(1.0, "a"), _Report(mod.rate, "b")]

    mod.run_montecarlo, mod.run_suite = run_montecarlo, run_suite
    mod.report_text = lambda rep: f"report {rep.tag}: {rep.success_rate:.0%}"
    mod.calls = calls
    monkeypatch.setitem(sys.modules, "crosschain.montecarlo", mod)
    return mod


def test_montecarlo_passes_its_arguments(capsys, fake_montecarlo):
    status, out, _err = _run(capsys, "montecarlo", "--n", "12", "--seed", "3", "--box", "0.5", "--alpha", "2",
                             "--gamma", "0", "--method", "sampled", "--jobs", "2", "--direction", "-1",
                             "--d2-point", "1")
    assert status == 0
    assert fake_montecarlo.calls == [("run", 12, 3, 0.5, 2.0, 0.0, "sampled", 2, -1, 1)]
    assert out.strip() == "report single: 100%"
    status, out, _err = _run(capsys, "montecarlo", "--n", "4", "--method", "sampled", "--dt", "0.01")
    assert status == 0
    assert fake_montecarlo.calls[-1] == ("run", 4, 0, 1.0, 1.0, math.pi, "sampled", 1, 0, 0, 0.01)
    status, out, _err = _run(capsys, "montecarlo", "--n", "4", "--scheduler", "tcp://10.0.0.1:8786")
    assert status == 0
    assert fake_montecarlo.calls[-1] == ("run", 4, 0, 1.0, 1.0, math.pi, "hybrid", 1, 0, 0, "tcp://10.0.0.1:8786")
    status, out, _err = _run(capsys, "montecarlo", "--n", "4", "--unit-input")
    assert status == 0
    assert fake_montecarlo.calls[-1] == ("run", 4, 0, 1.0, 1.0, math.pi, "hybrid", 1, 0, 0, "unit_input")
    status, out, _err = _run(capsys, "montecarlo", "--suite", "small", "--scheduler", "tcp://10.0.0.1:8786")
    assert fake_montecarlo.calls[-1] == ("suite", "small", 1, "tcp://10.0.0.1:8786")


def test_montecarlo_exit_status_follows_success_rate(capsys, fake_montecarlo):
    fake_montecarlo.rate = 0.99
    status, out, _err = _run(capsys, "montecarlo", "--n", "5", "--seed", "0", "--box", "1", "--json")
    assert status == 1
    assert json.loads(out) == {"tag": "single", "success_rate": 0.99}
    status, out, _err = _run(capsys, "montecarlo", "--suite", "small", "--json")
    assert status == 1
    assert [r["tag"] for r in json.loads(out)["reports"]] == ["a", "b"]
    fake_montecarlo.rate = 1.0
    status, _out, _err = _run(capsys, "montecarlo", "--suite", "full", "--jobs", "2")
    assert status == 0
    assert fake_montecarlo.calls[-1] == ("suite", "full", 2)


def test_montecarlo_n_is_bounded_with_one_line(capsys, fake_montecarlo):
    """--n above the documented maximum: exit 2 with one line, before anything is allocated."""
    status, out, err = _run(capsys, "montecarlo", "--n", "1000000000000")
    assert status == 2 and out == "" and fake_montecarlo.calls == []
    assert err.count("\n") == 1 and "--n: must be <= 1,000,000" in err
    status, _out, err = _run(capsys, "montecarlo", "--n", str(cli.MAX_N), "--seed", "0")
    assert status == 0, err  # the maximum itself is accepted and passed on
    assert fake_montecarlo.calls == [("run", cli.MAX_N, 0, 1.0, 1.0, math.pi, "hybrid", 1, 0, 0)]


def test_out_of_memory_is_one_line_and_status_2(capsys, fake_montecarlo):
    def no_memory(*args, **kwargs):
        raise MemoryError

    fake_montecarlo.run_montecarlo = no_memory
    status, out, err = _run(capsys, "montecarlo", "--n", "1000")
    assert (status, out) == (2, "")
    assert err == ("crosschain: error: out of memory: ask for less (a smaller --n, a larger --dt or a shorter "
                   "--t-max)\n")


def test_box_help_says_uniform_in_the_box_and_the_states_are():
    sub = cli._args._subparsers(cli.build_parser())["montecarlo"]
    text = " ".join(sub.format_help().split())
    assert "drawn uniformly from the box [-B, B]^5" in text
    from crosschain.montecarlo import draw_states

    x = draw_states(4000, 3, 2.5)
    # uniform in [-2.5, 2.5]^5: inside, and each coordinate fills it (4000 draws: the extremes are
    # within 2.5 * 5/4000 of the faces except with probability ~e^-5 per face)
    assert np.all(np.abs(x) <= 2.5)
    assert np.all(x.max(axis=0) > 2.45) and np.all(x.min(axis=0) < -2.45)
    assert_allclose(x.mean(axis=0), 0.0, atol=0.15)  # 4 standard errors of the mean (2.5/sqrt(3*4000))


# ------------------------------------------------------------------ bad input

BAD = [
    ["simulate", "--x0", "a,1,2,3,4"],
    ["simulate", "--x0", "1,2,3"],
    ["simulate", "--x0", "1,2,3,4,5,6"],
    ["simulate", "--x0", "nan,1,2,3,4"],
    ["simulate", "--x0", "1,inf,2,3,4"],
    ["simulate", "--x0", "1,1,1,1,1", "--alpha", "0"],
    ["simulate", "--x0", "1,1,1,1,1", "--alpha", "-2"],
    ["simulate", "--x0", "1,1,1,1,1", "--alpha", "nan"],
    ["simulate", "--x0", "1,1,1,1,1", "--gamma", "1"],
    ["simulate", "--x0", "1,1,1,1,1", "--gamma", "2pi"],
    ["simulate", "--x0", "1,1,1,1,1", "--method", "rk4"],
    ["simulate", "--x0", "1,1,1,1,1", "--dt", "0"],
    ["simulate", "--x0", "1,1,1,1,1", "--dt", "-1e-3"],
    ["simulate", "--x0", "1,1,1,1,1", "--t-max", "0"],
    ["simulate", "--x0", "1,1,1,1,1", "--t-max", "-5"],
    ["simulate", "--x0", "1,1,1,1,1", "--direction", "2"],
    ["simulate", "--x0", "1,1,1,1,1", "--direction", "0.5"],
    ["simulate", "--x0", "1,1,1,1,1", "--d2-point", "-2"],
    ["simulate", "--x0", "1,1,1,1,1", "--d2-point", "x"],
    ["simulate", "--x0", "1,1,1,1,1", "--tuned", "fastest"],
    ["simulate"],
    ["paper", "--method", "euler"],
    ["paper", "--dt", "0"],
    ["paper", "--dt", "inf"],
    ["paper", "--no-such-flag"],
    ["montecarlo", "--n", "0"],
    ["montecarlo", "--n", "-3"],
    ["montecarlo", "--n", "2.5"],
    ["montecarlo", "--box", "0"],
    ["montecarlo", "--box", "-1"],
    ["montecarlo", "--jobs", "0"],
    ["montecarlo", "--jobs", "100000"],
    ["montecarlo", "--seed", "-1"],
    ["montecarlo", "--alpha", "0"],
    ["montecarlo", "--gamma", "3"],
    ["montecarlo", "--method", "rk4"],
    ["montecarlo", "--suite", "huge"],
    ["montecarlo", "--suite", "small", "--n", "10"],
    ["montecarlo", "--suite", "small", "--direction", "1"],
    ["montecarlo", "--suite", "small", "--unit-input"],
    ["montecarlo", "--n", "2", "--unit-input", "--method", "sampled"],
    ["montecarlo", "--direction", "3"],
    ["sphere", "--q0", "0,0,1,0,0"],
    ["sphere", "--q0", "0,0,1,0,0,x"],
    ["sphere", "--q0", "0,0,1,0,0,nan"],
    ["sphere", "--q0", "0,0,1,0,0,0", "--radius", "inf"],
    ["sphere", "--q0", "0,0,1,0,0,0", "--tol", "tight"],
    ["sphere", "--q0", "0,0,1,0,0,0", "--out", "plan.txt"],
    ["simulate", "--x0", "1,1,1,1,1", "--out", "traj.xlsx"],
    ["simulate", "--x0", "1,1,1,1,1", "--tol", "0"],
    [],
    ["frobnicate"],
]


def test_unit_input_flag_runs_the_sampled_unit_input_law(capsys):
    """--unit-input --method sampled: the DigitalController's unit-input law, done at ||u|| <= 1."""
    status, out, err = _run(capsys, "simulate", "--x0", "1,1,1,1,1", "--unit-input", "--method", "sampled", "--json")
    assert status == 0, err
    res = json.loads(out)
    assert res["unit_input"] is True and res["reached"] is True
    assert res["u_peak"] <= 1.0 + 1e-12


def test_unit_input_flag_runs_the_unit_input_law(capsys):
    """--unit-input: the same events as the paper's law, on the unit clock, at ||u|| = 1."""
    x0 = "1.2,-0.4,0.7,0.3,-0.9"
    runs = {}
    for flag in ((), ("--unit-input",)):
        status, out, err = _run(capsys, "simulate", "--x0", x0, "--json", *flag)
        assert status == 0, err
        runs[bool(flag)] = json.loads(out)
    paper, unit = runs[False], runs[True]
    assert unit["unit_input"] is True and paper["unit_input"] is False
    assert [e["name"] for e in unit["events"]] == [e["name"] for e in paper["events"]]
    assert unit["t_final"] != paper["t_final"]
    assert unit["u_peak"] == pytest.approx(1.0, abs=1e-12)  # u / ||u|| sampled: 1 to rounding
    status, out, err = _run(capsys, "montecarlo", "--n", "12", "--seed", "3", "--unit-input", "--json")
    assert status == 0, err
    rep = json.loads(out)
    assert rep["unit_input"] is True and rep["success_rate"] == 1.0


@pytest.mark.parametrize("argv", BAD, ids=lambda a: " ".join(a) or "<none>")
def test_bad_input_is_one_line_and_status_2(capsys, argv):
    status, out, err = _run(capsys, *argv)
    assert status == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("crosschain: error: ")
    assert "Traceback" not in err and "usage:" not in err


VECTOR_ERRORS = [  # one parser for the vectors of every subcommand (crosschain.cli._args): one message style
    (["simulate", "--x0", "1,2,3"], "argument --x0: expected 5 comma-separated numbers, got 3: '1,2,3'"),
    (["sphere", "--q0", "1,2,3"], "argument --q0: expected 6 comma-separated numbers x,y,qw,qx,qy,qz, got 3: '1,2,3'"),
    (["simulate", "--x0", "1,2,x,4,5"], "argument --x0: 'x' is not a number"),
    (["sphere", "--q0", "0,0,1,x,0,0"], "argument --q0: 'x' is not a number"),
    (["simulate", "--x0", "1,2,inf,4,5"], "argument --x0: contains NaN or infinity: '1,2,inf,4,5'"),
    (["sphere", "--target", "0,0,nan,0,0,0", "--q0", "0,0,1,0,0,0"],
     "argument --target: contains NaN or infinity: '0,0,nan,0,0,0'"),
]


@pytest.mark.parametrize(("argv", "expected"), VECTOR_ERRORS, ids=lambda a: " ".join(a) if isinstance(a, list) else "")
def test_vector_arguments_share_one_message_style(capsys, argv, expected):
    status, out, err = _run(capsys, *argv)
    assert (status, out) == (2, "")
    assert err == f"crosschain: error: {expected}\n"


TYPOS = [
    (["montecarlo", "--bxo", "2"], "unrecognized arguments: --bxo 2; did you mean --box?"),
    (["montecarlo", "--n", "5", "--seeds", "2"], "did you mean --seed?"),
    (["simulate", "--x0", "1,1,1,1,1", "--t_max", "3"], "did you mean --t-max?"),
    (["simulate", "--x0=1,1,1,1,1", "--alpah=2"], "did you mean --alpha?"),
    (["simulat", "--x0", "1,1,1,1,1"], "invalid choice: 'simulat'"),
    (["montecarl"], "did you mean montecarlo?"),
    (["simulate", "--x0", "1,1,1,1,1", "--method", "hybird"], "did you mean hybrid?"),
    (["paper", "--jsno"], "did you mean --json?"),
]


@pytest.mark.parametrize(("argv", "expected"), TYPOS, ids=lambda a: " ".join(a) if isinstance(a, list) else "")
def test_typo_names_the_nearest_option_on_one_line(capsys, argv, expected):
    status, out, err = _run(capsys, *argv)
    assert (status, out) == (2, "")
    assert err.startswith("crosschain: error: ") and err.count("\n") == 1
    assert expected in err


def test_no_suggestion_for_a_word_close_to_nothing(capsys):
    status, _out, err = _run(capsys, "montecarlo", "--zzzzzz")
    assert status == 2
    assert err == "crosschain: error: unrecognized arguments: --zzzzzz\n"


def test_library_value_error_is_reported_on_one_line(capsys, monkeypatch):
    def bad_simulate(*args, **kwargs):
        raise ValueError("x0: something the\nlibrary rejected")

    monkeypatch.setattr(_commands, "simulate", bad_simulate)
    status, out, err = _run(capsys, "simulate", "--x0", "1,1,1,1,1")
    assert status == 2 and out == ""
    assert err == "crosschain: error: x0: something the library rejected\n"


def test_python_dash_m_exit_codes(tmp_path):
    ok = _subprocess("paper", "--json", "--no-plots", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["reached"] is True
    bad = _subprocess("simulate", "--x0", "1,2,x,4,5", cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stdout == ""
    assert len(bad.stderr.splitlines()) == 1 and "Traceback" not in bad.stderr
    assert bad.stderr.startswith("crosschain: error: argument --x0")
    bad = _subprocess("montecarlo", "--box", "-1", cwd=tmp_path)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and len(bad.stderr.splitlines()) == 1


def test_python_dash_m_without_an_install_gives_a_one_line_hint(tmp_path):
    """From a source tree without an install, crosschain._generated does not exist (it is generated/)."""
    import shutil

    shutil.copytree(ROOT / "crosschain", tmp_path / "crosschain", ignore=shutil.ignore_patterns("__pycache__"))
    # -S: no site-packages, so the editable install of this venv is invisible, as before `make venv`
    proc = subprocess.run([sys.executable, "-S", "-m", "crosschain", "paper", "--json"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60, env={"PATH": os.environ.get("PATH", "")})
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.splitlines()) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith("crosschain: error: ") and "make venv" in proc.stderr
    assert "pip install -e ." in proc.stderr
    # imported as a library, the same hint is the message of the ModuleNotFoundError (no exit)
    proc = subprocess.run([sys.executable, "-S", "-c", "import crosschain"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=60, env={"PATH": os.environ.get("PATH", "")})
    assert proc.returncode == 1
    assert "ModuleNotFoundError: crosschain is imported from its source tree without an install" in proc.stderr


def test_plot_title_shows_gamma_as_the_symbol_pi(capsys, tmp_path, monkeypatch):
    import matplotlib.figure

    titles: list[str] = []

    def record(fig, *args, **kwargs):  # the title only: the PNG itself is test_simulate_plot_writes_a_png's
        titles.append(fig._suptitle.get_text() if fig._suptitle is not None else "")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    for gamma, shown in (("pi", r"$\gamma = \pi$"), ("0", r"$\gamma = 0$")):
        status, _out, err = _run(capsys, "simulate", "--x0", "0.3,-0.2,0.1,0.05,-0.04", "--gamma", gamma,
                                 "--plot", str(tmp_path / f"g{gamma}.png"))
        assert status == 0, err
        assert shown in titles[-1], titles[-1]
    assert "= pi$" not in " ".join(titles)  # never the letters p, i in math mode
