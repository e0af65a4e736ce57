"""The look of every figure (one style), the figure factory, the saved labels and the checks the plotting
functions share.

matplotlib is optional (``pip install matplotlib``); it is imported lazily, so ``import crosschain``
never needs it. Every figure crosschain writes goes through :func:`save`, which records the labels of
its axes in the PNG (key ``crosschain:axes``); :func:`label_problems` is the rule those labels obey
(units on every labelled axis, no code identifiers), checked on the saved files by tests/test_figures.py
and on the gallery's figures by the documentation build.

Units: the state of (1) is dimensionless ([-]), time is in seconds, so u = dx1/dt is in 1/s; phi in
rad; the sphere's lengths are in the unit of its radius.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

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
        """Save fig to path (if any, with its labels: `save`); release a pyplot figure that was saved."""
        if path is not None:
            save(fig, path)
            if self.managed:
                import matplotlib.pyplot as plt

                plt.close(fig)


LABELS_KEY = "crosschain:axes"  # PNG text chunk holding the axes' labels (JSON)
_UNIT = re.compile(r"\[[^\]]+\]")
_MATH = re.compile(r"\$[^$]*\$")
_IDENTIFIER = re.compile(r"\b[A-Za-z][A-Za-z0-9]*_[A-Za-z0-9_]+\b")  # t_tail, T_TAIL, u_max outside $...$
COUNTS = ("iteration", "number of", "mode changes", "runs", "states", "cycle", "samples", "candidates")


def use_style() -> None:
    """Apply crosschain's figure style to matplotlib (``matplotlib.rcParams``), for figures of your own."""
    import matplotlib

    matplotlib.rcParams.update(STYLE)


def axes_labels(fig) -> list[dict]:
    """Title, axis labels and legend texts of every visible axes of fig, and which axes show tick labels."""
    out = []
    for ax in fig.axes:
        if not ax.axison:
            continue
        legend = ax.get_legend()
        out.append({"title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
                    "x_ticklabels": bool(ax.xaxis.get_tick_params().get("labelbottom", True)
                                         or ax.xaxis.get_tick_params().get("labeltop", False)),
                    "y_ticklabels": bool(ax.yaxis.get_tick_params().get("labelleft", True)
                                         or ax.yaxis.get_tick_params().get("labelright", False)),
                    "legend": [t.get_text() for t in legend.get_texts()] if legend is not None else []})
    return out


def label_problems(labels: list[dict]) -> list[str]:
    """What is wrong with the labels of a figure: an axis with tick labels and no label, a label
    without a unit in [brackets] (counts excepted), a code identifier in any text."""
    problems = []
    for k, ax in enumerate(labels):
        for axis in ("xlabel", "ylabel"):
            text = ax[axis]
            if not text:
                if ax[f"{axis[0]}_ticklabels"]:
                    problems.append(f"axes {k}: no {axis}")
                continue
            if not _UNIT.search(text) and not text.lower().startswith(COUNTS):
                problems.append(f"axes {k}: {axis} {text!r} has no unit")
        for text in (ax["title"], ax["xlabel"], ax["ylabel"], *ax["legend"]):
            m = _IDENTIFIER.search(_MATH.sub("", text))
            if m:
                problems.append(f"axes {k}: code identifier {m[0]!r} in {text!r}")
    return problems


def save(fig, path, **kw) -> Path:
    """fig.savefig(path, **kw), a PNG carrying its axes' labels under LABELS_KEY."""
    path = Path(path)
    if path.suffix.lower() == ".png":
        kw.setdefault("metadata", {})[LABELS_KEY] = json.dumps(axes_labels(fig))
    fig.savefig(path, **kw)
    return path


def saved_labels(path) -> list[dict]:
    """The labels :func:`save` recorded in a PNG (KeyError when it was saved otherwise)."""
    from PIL import Image

    with Image.open(path) as img:
        return json.loads(img.text[LABELS_KEY])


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


__all__ = ["COUNTS", "LABELS_KEY", "MATPLOTLIB_HINT", "STYLE", "Figures", "at_index", "axes_labels", "check_trajectory",
           "gamma_tex", "label_problems", "save", "saved_labels", "use_style"]
