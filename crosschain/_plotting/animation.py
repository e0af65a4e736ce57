"""The animated GIF of a run: the point on its figure-8 loop and the states against t (matplotlib, Pillow).

It draws with the helpers of the still figures (crosschain._plotting.figures).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from crosschain._core.validate import path_like
from crosschain._model.transform import rotate
from crosschain._plotting.figures import distinct_loops, loop_points, trajectory_xi
from crosschain._plotting.style import Figures, at_index, check_trajectory, gamma_tex

if TYPE_CHECKING:
    from crosschain._sim.trajectory import Trajectory


def animate_trajectory(traj: Trajectory, path, *, frames: int = 60, fps: int = 12, dpi: int = 80) -> Path:
    """An animated GIF of a run: the point on its figure-8 loop, and the states against t.

    Left: the path in the pre-rotated (x1_bar, x2_bar) plane up to the frame's time, the
    point, and the whole loop of the (r, d) in force. Right: x1..x5 against t with a cursor.
    The still parts are drawn once and the moving ones blitted on them; Pillow (a matplotlib
    dependency) writes the GIF.

    Parameters
    ----------
    traj : Trajectory
        A dense run.
    path : str or pathlib.Path
        Output .gif file; its directory is created if missing.
    frames : int, default 60
        Frames, evenly spaced in time from 0 to the reach time (or the end of the run).
    fps : int, default 12
        Frames per second of the GIF.
    dpi : int, default 80
        Resolution (the figure is 7.2 x 3.2 inches).

    Returns
    -------
    pathlib.Path
    """
    check_trajectory(traj)
    for name, value, least in (("frames", frames, 2), ("fps", fps, 1), ("dpi", dpi, 10)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least:
            raise ValueError(f"{name}: expected an integer >= {least}, got {value!r}")
    from PIL import Image  # a dependency of matplotlib

    figs = Figures(managed=False)
    path = Path(path_like(path, "path"))
    path.parent.mkdir(parents=True, exist_ok=True)
    xi = trajectory_xi(traj)
    xb = rotate(traj.x, traj.theta)
    end = traj.t_final if traj.reached else float(traj.t[-1])
    times = np.linspace(float(traj.t[0]), end, int(frames))
    images = []
    with figs.rc_context():
        fig, (left, right) = figs.subplots(1, 2, figsize=(7.2, 3.2), layout="constrained")
        fig.set_dpi(int(dpi))
        for r, d in distinct_loops(traj, xi):
            pts = loop_points(r, d, traj.alpha)
            left.plot(pts[:, 0], pts[:, 1], color="0.85", lw=0.5)
        left.plot(0.0, 0.0, "+", ms=8, color="k", mew=1.0)
        left.plot(xb[:, 0], xb[:, 1], color="tab:blue", lw=0.4, alpha=0.25)
        trail, = left.plot([], [], color="tab:blue", lw=1.3, animated=True)
        current, = left.plot([], [], color="k", ls="--", lw=0.8, animated=True)
        point, = left.plot([], [], "o", ms=5, color="tab:red", animated=True)
        left.set_xlabel(r"$\bar x_1$ [-]")
        left.set_ylabel(r"$\bar x_2$ [-]")
        left.set_aspect("equal", adjustable="datalim")
        for k in range(5):
            right.plot(traj.t, traj.x[:, k], color=f"C{k}", lw=0.9, label=rf"$x_{k + 1}$")
        right.set_xlim(traj.t[0], traj.t[-1])
        right.set_xlabel(r"$t$ [s]")
        right.set_ylabel(r"$x_i$ [-]")
        right.legend(loc="upper right", ncol=5, fontsize=6.5)
        cursor = right.axvline(times[0], color="tab:red", lw=0.8, animated=True)
        gamma = gamma_tex(traj.gamma)

        def caption(i: int) -> str:  # plain text: mathtext would be parsed again for every frame
            return f"t = {traj.t[i]:5.2f} s, Case {int(traj.case[i])}, r = {xi[i, 0]:.3f}, d = {xi[i, 1]:+.3f}"

        fig.suptitle(rf"$\alpha = {traj.alpha:g}$, $\gamma = {gamma}$, {traj.method}", fontsize=9)
        title = right.set_title(caption(0), fontsize=8, animated=True)  # sized for the layout
        canvas = fig.canvas
        canvas.draw()  # the still parts, laid out once
        fig.set_layout_engine("none")
        background = canvas.copy_from_bbox(fig.bbox)
        for t in times:
            i = at_index(traj, t)
            trail.set_data(xb[: i + 1, 0], xb[: i + 1, 1])
            point.set_data([xb[i, 0]], [xb[i, 1]])
            pts = loop_points(float(xi[i, 0]), float(xi[i, 1]), traj.alpha)
            current.set_data(pts[:, 0], pts[:, 1])
            cursor.set_xdata([t, t])
            title.set_text(caption(i))
            canvas.restore_region(background)
            for ax, artist in ((left, trail), (left, current), (left, point), (right, cursor)):
                ax.draw_artist(artist)
            right.draw_artist(title)
            frame = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])
            images.append(frame.quantize(colors=64, method=Image.Quantize.FASTOCTREE))  # few colours in a plot
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / int(fps)), loop=0)
    return path


__all__ = ["animate_trajectory"]
