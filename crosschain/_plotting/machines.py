"""The machines of Fig. 1 on the move: an animation per system and the error per iteration (log scale).

The snake's three links and their wheels, the tractor and its two trailers, the body's axes, the
ball with its axes and its contact path, the Monge system's curve (x, y) with its tangent slope p.
Every drawing is computed from the state alone, with the system's parameters.
"""

from __future__ import annotations

import numpy as np

from crosschain._model.rotation import quat_to_matrix
from crosschain._plotting.style import Figures


def _e(a) -> np.ndarray:
    return np.array([np.cos(a), np.sin(a)])


def snake_shape(system, q) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(links as (2, 2) segments, wheels as (2, 2) axle segments) of the snake at q."""
    x, y, th, q1, q2 = q
    h = (system.h0, system.h1, system.h2)
    heads = (th, th + q1, th + q1 + q2)
    centre = np.array([x, y])
    links, wheels = [], []
    front = centre + h[0] * _e(heads[0])
    for hk, a in zip(h, heads, strict=True):
        centre = front - hk * _e(a)
        back = front - 2 * hk * _e(a)
        links.append(np.array([front, back]))
        n = 0.35 * min(h) * np.array([-np.sin(a), np.cos(a)])
        wheels.append(np.array([centre - n, centre + n]))
        front = back
    return links, wheels


def trailer_shape(system, q) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(bars and bodies as polylines, axles as segments) of the tractor and trailers at q."""
    x1, x2, phi, t1, t2 = q
    p0 = np.array([x1, x2])
    h1 = p0 - system.d0 * _e(phi)
    p1 = h1 - system.l1 * _e(t1)
    h2 = p1 - system.d1 * _e(t1)
    p2 = h2 - system.l2 * _e(t2)
    w = 0.25 * min(system.l1, system.l2)
    lines, axles = [np.array([p0, h1, p1, h2, p2])], []
    for p, a in ((p0, phi), (p1, t1), (p2, t2)):
        f, n = w * _e(a), w * np.array([-np.sin(a), np.cos(a)])
        lines.append(np.array([p + f + n, p + f - n, p - f - n, p - f + n, p + f + n]))
        axles.append(np.array([p - 1.3 * n, p + 1.3 * n]))
    return lines, axles


def states_on(system, result, times) -> np.ndarray:
    """States at ``times``: the flow of the held input from the last grid point before each."""
    t, u = np.asarray(result.t), np.asarray(result.u).reshape(-1, 2)
    q = getattr(result, "q", None)
    q = np.asarray(q) if q is not None and len(q) == len(t) else system.rollout(result.q0, t, u)
    if not len(u):
        return np.repeat(q[:1], len(times), axis=0)
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(u) - 1)
    return np.array([system.flow(q[i], u[i], s - t[i]) for i, s in zip(idx, times, strict=True)])


def _draw_planar(ax, system, s, trace, target):
    name = system.name
    if name == "snake":
        links, wheels = snake_shape(system, s)
        for seg in links:
            ax.plot(seg[:, 0], seg[:, 1], "-", color="0.2", lw=3)
        for seg in wheels:
            ax.plot(seg[:, 0], seg[:, 1], "-", color="C3", lw=2)
        ghost, _ = snake_shape(system, target)
    elif name == "trailer":
        lines, axles = trailer_shape(system, s)
        for seg in lines:
            ax.plot(seg[:, 0], seg[:, 1], "-", color="0.2", lw=1.5)
        for seg in axles:
            ax.plot(seg[:, 0], seg[:, 1], "-", color="C3", lw=2.5)
        ghost, _ = trailer_shape(system, target)
    else:  # monge: the curve (x, y) and the tangent of slope p at the point
        ax.plot(s[0] + np.array([-0.2, 0.2]), s[1] + s[2] * np.array([-0.2, 0.2]), "C3", lw=2)
        ghost = [np.array([target[:2], target[:2] + 0.2 * np.array([1.0, target[2]])])]
    for seg in ghost:
        ax.plot(seg[:, 0], seg[:, 1], ":", color="m", lw=1)
    ax.plot(trace[:, 0], trace[:, 1], "k", lw=0.8)


def _draw_attitude(ax, system, s, trace, target):
    quat, centre = (s[2:], np.array([s[0], s[1], 0.0])) if system.name == "sphere" else (s[:4], np.zeros(3))
    R = quat_to_matrix(quat)
    for col, c in zip(range(3), ("r", "g", "b"), strict=True):
        tip = centre + R[:, col]
        ax.plot([centre[0], tip[0]], [centre[1], tip[1]], [centre[2], tip[2]], c, lw=2)
    Rt = quat_to_matrix(target[2:] if system.name == "sphere" else target[:4])
    tc = np.array([target[0], target[1], 0.0]) if system.name == "sphere" else np.zeros(3)
    for col in range(3):
        tip = tc + Rt[:, col]
        ax.plot([tc[0], tip[0]], [tc[1], tip[1]], [tc[2], tip[2]], ":", color="m", lw=1)
    if system.name == "sphere":
        ax.plot(trace[:, 0], trace[:, 1], np.zeros(len(trace)), "k", lw=0.8)


def _extent(system, states) -> np.ndarray:
    """Every point drawn for these states (the bodies, not only the reference point)."""
    if system.name == "body":
        return np.array([[-1.0, -1.0], [1.0, 1.0]])
    if system.name in ("snake", "trailer"):
        shape = snake_shape if system.name == "snake" else trailer_shape
        return np.vstack([seg for s in states for part in shape(system, s) for seg in part])
    return np.vstack([states[:, :2] - 1.0, states[:, :2] + 1.0])


def animate_system(system, result, path, *, frames: int = 60, fps: int = 15) -> None:
    """GIF of the machine following a steering plan (the target drawn dotted)."""
    with Figures(managed=False).rc_context():
        from matplotlib.animation import FuncAnimation, PillowWriter
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        t = np.asarray(result.t)
        times = np.linspace(t[0], t[-1], frames)
        states = states_on(system, result, times)
        target = np.asarray(result.q_target)
        fig = Figure(figsize=(5, 5))
        FigureCanvasAgg(fig)
        attitude = system.name in ("sphere", "body")
        ax = fig.add_subplot(projection="3d") if attitude else fig.add_subplot()
        pts = _extent(system, np.vstack([states, target[None, :]]))
        span = max(float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])), 1.0) / 2 + 0.5
        cx, cy = (pts[:, 0].max() + pts[:, 0].min()) / 2, (pts[:, 1].max() + pts[:, 1].min()) / 2

        def draw(k):
            ax.cla()
            ax.set_xlim(cx - span, cx + span)
            ax.set_ylim(cy - span, cy + span)
            trace = states[:k + 1, :2]
            if attitude:
                ax.set_zlim(-span, span)
                _draw_attitude(ax, system, states[k], trace, target)
            else:
                ax.set_aspect("equal")
                _draw_planar(ax, system, states[k], trace, target)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.set_title(f"{system.name}, t = {times[k]:.2f} s")
            return []

        anim = FuncAnimation(fig, draw, frames=frames, blit=False)
        anim.save(str(path), writer=PillowWriter(fps=fps))


def plot_iterations(system, result, *, path=None):
    """The error per iteration on a log scale: the homogeneous size of each iterate (the result's sizes)."""
    figs = Figures(managed=path is None)
    with figs.rc_context():
        fig, ax = figs.subplots(figsize=(5, 3.5), layout="constrained")
        sizes = np.asarray(getattr(result, "sizes", []), dtype=float)
        k = np.arange(len(sizes))
        ok = np.isfinite(sizes) & (sizes > 0)
        ax.semilogy(k[ok], sizes[ok], "o-")
        ax.axhline(result.tol, color="0.5", ls=":", label="tol")
        ax.set_xlabel("iteration")
        ax.set_ylabel("size of the error")
        ax.set_title(f"{system.name}: {'reached' if result.reached else 'not reached'}")
        ax.legend()
        figs.done(fig, path)
    return fig


__all__ = ["animate_system", "plot_iterations", "snake_shape", "states_on", "trailer_shape"]
