"""Figures of a closed-loop run (matplotlib, optional: ``pip install matplotlib``).

The paper's Figs. 6-9 (`paper_figures`), the time responses x1..x5, u1, u2 and ||x|| on a log scale
(`plot_trajectory`, also ``Trajectory.plot()``), the figure-8 loops over the travelled path in the
pre-rotated frame (`plot_loop`), a 2x2 summary (`summary_figure`) and an animated GIF
(`animate_trajectory`, `animate_paper`); a sampled loop of your own beside the event-driven run
(`plot_sampled_run`). ``crosschain paper`` writes the paper's. `use_style` applies
their style (serif, inward ticks) to figures of your own.
"""

from __future__ import annotations

import math
from pathlib import Path

from crosschain import PAPER_X0, simulate
from crosschain._plotting.animation import animate_trajectory
from crosschain._plotting.figures import (
    ANIMATION,
    EXTRA_FIGURES,
    PAPER_FIGURES,
    loop_points,
    plot_loop,
    plot_trajectory,
    summary_figure,
    trajectory_xi,
)
from crosschain._plotting.machines import animate_system, plot_iterations
from crosschain._plotting.paper import paper_figures
from crosschain._plotting.sampled import plot_sampled_run
from crosschain._plotting.sphere import animate_steer, plot_steer
from crosschain._plotting.style import use_style


def animate_paper(path, **kw) -> Path:
    """The GIF of `animate_trajectory` for the paper's case: x(0) of (51), alpha = 1, gamma = pi.

    Parameters
    ----------
    path : str or pathlib.Path
        Output .gif file.
    **kw
        frames, fps, dpi of `animate_trajectory`.

    Returns
    -------
    pathlib.Path
    """
    return animate_trajectory(simulate(PAPER_X0, alpha=1.0, gamma=math.pi), path, **kw)


__all__ = ["ANIMATION", "EXTRA_FIGURES", "PAPER_FIGURES", "animate_paper", "animate_steer", "animate_system",
           "animate_trajectory", "loop_points", "paper_figures", "plot_iterations", "plot_loop", "plot_sampled_run",
           "plot_steer", "plot_trajectory", "summary_figure", "trajectory_xi", "use_style"]
