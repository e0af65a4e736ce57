"""The MuJoCo ball-plate drawn from its recorded states: the ball, its body axes, the contact path, the plate."""

from __future__ import annotations

import numpy as np

from crosschain._model.rotation import quat_to_matrix
from crosschain._plotting.sphere import _pyplot


def plot_ballplate(run, record, radius: float, *, path=None):
    """Two panels: the error per segment (true and measured, log scale) and the contact path seen from above."""
    plt = _pyplot()
    _, ball, plate = record.arrays()
    fig, (ax_e, ax_p) = plt.subplots(1, 2, figsize=(10, 4.2))
    k = np.arange(len(run.errors))
    ax_e.semilogy(k, np.maximum(run.errors, 1e-16), "o-", label="true (MuJoCo)")
    ax_e.semilogy(k[:-1], np.maximum(run.measured, 1e-16), "x--", label="measured")
    ax_e.set_xlabel("segment")
    ax_e.set_ylabel("max(position / radius, angle)")
    ax_e.legend()
    ax_e.set_title(f"{run.status}: estimated radius {run.estimate.get('radius', radius):.6g} m")
    ax_p.plot(ball[:, 0] / radius, ball[:, 1] / radius, "k", lw=0.8, label="contact path")
    ax_p.plot(plate[:, 0] / radius, plate[:, 1] / radius, color="0.6", lw=0.8, label="plate centre")
    ax_p.plot([ball[0, 0] / radius], [ball[0, 1] / radius], "go", label="start")
    ax_p.plot([0], [0], "m*", ms=10, label="target")
    ax_p.set_aspect("equal")
    ax_p.set_xlabel("x / radius")
    ax_p.set_ylabel("y / radius")
    ax_p.legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def animate_ballplate(record, radius: float, path, *, frames: int = 150, fps: int = 20) -> None:
    """GIF from MuJoCo's recorded states: the ball (wireframe turning with it) and its axes, the contact
    path on the floor, the plate above it (a square patch around its centre), the target."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    t, ball, plate = record.arrays()
    idx = np.unique(np.linspace(0, len(t) - 1, frames).round().astype(int))
    span = max(np.ptp(ball[:, 0]), np.ptp(ball[:, 1]), 2 * radius) / 2 + 1.5 * radius
    cx, cy = (ball[:, 0].max() + ball[:, 0].min()) / 2, (ball[:, 1].max() + ball[:, 1].min()) / 2
    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    uu, vv = np.meshgrid(np.linspace(0, 2 * np.pi, 20), np.linspace(0, np.pi, 10))
    body = np.stack([np.cos(uu) * np.sin(vv), np.sin(uu) * np.sin(vv), np.cos(vv)], axis=-1) * radius
    grid = span / 3

    def draw(j):
        k = idx[j]
        ax.cla()
        ax.set_xlim(cx - span, cx + span)
        ax.set_ylim(cy - span, cy + span)
        ax.set_zlim(0, 2 * span)
        ax.set_box_aspect((1, 1, 1))
        centre, R = ball[k, :3], quat_to_matrix(ball[k, 3:])
        pts = body @ R.T + centre
        ax.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="0.7", lw=0.4)
        for col, c in zip(range(3), ("r", "g", "b"), strict=True):
            tip = centre + 1.4 * radius * R[:, col]
            ax.plot([centre[0], tip[0]], [centre[1], tip[1]], [centre[2], tip[2]], c, lw=2)
        ax.plot(ball[: k + 1, 0], ball[: k + 1, 1], np.zeros(k + 1), "k", lw=0.8)
        # the plate over the view, at its height, with lines fixed to it (they move twice as fast as the ball)
        px, py, pz = plate[k]
        z = 2 * radius + pz - plate[0, 2]
        x0, x1, y0, y1 = cx - span, cx + span, cy - span, cy + span
        gx, gy = np.meshgrid([x0, x1], [y0, y1])
        ax.plot_surface(gx, gy, np.full_like(gx, z), color="tab:blue", alpha=0.12)
        for x in np.arange(x0 + (px - x0) % grid, x1, grid):
            ax.plot([x, x], [y0, y1], [z, z], color="tab:blue", lw=0.5, alpha=0.6)
        for y in np.arange(y0 + (py - y0) % grid, y1, grid):
            ax.plot([x0, x1], [y, y], [z, z], color="tab:blue", lw=0.5, alpha=0.6)
        ax.plot([0], [0], [0], "m*", ms=10)
        ax.set_title(f"MuJoCo t = {t[k]:.2f} s")
        return []

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)


__all__ = ["animate_ballplate", "plot_ballplate"]
