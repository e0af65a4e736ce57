"""Figs. 6-9 of Section IV for a run, and the figures the paper does not have, written to a folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from crosschain._core.validate import flag, path_like
from crosschain._plotting.animation import animate_trajectory
from crosschain._plotting.figures import (
    ANIMATION,
    EXTRA_FIGURES,
    PAPER_FIGURES,
    mu_axes,
    plot_loop,
    plot_trajectory,
    projection_axes,
    trajectory_xi,
    xi_axes,
    z_axes,
)
from crosschain._plotting.style import Figures, check_trajectory

if TYPE_CHECKING:
    from crosschain._sim.trajectory import Trajectory


def paper_figures(traj: Trajectory, out_dir, *, extra: bool = True, animation: bool = True) -> list[Path]:
    """Figs. 6-9 of Section IV for a run, and the figures the paper does not have, in out_dir.

    Parameters
    ----------
    traj : Trajectory
        A dense run (``crosschain.simulate(..., dense=True)``).
    out_dir : str or pathlib.Path
        Directory, created if missing.
    extra : bool, default True
        Also write trajectory.png (`plot_trajectory`) and loop.png (`plot_loop`).
    animation : bool, default True
        Also write paper.gif (`animate_trajectory`, a few seconds).

    Returns
    -------
    list of pathlib.Path
        fig6_projections.png (x1-x2 and x1-x3 planes), fig7_r_d_phi.png,
        fig8_z.png, fig9_mu.png (mu1, mu2 versus t), then trajectory.png,
        loop.png and paper.gif as asked for.
    """
    check_trajectory(traj)
    extra, animation = flag(extra, "extra"), flag(animation, "animation")
    figs = Figures(managed=False)
    out = Path(path_like(out_dir, "out_dir"))
    out.mkdir(parents=True, exist_ok=True)
    xi = trajectory_xi(traj)
    paths = [out / name for name in PAPER_FIGURES]
    with figs.rc_context():
        fig, axes = figs.subplots(1, 2, figsize=(6.6, 3.0), layout="constrained")
        for ax, j, tag in zip(axes, (1, 2), ("(a)", "(b)"), strict=True):
            projection_axes(ax, traj, j)
            ax.set_title(rf"{tag} $x_1$ - $x_{j + 1}$ plane")
        axes[0].legend(loc="best")
        figs.done(fig, paths[0])

        for path, draw in ((paths[1], xi_axes), (paths[2], z_axes)):
            fig, ax = figs.subplots(figsize=(4.6, 3.0), layout="constrained")
            draw(ax, traj, xi)
            figs.done(fig, path)

        fig, ax = figs.subplots(figsize=(4.6, 2.6), layout="constrained")
        mu_axes(ax, traj)
        figs.done(fig, paths[3])
    if extra:
        for name, plot in zip(EXTRA_FIGURES, (plot_trajectory, plot_loop), strict=True):
            plot(traj, out / name)
            paths.append(out / name)
    if animation:
        paths.append(animate_trajectory(traj, out / ANIMATION))
    return paths


__all__ = ["paper_figures"]
