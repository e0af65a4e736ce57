"""Figures of a closed-loop run: Figs. 6-9 of Section IV, the time responses, the figure-8 loop, a GIF.

matplotlib is optional (``pip install matplotlib``, or ``pip install -e '.[plot]'`` in the source
tree); it is imported lazily, so ``import crosschain`` never needs it. Functions that write files
draw on figures of their own (no pyplot state, no backend change); ``plot_trajectory`` and
``plot_loop`` without a path return pyplot figures, to show or to keep editing.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from crosschain._core.validate import flag, path_like, positive, positive_int, real
from crosschain._model.transform import rotate, to_x, to_xi
from crosschain._plotting.style import Figures, at_index, check_trajectory, gamma_tex

if TYPE_CHECKING:
    from crosschain._sim.trajectory import Trajectory

PAPER_FIGURES = ("fig6_projections.png", "fig7_r_d_phi.png", "fig8_z.png", "fig9_mu.png")
# beside the paper's figures, `paper_figures` writes these: the time responses and the figure-8 loops
EXTRA_FIGURES = ("trajectory.png", "loop.png")
ANIMATION = "paper.gif"

# short labels of the events on the time axes
_SHORT = {
    "far end of D1 reached": r"$D_1$",
    "z1 = 0": r"$z_1{=}0$",
    "D2 reached": r"$D_2$",
    "z2 = 0": r"$z_2{=}0$",
    "phi = gamma (sigma2)": r"$\phi{=}\gamma$",
    "r = 0 (sigma1)": r"$r{=}0$",
    "origin reached": r"$x{=}0$",
    "entered D": r"$D$",
    "left D": r"exit $D$",
}

def trajectory_xi(traj: Trajectory) -> np.ndarray:
    """xi = (r, d, phi, z1, z2) along the run, in the rotated frame the law acts in.

    phi is unwrapped (the far end of D1 sits on the branch cut of to_xi, so
    rounding flips it between gamma + pi and gamma - pi), z1 is taken on the
    unwrapped phi (x4 - z1 has a 3 pi alpha r^3 jump across the cut), and phi
    is set to NaN where r = 0, where it is undefined.

    Parameters
    ----------
    traj : Trajectory

    Returns
    -------
    numpy.ndarray, shape (m, 5)
    """
    xb = rotate(traj.x, traj.theta)
    xi = to_xi(xb, traj.alpha, traj.gamma)
    undefined = xi[:, 0] <= 1e-6 * max(float(np.max(xi[:, 0])), 1.0)
    phi = xi[:, 2].copy()
    # unwrap each stretch off r = 0 on its own: phi restarts from the branch where the loop is re-entered
    edges = np.flatnonzero(np.diff(undefined.astype(int))) + 1
    for seg in np.split(np.arange(len(phi)), edges):
        if seg.size and not undefined[seg[0]]:
            phi[seg] = np.unwrap(phi[seg])
    moved = np.abs(phi - xi[:, 2]) > math.pi
    if np.any(moved):  # z = x - (x at z = 0) on the unwrapped phi; to_x counts the windings
        loop = xi[moved].copy()
        loop[:, 2] = phi[moved]
        loop[:, 3:] = 0.0
        xi[moved, 3:] = xb[moved, 3:] - to_x(loop, traj.alpha, traj.gamma)[:, 3:]
    xi[:, 2] = np.where(undefined, np.nan, phi)
    return xi


def _events(ax, traj: Trajectory, labels: bool) -> None:
    """Thin vertical lines at the events; short names along the top axis."""
    ts = [t for t, _ in traj.events]
    for t in ts:
        ax.axvline(t, color="0.6", lw=0.5, ls=":", zorder=0)
    if labels and ts:
        # events closer than 2.5 % of the time axis share one label, so the names do not overlap
        gap = 0.025 * max(float(traj.t[-1] - traj.t[0]), 1e-12)
        groups: list[tuple[float, list[str]]] = []
        for t, name in traj.events:
            if groups and t - groups[-1][0] < gap:
                groups[-1][1].append(_SHORT.get(name, name))
            else:
                groups.append((t, [_SHORT.get(name, name)]))
        top = ax.secondary_xaxis("top")
        top.set_xticks([t for t, _ in groups])
        top.set_xticklabels([", ".join(names) for _, names in groups], rotation=90, fontsize=6.5)
        top.tick_params(direction="in", length=2, pad=1.5)


def time_limits(traj: Trajectory) -> tuple[float, float]:
    """The time axis of a run, 3 % past its end: a line at the arrival stays inside the axes."""
    t0, t1 = float(traj.t[0]), float(traj.t[-1])
    return t0, t1 + 0.03 * max(t1 - t0, 1e-12)


def _time_axes(ax, traj: Trajectory, ylabel: str, labels: bool = True) -> None:
    ax.set_xlabel(r"$t$ [s]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(*time_limits(traj))
    ax.axhline(0.0, color="0.3", lw=0.4, zorder=0)
    _events(ax, traj, labels)


def projection_axes(ax, traj: Trajectory, j: int) -> None:
    """x1 - x_j of the run, with its start and the events marked."""
    x = traj.x
    ax.plot(x[:, 0], x[:, j], color="k")
    ax.plot(x[0, 0], x[0, j], "o", ms=4, mfc="white", mec="k", label="start")
    ax.plot(0.0, 0.0, "+", ms=8, color="k", mew=1.0, label="origin")
    if traj.events:
        idx = np.searchsorted(traj.t, [t for t, _ in traj.events]).clip(0, len(traj.t) - 1)
        ax.plot(x[idx, 0], x[idx, j], ".", ms=4, color="0.45", label="switching")
    ax.set_xlabel(r"$x_1$ [-]")
    ax.set_ylabel(rf"$x_{j + 1}$ [-]")
    ax.axhline(0.0, color="0.8", lw=0.4, zorder=0)
    ax.axvline(0.0, color="0.8", lw=0.4, zorder=0)


def mu_axes(ax, traj: Trajectory) -> None:
    ax.step(traj.t, traj.mu[:, 0], where="post", color="k", label=r"$\mu_1$")
    ax.step(traj.t, traj.mu[:, 1], where="post", color="k", ls="--", label=r"$\mu_2$")
    ax.set_ylim(-1.3, 1.3)
    ax.set_yticks([-1, 0, 1])
    _time_axes(ax, traj, r"$\mu_1$ [1/s], $\mu_2$ [rad/s]")
    ax.legend(loc="best")


def xi_axes(ax, traj: Trajectory, xi: np.ndarray) -> None:
    ax.plot(traj.t, xi[:, 0], color="k", label=r"$r$")
    ax.plot(traj.t, xi[:, 1], color="k", ls="--", label=r"$d$")
    ax.plot(traj.t, xi[:, 2], color="0.45", ls="-.", label=r"$\phi$")
    ax.axhline(-math.pi if traj.gamma else 0.0, color="0.6", lw=0.5, ls="-", zorder=0)
    _time_axes(ax, traj, r"$r,\ d$ [-], $\phi$ [rad]")
    ax.legend(loc="best")


def z_axes(ax, traj: Trajectory, xi: np.ndarray) -> None:
    ax.plot(traj.t, xi[:, 3], color="k", label=r"$z_1$")
    ax.plot(traj.t, xi[:, 4], color="k", ls="--", label=r"$z_2$")
    _time_axes(ax, traj, r"$z_1,\ z_2$ [-]")
    ax.legend(loc="best")


def summary_figure(traj: Trajectory, path) -> Path:
    """A 2x2 summary of a run: projections, (r, d, phi), (z1, z2), (mu1, mu2).

    Parameters
    ----------
    traj : Trajectory
        A dense run.
    path : str or pathlib.Path
        Output file; the format follows its suffix (png, pdf, svg, ...). Its
        directory is created if missing.

    Returns
    -------
    pathlib.Path
    """
    check_trajectory(traj)
    figs = Figures(managed=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    xi = trajectory_xi(traj)
    with figs.rc_context():
        fig, axes = figs.subplots(2, 2, figsize=(8.0, 6.0), layout="constrained")
        ax = axes[0, 0]
        ax.plot(traj.x[:, 0], traj.x[:, 1], color="k", label=r"$x_1$ - $x_2$")
        ax.plot(traj.x[:, 0], traj.x[:, 2], color="0.45", ls="--", label=r"$x_1$ - $x_3$")
        ax.plot(traj.x[0, 0], traj.x[0, 1], "o", ms=4, mfc="white", mec="k")
        ax.plot(traj.x[0, 0], traj.x[0, 2], "o", ms=4, mfc="white", mec="0.45")
        ax.plot(0.0, 0.0, "+", ms=8, color="k", mew=1.0)
        ax.set_xlabel(r"$x_1$ [-]")
        ax.set_ylabel(r"$x_2$, $x_3$ [-]")
        ax.set_title("projections")
        ax.legend(loc="best")
        xi_axes(axes[0, 1], traj, xi)
        z_axes(axes[1, 0], traj, xi)
        mu_axes(axes[1, 1], traj)
        x0 = ", ".join(f"{v:.4g}" for v in traj.x0)
        status = f"origin at t = {traj.t_final:.3f} s" if traj.reached else "origin not reached"
        fig.suptitle(rf"$x(0) = ({x0})$, $\alpha = {traj.alpha:g}$, $\gamma = {gamma_tex(traj.gamma)}$, "
                     f"{traj.method}: {status}", fontsize=9)
        figs.done(fig, path)
    return path


def loop_points(r: float, d: float, alpha: float, n: int = 361) -> np.ndarray:
    """The whole figure-8 loop (13)-(14) of (r, d): x1 = r cos(phi), x2 = alpha r sin(2 phi) + d.

    Parameters
    ----------
    r, d : float
        Size and vertical offset of the loop (r >= 0).
    alpha : float
        Aspect ratio of (14).
    n : int, default 361
        Number of points; phi runs over [-pi, pi], so the first and last coincide.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        (x1_bar, x2_bar) in the pre-rotated frame (36).
    """
    r, d, alpha = real(r, "r"), real(d, "d"), positive(alpha, "alpha")
    if r < 0:
        raise ValueError(f"r: must be >= 0, got {r}")
    n = positive_int(n, "n")
    if n < 2:
        raise ValueError(f"n: needs at least 2 points, got {n}")
    phi = np.linspace(-math.pi, math.pi, n)
    return np.column_stack((r * np.cos(phi), alpha * r * np.sin(2 * phi) + d))


def distinct_loops(traj: Trajectory, xi: np.ndarray) -> list[tuple[float, float]]:
    """(r, d) of the loops the run travels: at the start and after each event, without repeats."""
    idx = [0, *(at_index(traj, t) for t, _ in traj.events)]
    scale = max(float(np.nanmax(np.abs(xi[:, :2]))), 1.0)
    loops: list[tuple[float, float]] = []
    for i in idx:
        r, d = float(xi[i, 0]), float(xi[i, 1])
        if r > 1e-9 * scale and all(abs(r - a) + abs(d - b) > 1e-6 * scale for a, b in loops):
            loops.append((r, d))
    return loops


def _loop_axes(ax, traj: Trajectory, xi: np.ndarray, t: float) -> None:
    """Travelled path in the pre-rotated frame, the loops of the run, and the whole loop at t in black."""
    xb = rotate(traj.x, traj.theta)
    for r, d in distinct_loops(traj, xi):
        pts = loop_points(r, d, traj.alpha)
        ax.plot(pts[:, 0], pts[:, 1], color="0.75", lw=0.6, zorder=1)
    ax.plot(xb[:, 0], xb[:, 1], color="tab:blue", lw=1.4, label="travelled path", zorder=2)
    i = at_index(traj, t)
    pts = loop_points(float(xi[i, 0]), float(xi[i, 1]), traj.alpha)
    ax.plot(pts[:, 0], pts[:, 1], color="k", ls="--", lw=0.9,
            label=rf"loop at $t = {traj.t[i]:.2f}$: $r = {xi[i, 0]:.3f}$, $d = {xi[i, 1]:.3f}$", zorder=3)
    ax.plot(xb[0, 0], xb[0, 1], "o", ms=4, mfc="white", mec="k", label="start", zorder=4)
    ax.plot(0.0, 0.0, "+", ms=8, color="k", mew=1.0, zorder=4)
    ax.set_xlabel(r"$\bar x_1$ [-]")
    ax.set_ylabel(r"$\bar x_2$ [-]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(rf"figure-8 loops (13)-(14), pre-rotated by $\theta = {traj.theta:.3f}$")
    ax.legend(loc="best")


def _plain_time_axes(ax, traj: Trajectory, ylabel: str, events: bool) -> None:
    """A time axis with the events as unnamed dotted lines (or none)."""
    if events:
        _time_axes(ax, traj, ylabel, labels=False)
    else:
        ax.set_xlabel(r"$t$ [s]")
        ax.set_ylabel(ylabel)
        ax.set_xlim(*time_limits(traj))


def plot_loop(traj: Trajectory, path=None, *, t: float = 0.0):
    """The figure-8 loops of a run over its travelled path, in the pre-rotated frame (36).

    The (x1_bar, x2_bar) path is drawn over every loop the run travels (grey) and the
    whole loop (13)-(14) of the (r, d) in force at time t (black, dashed).

    Parameters
    ----------
    traj : Trajectory
        A dense run.
    path : str or pathlib.Path, optional
        Write the figure there (format from the suffix) and close it.
    t : float, default 0.0
        Time whose loop is drawn whole.

    Returns
    -------
    matplotlib.figure.Figure
        One axes: its lines are the grey loops, the path, the loop at t, the start and the origin.
    """
    check_trajectory(traj)
    t = real(t, "t")
    path = None if path is None else path_like(path, "path")
    figs = Figures(managed=path is None)
    xi = trajectory_xi(traj)
    with figs.rc_context():
        fig, ax = figs.subplots(figsize=(5.0, 4.2), layout="constrained")
        _loop_axes(ax, traj, xi, t)
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        figs.done(fig, path)
    return fig


def plot_trajectory(traj: Trajectory, path=None, *, loop: bool = True, loop_t: float = 0.0, events: bool = True):
    """Time responses of a run: x1..x5, u1, u2, ||x|| on a log scale, and the figure-8 loop.

    Parameters
    ----------
    traj : Trajectory
        A dense run (``crosschain.simulate(..., dense=True)``).
    path : str or pathlib.Path, optional
        Write the figure there (format from the suffix) and close it; without a path the
        figure stays open in pyplot (``plt.show()``).
    loop : bool, default True
        Add the panel of `plot_loop`.
    loop_t : float, default 0.0
        Time whose loop that panel draws whole.
    events : bool, default True
        Mark the switching events (dotted lines; named on the ||x|| panel).

    Returns
    -------
    matplotlib.figure.Figure
        Axes in order: x1..x5 versus t, u1 and u2 versus t, ||x|| versus t (log scale;
        the origin is reached at the last point, ||x|| = 0 is not drawn), then the loop panel.
    """
    check_trajectory(traj)
    loop, events, loop_t = flag(loop, "loop"), flag(events, "events"), real(loop_t, "loop_t")
    path = None if path is None else path_like(path, "path")
    figs = Figures(managed=path is None)
    xi = trajectory_xi(traj)
    end = traj.t_final if traj.reached else float(traj.t[-1])
    with figs.rc_context():
        fig, axes = figs.subplots(2, 2, figsize=(9.0, 6.6), layout="constrained")
        ax = axes[0, 0]
        styles = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)))
        for k in range(5):
            ax.plot(traj.t, traj.x[:, k], color=f"C{k}", ls=styles[k], label=rf"$x_{k + 1}$")
        _plain_time_axes(ax, traj, r"$x_i$ [-]", events)
        ax.set_title(r"state of (1)")
        ax.legend(loc="best", ncol=5)

        ax = axes[0, 1]
        ax.step(traj.t, traj.u[:, 0], where="post", color="C0", label=r"$u_1$")
        ax.step(traj.t, traj.u[:, 1], where="post", color="C3", ls="--", label=r"$u_2$")
        _plain_time_axes(ax, traj, r"$u_i$ [1/s]", events)
        held = "held for each sample" if traj.method == "sampled" else "event-driven"
        ax.set_title(rf"inputs $u$ of (1), {held}")
        ax.legend(loc="best")

        ax = axes[1, 0]
        norm = np.linalg.norm(traj.x, axis=1)
        keep = norm > 0.0  # the exact origin has no logarithm
        ax.semilogy(traj.t[keep], norm[keep], color="k", label=r"$\|x\|_2$")
        if events:
            _events(ax, traj, labels=True)
        if traj.reached:
            ax.axvline(end, color="tab:red", lw=0.8, label=rf"origin, $t = {end:.3f}$ s")
        ax.set_xlim(*time_limits(traj))
        ax.set_xlabel(r"$t$ [s]")
        ax.set_ylabel(r"$\|x\|_2$ [-]")
        ax.set_title(r"finite-time convergence: $\|x\|$ on a log scale")
        ax.legend(loc="lower left")

        if loop:
            _loop_axes(axes[1, 1], traj, xi, loop_t)
        else:
            axes[1, 1].remove()
        status = f"origin at t = {end:.3f} s" if traj.reached else "origin not reached"
        fig.suptitle(rf"$\alpha = {traj.alpha:g}$, $\gamma = {gamma_tex(traj.gamma)}$, {traj.method}: {status}, "
                     f"{traj.n_switches} mode changes", fontsize=9)
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        figs.done(fig, path)
    return fig


__all__ = ["ANIMATION", "EXTRA_FIGURES", "PAPER_FIGURES", "loop_points", "plot_loop", "plot_trajectory",
           "summary_figure", "trajectory_xi"]
