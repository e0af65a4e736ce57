"""A sampled loop's run (a digital controller in someone's loop), beside the event-driven run of the law."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crosschain._core.validate import path_like
from crosschain._plotting.style import Figures


def _series(t, x, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t, x, u = (np.asarray(a, dtype=float) for a in (t, x, u))
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t: expected at least two sample times of shape (n,), got shape {t.shape}")
    if x.shape != (t.size, 5):
        raise ValueError(f"x: expected shape ({t.size}, 5) (a state at each sample time), got {x.shape}")
    if u.shape not in ((t.size, 2), (t.size - 1, 2)):
        raise ValueError(f"u: expected shape ({t.size - 1}, 2) or ({t.size}, 2), got {u.shape}")
    return t, x, u


def plot_sampled_run(t, x, u, *, reference=None, tol: float | None = None, u_max: float | None = None,
                     noise: float | None = None, name: str = "sampled loop", path=None):
    """A sampled loop's states, held inputs and distance to the origin against t.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    x : array_like, shape (n, 5)
        The state at each sample time.
    u : array_like, shape (n - 1, 2) or (n, 2)
        The input held from each sample time to the next (drawn as held).
    reference : Trajectory, optional
        A run to draw dashed beside it, e.g. the event-driven ``crosschain.simulate(x0)``.
    tol, u_max, noise : float, optional
        Drawn as levels: the done tolerance and the noise on the max|x_i| panel, the input limit
        +-u_max on the input panel.
    name : str
        What the loop is, for the legends and the title.
    path : str or pathlib.Path, optional
        Write the figure there and close it; without a path it stays open in pyplot.

    Returns
    -------
    matplotlib.figure.Figure
        Three axes sharing t: x_i, u_i, max_i |x_i| (log scale).
    """
    t, x, u = _series(t, x, u)
    path = None if path is None else path_like(path, "path")
    figs = Figures(managed=path is None)
    with figs.rc_context():
        fig, (a1, a2, a3) = figs.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
        for i in range(5):
            a1.plot(t, x[:, i], color=f"C{i}", label=f"$x_{i + 1}$")
            if reference is not None:
                a1.plot(reference.t, reference.x[:, i], color=f"C{i}", lw=0.6, ls="--")
        a1.set_ylabel("$x_i$ [-]")
        a1.set_title(f"{name} (solid)" + (" and the event-driven run (dashed)" if reference is not None else ""))
        a1.legend(ncol=5)
        for j, color in ((0, "C0"), (1, "C3")):
            a2.step(t[:len(u)], u[:, j], where="post", color=color, label=f"$u_{j + 1}$, {name}")
            if reference is not None:
                a2.plot(reference.t, reference.u[:, j], color=color, lw=0.6, ls="--",
                        label=f"$u_{j + 1}$, event-driven")
        if u_max is not None:
            for bound in (u_max, -u_max):
                a2.axhline(bound, color="k", lw=0.8, ls=":", label=rf"limit $\pm{u_max:g}$" if bound > 0 else None)
        a2.set_ylabel("$u_i$ [1/s]")
        a2.legend(ncol=2)
        a3.semilogy(t, np.maximum(np.abs(x).max(axis=1), 1e-17), color="k", label=name)  # 0 has no logarithm
        if tol is not None:
            a3.axhline(tol, color="tab:red", lw=0.8, ls=":", label=f"tolerance {tol:g}")
        if noise is not None:
            a3.axhline(noise, color="0.5", lw=0.8, ls="-.", label=f"noise {noise:g}")
        a3.set_ylabel(r"$\max_i |x_i|$ [-]")
        a3.set_xlabel("$t$ [s]")
        a3.legend()
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        figs.done(fig, path)
    return fig


__all__ = ["plot_sampled_run"]
