"""Figures of a sphere steering plan: the error against iteration, the contact path, a GIF of the ball."""

from __future__ import annotations

import numpy as np

from crosschain._model.rotation import quat_to_matrix
from crosschain._plotting.style import Figures


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - the plot extra is optional
        raise ImportError("plots need matplotlib: pip install 'crosschain[plot]'") from exc
    return plt


def plot_steer(result, *, path=None):
    """Three panels: contact path, inputs against t, errors against iteration (log scale).

    Parameters
    ----------
    result : SteerResult
    path : str or Path, optional
        Save the figure there (PNG) and close it; without a path the figure stays open in pyplot.

    Returns
    -------
    matplotlib.figure.Figure
    """
    figs = Figures(managed=path is None)
    with figs.rc_context():
        fig, ax = figs.subplots(1, 3, figsize=(11, 3.6), layout="constrained")
        q = result.q
        ax[0].plot(q[:, 0], q[:, 1], color="k", lw=0.8)
        ax[0].plot(q[0, 0], q[0, 1], "o", ms=4, mfc="white", mec="k", label="start")
        ax[0].plot(result.q_target[0], result.q_target[1], "*", ms=10, color="tab:red", label="target")
        ax[0].set_aspect("equal", adjustable="datalim")
        ax[0].set_xlabel(r"$x$ [unit of $\rho$]")
        ax[0].set_ylabel(r"$y$ [unit of $\rho$]")
        ax[0].set_title("contact path")
        ax[0].legend(loc="best")
        if len(result.u):
            held = np.vstack([result.u, result.u[-1:]])  # u[k] on [t[k], t[k+1]): repeat the last to t[-1]
            ax[1].step(result.t, held[:, 0], where="post", lw=0.7, color="C0", label=r"$u_1$")
            ax[1].step(result.t, held[:, 1], where="post", lw=0.7, color="C3", ls="--", label=r"$u_2$")
        ax[1].set_xlabel(r"$t$ [s]")
        ax[1].set_ylabel(r"$u_i$ [unit of $\rho$ / s]")
        ax[1].set_title("velocity of the contact point, held on each segment")
        ax[1].legend(loc="best")
        k = np.arange(len(result.errors))
        floor = 1e-18  # an error of exactly 0 has no logarithm
        ax[2].semilogy(k, np.maximum(result.errors[:, 0], floor), "o-", label=r"position error / $\rho$")
        ax[2].semilogy(k, np.maximum(result.errors[:, 1], floor), "s-", label="angle error")
        ax[2].semilogy(k, np.maximum(np.nan_to_num(result.sizes, nan=np.nan), floor), "^-",
                       label="homogeneous size in (1)")
        ax[2].axhline(result.tol, color="k", ls=":", lw=0.8, label="tolerance")
        for i, p in enumerate(result.phases):
            if p == "global":
                ax[2].axvspan(i, i + 1, color="0.9")
        ax[2].set_xlabel("iteration (shaded: global phase)")
        ax[2].set_ylabel("error [-], [rad]")
        ax[2].xaxis.set_major_locator(_integer_locator())
        ax[2].set_title("error against iteration")
        ax[2].legend(loc="best")
        figs.done(fig, path)
    return fig


def _integer_locator():
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(integer=True)


def animate_steer(result, path, *, frames: int = 120, fps: int = 20) -> None:
    """GIF of the ball rolling: its body axes drawn, the contact path traced (PillowWriter)."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    rho = result.radius
    t = result.t
    times = np.linspace(t[0], t[-1], frames)
    states = result.states_at(times)
    q = result.q
    span = max(np.ptp(q[:, 0]), np.ptp(q[:, 1]), 2 * rho) / 2 + 1.5 * rho
    cx, cy = (q[:, 0].max() + q[:, 0].min()) / 2, (q[:, 1].max() + q[:, 1].min()) / 2
    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="3d")
    uu, vv = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    sphere_pts = np.stack([np.cos(uu) * np.sin(vv), np.sin(uu) * np.sin(vv), np.cos(vv)], axis=-1) * rho

    def draw(k):
        ax.cla()
        ax.set_xlim(cx - span, cx + span)
        ax.set_ylim(cy - span, cy + span)
        ax.set_zlim(0, 2 * span)
        ax.set_box_aspect((1, 1, 1))
        s = states[k]
        centre = np.array([s[0], s[1], rho])
        ax.plot_wireframe(sphere_pts[..., 0] + centre[0], sphere_pts[..., 1] + centre[1],
                          sphere_pts[..., 2] + centre[2], color="0.75", lw=0.4)
        R = quat_to_matrix(s[2:])
        for col, c in zip(range(3), ("r", "g", "b"), strict=True):
            tip = centre + 1.4 * rho * R[:, col]
            ax.plot([centre[0], tip[0]], [centre[1], tip[1]], [centre[2], tip[2]], c, lw=2)
        upto = np.searchsorted(t, times[k], side="right")
        trace = np.vstack([q[:upto, :2], s[None, :2]])
        ax.plot(trace[:, 0], trace[:, 1], np.zeros(len(trace)), "k", lw=0.8)
        ax.plot([result.q_target[0]], [result.q_target[1]], [0], "m*", ms=10)
        ax.set_title(f"t = {times[k]:.2f} s")
        return []

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    with Figures(managed=True).rc_context():  # the one style, also for the frames drawn while saving
        anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)


__all__ = ["animate_steer", "plot_steer"]
