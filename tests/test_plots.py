"""crosschain.plots: the figures carry the trajectory's data, the files are real images, the GIF has frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

import crosschain
from crosschain import plots

matplotlib = pytest.importorskip("matplotlib")
Image = pytest.importorskip("PIL.Image")


@pytest.fixture(scope="module")
def traj():
    return crosschain.simulate(crosschain.PAPER_X0, alpha=1.0, gamma=math.pi)


@pytest.fixture(scope="module")
def sampled():
    # a zero-order-hold run from another state and gamma = 0: the plots must not assume the paper's case
    return crosschain.simulate([0.6, -0.4, 0.3, 0.2, -0.5], alpha=0.5, gamma=0.0, method="sampled", dt=2e-3)


def _lines(ax):
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


def test_plot_trajectory_draws_the_states_inputs_and_norm(traj):
    import matplotlib.pyplot as plt

    fig = plots.plot_trajectory(traj)
    try:
        ax_x, ax_u, ax_n, ax_loop = fig.axes[:4]
        xs = _lines(ax_x)
        assert [ln.get_label() for ln in xs] == [f"$x_{k}$" for k in range(1, 6)]
        for k, ln in enumerate(xs):
            np.testing.assert_array_equal(ln.get_xdata(), traj.t)
            np.testing.assert_array_equal(ln.get_ydata(), traj.x[:, k])
        us = _lines(ax_u)
        assert [ln.get_label() for ln in us] == ["$u_1$", "$u_2$"]
        for k, ln in enumerate(us):
            np.testing.assert_array_equal(ln.get_ydata(), traj.u[:, k])
        assert ax_n.get_yscale() == "log"
        (norm_line,) = [ln for ln in _lines(ax_n) if ln.get_label() == r"$\|x\|_2$"]
        norm = np.linalg.norm(traj.x, axis=1)
        np.testing.assert_allclose(norm_line.get_ydata(), norm[norm > 0], rtol=0, atol=0)
        # finite time: the plotted norm falls by orders of magnitude before the end, it is not merely small
        assert norm_line.get_ydata()[-1] < 1e-6 * norm_line.get_ydata()[0]
        # one dotted line per event on every time axis, and the origin's time marked in red
        event_times = sorted(t for t, _ in traj.events)
        for ax in (ax_x, ax_u, ax_n):
            dotted = sorted(float(ln.get_xdata()[0]) for ln in ax.get_lines()
                            if ln.get_linestyle() == ":" and len(ln.get_xdata()) == 2)  # axvline: 2 points
            np.testing.assert_allclose(dotted, event_times)
        red = [ln for ln in ax_n.get_lines() if ln.get_label().startswith("origin")]
        assert len(red) == 1 and float(red[0].get_xdata()[0]) == pytest.approx(traj.t_final)
        assert ax_loop.get_xlabel() == r"$\bar x_1$ [-]"
        assert r"\gamma = \pi" in fig.get_suptitle()  # the symbol, not the letters "pi"
    finally:
        plt.close(fig)


def test_plot_loop_draws_the_whole_loop_of_the_current_r_d(traj):
    import matplotlib.pyplot as plt

    t_loop = traj.events[2][0] + 0.1  # inside the travel to D2, after z1 = 0 changed r
    fig = plots.plot_loop(traj, t=t_loop)
    try:
        (ax,) = fig.axes
        path = next(ln for ln in ax.get_lines() if ln.get_label() == "travelled path")
        xb = crosschain.rotate(traj.x, traj.theta)
        np.testing.assert_array_equal(path.get_xdata(), xb[:, 0])
        np.testing.assert_array_equal(path.get_ydata(), xb[:, 1])
        loop = next(ln for ln in ax.get_lines() if ln.get_label().startswith("loop at"))
        i = int(np.searchsorted(traj.t, t_loop, side="right") - 1)
        r = plots.trajectory_xi(traj)[i, 0]
        lx, ly = np.asarray(loop.get_xdata()), np.asarray(loop.get_ydata())
        # the whole closed loop (13)-(14): x1 spans [-r, r], it closes, and the run's state lies on it
        assert lx.min() == pytest.approx(-r, rel=1e-9) and lx.max() == pytest.approx(r, rel=1e-9)
        assert (lx[0], ly[0]) == pytest.approx((lx[-1], ly[-1]), abs=1e-12)
        dist = np.hypot(lx - xb[i, 0], ly - xb[i, 1]).min()
        assert dist < 2 * math.pi * r / (len(lx) - 1)  # within one step of the sampled loop
        # grey loops: one per distinct (r, d) the run travels, each a closed curve
        grey = [ln for ln in ax.get_lines() if ln.get_color() == "0.75"]
        assert len(grey) >= 2
    finally:
        plt.close(fig)


def test_loop_points_satisfy_13_14():
    pts = plots.loop_points(1.3, -0.4, 0.7, n=101)
    phi = np.linspace(-math.pi, math.pi, 101)
    np.testing.assert_allclose(pts[:, 0], 1.3 * np.cos(phi), atol=1e-15)
    np.testing.assert_allclose(pts[:, 1], 0.7 * 1.3 * np.sin(2 * phi) - 0.4, atol=1e-15)


def test_paper_figures_write_real_images_and_a_gif(traj, tmp_path):
    paths = plots.paper_figures(traj, tmp_path / "out")
    names = [*plots.PAPER_FIGURES, *plots.EXTRA_FIGURES, plots.ANIMATION]
    assert [p.name for p in paths] == names
    for p in paths[:-1]:
        img = matplotlib.image.imread(p)
        assert img.ndim == 3 and min(img.shape[:2]) > 200, p.name
        assert float(np.std(img)) > 0.01, f"{p.name} is blank"
    with Image.open(paths[-1]) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == 60  # the default number of frames
        first = np.asarray(gif.convert("RGB"))
        gif.seek(gif.n_frames // 2)
        middle = np.asarray(gif.convert("RGB"))
    assert first.shape == middle.shape == (256, 576, 3)  # 7.2 x 3.2 in at 80 dpi
    assert np.mean(np.any(first != middle, axis=2)) > 0.001  # the point and its loop moved


def test_animation_frames_follow_the_arguments(sampled, tmp_path):
    path = plots.animate_trajectory(sampled, tmp_path / "a" / "run.gif", frames=5, fps=5, dpi=40)
    with Image.open(path) as gif:
        assert gif.n_frames == 5 and gif.size == (288, 128)
        assert gif.info["duration"] == 200


@pytest.mark.parametrize("kw, name", [({"frames": 1}, "frames"), ({"fps": 0}, "fps"), ({"dpi": 2.5}, "dpi"),
                                      ({"frames": True}, "frames")])
def test_animation_rejects_bad_arguments(sampled, tmp_path, kw, name):
    with pytest.raises(ValueError, match=name):
        plots.animate_trajectory(sampled, tmp_path / "x.gif", **kw)


def test_plots_reject_what_is_not_a_trajectory(tmp_path):
    for fn in (plots.plot_trajectory, plots.plot_loop):
        with pytest.raises(ValueError, match="traj"):
            fn([0.0] * 5)
    with pytest.raises(ValueError, match="traj"):
        plots.paper_figures({"t": []}, tmp_path)


def test_sampled_run_plots_with_gamma_zero(sampled, tmp_path):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    fig = plots.plot_trajectory(sampled, tmp_path / "s.png", loop_t=sampled.t[-1])
    assert (tmp_path / "s.png").stat().st_size > 1000
    assert r"\gamma = 0" in fig.get_suptitle()
    # a figure written to a file is not left in pyplot: loops over many runs do not pile up figures
    assert plt.get_fignums() == before


def test_summary_title_shows_gamma_as_pi(traj, tmp_path, monkeypatch):
    seen = []
    from matplotlib.figure import Figure

    real = Figure.suptitle
    monkeypatch.setattr(Figure, "suptitle", lambda self, t, **kw: (seen.append(t), real(self, t, **kw))[1])
    plots.summary_figure(traj, tmp_path / "s.png")
    assert len(seen) == 1 and r"\gamma = \pi" in seen[0] and "= pi" not in seen[0]


def test_missing_matplotlib_hint_needs_no_index():
    from crosschain._plotting.style import MATPLOTLIB_HINT

    assert "pip install matplotlib" in MATPLOTLIB_HINT
    assert "crosschain[plot]'" not in MATPLOTLIB_HINT.replace("-e '.[plot]'", "")


@pytest.mark.parametrize("call, name", [
    (lambda: plots.loop_points(-1.0, 0.0, 1.0), "r"),
    (lambda: plots.loop_points(1.0, math.nan, 1.0), "d"),
    (lambda: plots.loop_points(1.0, 0.0, 0.0), "alpha"),
    (lambda: plots.loop_points(1.0, 0.0, 1.0, n=1), "n"),
    (lambda: plots.loop_points(1.0, 0.0, 1.0, n=10.5), "n"),
])
def test_loop_points_rejects_bad_input(call, name):
    with pytest.raises(ValueError, match=f"^{name}:"):
        call()


@pytest.mark.parametrize("kw, name", [({"loop_t": math.inf}, "loop_t"), ({"loop": 1}, "loop"),
                                      ({"events": "yes"}, "events"), ({"path": 3}, "path")])
def test_plot_trajectory_rejects_bad_options(traj, kw, name):
    with pytest.raises(ValueError, match=f"^{name}:"):
        plots.plot_trajectory(traj, **kw)


def test_plot_loop_and_paper_figures_reject_bad_options(traj, tmp_path):
    with pytest.raises(ValueError, match=r"^t:"):
        plots.plot_loop(traj, t=math.nan)
    with pytest.raises(ValueError, match=r"^extra:"):
        plots.paper_figures(traj, tmp_path, extra="no")
    with pytest.raises(ValueError, match=r"^out_dir:"):
        plots.paper_figures(traj, None)
