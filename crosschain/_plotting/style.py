"""The look of every figure (one style), the figure factory and the checks the plotting functions share.

matplotlib is optional (``pip install matplotlib``); it is imported lazily, so ``import crosschain``
never needs it.
"""

from __future__ import annotations

import numpy as np

STYLE = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif", "Times New Roman", "Times"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 9,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 8,
    "legend.frameon": False,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": False,
    "ytick.right": True,
    "axes.linewidth": 0.7,
    "lines.linewidth": 1.1,
    "savefig.dpi": 200,
    "figure.dpi": 100,
}


MATPLOTLIB_HINT = ("plotting needs matplotlib: pip install matplotlib (in the source tree: "
                   "pip install -e '.[plot]'), or pass --no-plots")


class Figures:
    """Makes figures: pyplot-managed ones (to show) or standalone ones on an Agg canvas (to save)."""

    def __init__(self, managed: bool) -> None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:  # pragma: no cover - depends on the environment
            raise RuntimeError(MATPLOTLIB_HINT) from None
        self.managed = managed

    def subplots(self, *args, **kw):
        if self.managed:
            import matplotlib.pyplot as plt

            return plt.subplots(*args, **kw)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=kw.pop("figsize", None), layout=kw.pop("layout", None))
        FigureCanvasAgg(fig)
        return fig, fig.subplots(*args, **kw)

    def rc_context(self):
        import matplotlib

        return matplotlib.rc_context(STYLE)

    def done(self, fig, path=None) -> None:
        """Save fig to path (if any); release a pyplot figure that was saved."""
        if path is not None:
            fig.savefig(path)
            if self.managed:
                import matplotlib.pyplot as plt

                plt.close(fig)


# what a run must carry to be drawn (crosschain.Trajectory has them; the class is not imported here, so that
# Trajectory.plot can import this package from below it)
_RUN_FIELDS = ("t", "x", "u", "mu", "mode", "events", "alpha", "gamma", "theta")


def check_trajectory(traj) -> None:
    """ValueError unless ``traj`` is a run to draw (a crosschain.Trajectory with at least two samples)."""
    if not all(hasattr(traj, name) for name in _RUN_FIELDS):
        raise ValueError(f"traj: expected a crosschain.Trajectory, got {type(traj).__name__}")
    if traj.t.size < 2:
        raise ValueError("traj: needs at least two samples to plot (simulate with dense=True)")


def gamma_tex(gamma: float) -> str:
    """gamma as mathtext: the symbol pi, not the letters."""
    return r"\pi" if gamma else "0"


def at_index(traj, t: float) -> int:
    """Index of the sample in force at time t (the last one at or before t)."""
    return int(np.clip(np.searchsorted(traj.t, t, side="right") - 1, 0, len(traj.t) - 1))


__all__ = ["MATPLOTLIB_HINT", "STYLE", "Figures", "at_index", "check_trajectory", "gamma_tex"]
