"""The result of a closed-loop run, and the recorder both simulators fill."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from crosschain._core.design import Design, DesignFields
from crosschain._core.kernels import MODE_CASE
from crosschain._core.modes import REVERSAL, event_name

__all__ = ["Recorder", "Trajectory"]


@dataclass
class Trajectory(DesignFields):
    """A closed-loop run of (1).

    Attributes
    ----------
    t : numpy.ndarray, shape (m,)
        Sample times (every switching instant is a sample).
    x : numpy.ndarray, shape (m, 5)
        States of (1).
    u : numpy.ndarray, shape (m, 2)
        Inputs applied from each sample on.
    mu : numpy.ndarray, shape (m, 2)
        New inputs of (27) (zero in Cases 0, 1 and 4, which act on u directly).
    case : numpy.ndarray, shape (m,)
        Case 0-4 of Section III-D.
    mode : numpy.ndarray, shape (m,)
        Mode of the law (values of crosschain.Mode).
    events : list of (float, str)
        Every mode change: time and what was reached (crosschain.Mode's table), and every
        reversal of the direction of travel within a mode ("travel reversed").
    reached : bool
        True only when the run ended at the origin within t_max with max_i |x_final_i| <= tol.
    t_final : float
        First time the origin is reached (nan if not reached).
    x_final : numpy.ndarray, shape (5,)
        Last state.
    n_switches : int
        Number of mode changes, reversals included (``len(events)``).
    method : str
        "hybrid" or "sampled".
    design : Design
        The law's design (alpha, gamma, theta, plan), theta fixed; ``alpha``, ``gamma``,
        ``theta``, ``direction``, ``d2_point`` read it.
    x0 : numpy.ndarray, shape (5,)
        Initial state.
    tol : float
        The reach tolerance the run was judged by: reached requires max_i |x_final_i| <= tol.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    mu: np.ndarray
    case: np.ndarray
    mode: np.ndarray
    events: list[tuple[float, str]]
    reached: bool
    t_final: float
    x_final: np.ndarray
    n_switches: int
    method: str = "hybrid"
    design: Design = field(default_factory=lambda: Design(theta=0.0))
    x0: np.ndarray = field(default_factory=lambda: np.zeros(5))
    tol: float = 1e-6

    @property
    def u_applied(self) -> np.ndarray:
        """The inputs of the samples before t_final (all samples when not reached), shape (k, 2).

        The sample at t_final records u = 0 at the origin; it is not an input of the run.
        """
        return self.u[self.t < self.t_final] if self.reached else self.u

    @property
    def u_peak(self) -> float:
        """max ||u|| over ``u_applied`` (rotation invariant).

        The travel phases vary u, so it is exact only as fine as the output (dense, dt).
        Since (1) is driftless, ``t_final * u_peak`` is the reach time of the same path with
        the inputs scaled to peak norm 1.
        """
        u = self.u_applied
        return float(np.max(np.hypot(u[:, 0], u[:, 1]))) if u.size else 0.0

    def plot(self, **kw):
        """Plot the run: ``crosschain.plots.plot_trajectory(self, **kw)`` (needs matplotlib)."""
        from crosschain._plotting import figures  # lazily: matplotlib only when a run is drawn

        return figures.plot_trajectory(self, **kw)


class Recorder:
    """Collects the samples and the mode changes of either simulator."""

    def __init__(self) -> None:
        self.blocks: list[tuple] = []  # (t, x, u, mu, mode) as given: stacked once, in result()
        self.events: list[tuple[float, str]] = []
        self.last_mode: int | None = None
        self.last_direction = 0.0
        self.last_added: tuple[int, int] | None = None

    def add(self, t, x, u, mu, mode) -> None:
        """Samples at t (a time, or n times with x (n, 5)); u (2,) or (n, 2), mu (2,), one mode.

        The arrays are copied into the trajectory by :meth:`result` (the caller may reuse them
        only after that).
        """
        self.blocks.append((t, x, u, mu, int(mode)))

    def switch(self, t: float, mode: int, direction: float = 0.0) -> None:
        """A new phase in ``mode`` at t; ``direction``: sign of the travel (0: none or unknown).

        A mode change is an event; so is a reversal of the travel's direction within a mode.
        """
        if self.last_mode is not None:
            if mode != self.last_mode:
                self.events.append((float(t), event_name(self.last_mode, mode)))
            elif direction and self.last_direction and direction != self.last_direction:
                self.events.append((float(t), REVERSAL))
        self.last_mode, self.last_direction = int(mode), direction

    def result(self, reached: bool, t_final: float, x_final, *, method: str, design: Design,
               x0: np.ndarray, tol: float) -> Trajectory:
        sizes = [1 if np.ndim(b[0]) == 0 else len(b[0]) for b in self.blocks]
        n = sum(sizes)
        t, x, u, mu = np.empty(n), np.empty((n, 5)), np.empty((n, 2)), np.empty((n, 2))
        mode = np.empty(n, dtype=int)
        i = 0
        for size, (bt, bx, bu, bmu, bmode) in zip(sizes, self.blocks, strict=True):
            j = i + size  # one slice assignment a field: a block's constant u, mu, mode broadcast
            t[i:j], x[i:j], u[i:j], mu[i:j], mode[i:j] = bt, bx, bu, bmu, bmode
            i = j
        return Trajectory(
            t=t, x=x, u=u, mu=mu, case=np.asarray(MODE_CASE)[mode], mode=mode,
            events=self.events, reached=bool(reached), t_final=float(t_final),
            x_final=np.asarray(x_final, dtype=float), n_switches=len(self.events), method=method,
            design=design, x0=x0, tol=tol)

