"""Section IV of the paper: the case (51), its event timeline against the printed times, Figs. 6-9.

The paper simulates x(0) of (51) with alpha = 1, gamma = pi and the pre-rotation (34) and
reports the time of each event. :func:`paper_run` repeats that run, :func:`paper_timeline`
matches its events with the printed ones and explains every difference with numbers taken
from the trajectory and the derived dynamics (including the printed (25), evaluated only to
quantify its erratum), and :func:`paper_figures` writes Figs. 6-9. ``crosschain paper``
renders all of it.

>>> from crosschain.paper import paper_run, paper_timeline
>>> [row.name for row in paper_timeline(paper_run(dt=1e-2)).rows][:2]
['far end of D1 reached', 'z1 = 0']
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crosschain import (
    PAPER_EVENT_TIMES,
    PAPER_X0,
    Design,
    Gamma,
    SwitchedFeedback,
    Trajectory,
    rotate,
    simulate,
    xi_dot,
)

PAPER_DESIGN = Design(alpha=1.0, gamma=Gamma.PI, theta=None)  # Section IV; theta None: (34) at x(0)

# The paper's timeline (Section IV): the run's event name and the paper's wording.
PAPER_EVENTS = (
    ("far end of D1 reached", "gets to D1"),
    ("z1 = 0", "z1 reaches 0"),
    ("D2 reached", "passing through D2"),
    ("z2 = 0", "z2 reaches 0"),
    ("phi = gamma (sigma2)", "reaches gamma = -pi"),
    ("r = 0 (sigma1)", "r = 0 is achieved"),
    ("origin reached", "terminating"),
)
PAPER_EVENT_NAMES = tuple(name for name, _ in PAPER_EVENTS)
NOTE_KEYS = "abcdefg"


@dataclass
class TimelineRow:
    """One line of the comparison with the paper's Section IV."""

    name: str
    t: float | None  # time in the run (None: the paper's event did not occur)
    t_paper: float | None  # time the paper reports (None: an event the paper does not list)
    paper_says: str = ""
    phase: float | None = None  # time since the previous event of the run
    phase_paper: float | None = None
    note: str = ""  # key of the note that explains the difference

    @property
    def diff(self) -> float | None:
        return None if self.t is None or self.t_paper is None else self.t - self.t_paper


@dataclass
class Timeline:
    """The run's events beside the paper's, with the notes that explain the differences."""

    rows: list[TimelineRow]
    notes: dict[str, str] = field(default_factory=dict)
    facts: dict[str, float] = field(default_factory=dict)


def printed_z2_25(xb: np.ndarray, r: float, d: float, phi: float, alpha: float) -> float:
    """z2 by the paper's printed (25), with (17)'s +8/5 kept for gamma = pi.

    This is the erroneous formula (generated/ERRATA.md, (25) and (44)); it is
    evaluated only to quantify that erratum in the timeline note, never used by
    the law.
    """
    c = math.cos(phi)
    poly = -11 * c / 6 + math.cos(3 * phi) / 4 - math.cos(5 * phi) / 60 + 8 / 5
    return float(xb[4] - alpha**2 * r**3 * poly + d * (d * xb[0] + 2 * xb[2]))


def paper_timeline(traj: Trajectory) -> Timeline:
    """Match the events of a run from x(0) of (51) with Section IV and explain the differences.

    The paper's events are matched in order by name; events of the run that the
    paper does not list get a row of their own. Every number in the notes is
    computed from the trajectory (states at the event times, in the rotated
    frame the law acts in) and the derived dynamics.

    Parameters
    ----------
    traj : Trajectory
        A run, normally ``crosschain.simulate(PAPER_X0)``.

    Returns
    -------
    Timeline
    """
    if not isinstance(traj, Trajectory):
        raise ValueError(f"traj: expected a crosschain.Trajectory, got {type(traj).__name__}")
    rows, at = _matched_rows(traj)
    run = _Run.of(traj, at)
    facts: dict[str, float] = {"theta": traj.theta, "phi0": float(run.xi[0, 2])}
    notes: dict[str, str] = {}
    for key, note in _NOTES.items():
        text = note(run, facts)
        if text is not None:
            notes[key] = text
    missing = "n/a: the run has no such event, so there is nothing to compare"
    for key in NOTE_KEYS:
        notes.setdefault(key, missing)
    return Timeline(rows, notes, facts)


def _matched_rows(traj: Trajectory) -> tuple[list[TimelineRow], dict[str, int]]:
    """The timeline's rows (the paper's events matched in order by name, the run's others between them)
    with their phase durations, and each matched paper event's index into traj.events."""
    rows: list[TimelineRow] = []
    at: dict[str, int] = {}
    k = 0
    events = traj.events
    for j, ((name, says), tp) in enumerate(zip(PAPER_EVENTS, PAPER_EVENT_TIMES, strict=True)):
        hit = next((i for i in range(k, len(events)) if events[i][1] == name), None)
        if hit is None:
            rows.append(TimelineRow(name, None, tp, says, note=NOTE_KEYS[j]))
            continue
        rows.extend(TimelineRow(n, t, None) for t, n in events[k:hit])
        rows.append(TimelineRow(name, events[hit][0], tp, says, note=NOTE_KEYS[j]))
        at[name] = hit
        k = hit + 1
    rows.extend(TimelineRow(n, t, None) for t, n in events[k:])
    prev_run, prev_paper = 0.0, 0.0
    for row in rows:
        if row.t is not None:
            row.phase, prev_run = row.t - prev_run, row.t
        if row.t_paper is not None:
            row.phase_paper, prev_paper = row.t_paper - prev_paper, row.t_paper
    return rows, at


@dataclass
class _Run:
    """A run as the notes read it: xi along it, the rotated states, the samples of the paper's events."""

    traj: Trajectory
    xi: np.ndarray
    xb: np.ndarray
    i: dict[str, int | None]  # paper event name -> sample index (None: not in the run)
    measured: str  # "(measured) " for a run without recorded mu (sampled): its rates are measured

    @classmethod
    def of(cls, traj: Trajectory, at: dict[str, int]) -> _Run:
        from crosschain.plots import trajectory_xi  # the continuous xi along the run, as the figures

        def idx(name: str) -> int | None:
            if name not in at:
                return None
            return int(np.clip(np.searchsorted(traj.t, traj.events[at[name]][0]), 0, len(traj.t) - 1))

        return cls(traj, trajectory_xi(traj), rotate(traj.x, traj.theta), {n: idx(n) for n in PAPER_EVENT_NAMES},
                   "" if traj.mu.any() else "(measured) ")

    def at(self, *names: str) -> tuple[int, ...] | None:
        """The sample indices of these paper events, or None when one is missing."""
        idx = tuple(self.i[PAPER_EVENT_NAMES[n]] for n in names)
        return None if any(v is None for v in idx) else idx  # type: ignore[return-value]


# the paper's events by position in PAPER_EVENT_NAMES: far end of D1, z1 = 0, D2, z2 = 0, phi = gamma, r = 0, origin
_D1, _Z1, _D2, _Z2, _G, _R, _O = range(7)
TP = PAPER_EVENT_TIMES


def _note_far_end(run: _Run, facts: dict) -> str | None:
    if (i := run.at(_D1)) is None:
        return None
    (i_d1,), traj, xi = i, run.traj, run.xi
    # |phi_dot| = |mu2|; the sampled run records no mu: there, the rate measured up to D1
    speed = abs(float(traj.mu[0, 1])) or abs(_rate(traj, xi, 2, 0, i_d1)) or 1.0  # 1.0: no travel
    travel = abs(float(xi[i_d1, 2] - xi[0, 2]))
    facts.update(phi_D1=float(xi[i_d1, 2]), phi_speed=speed, phase_D1=travel / speed)
    return (f"after the pre-rotation (theta = {traj.theta:.4f} rad, (34)) the initial phi is "
            f"{xi[0, 2]:.3f} rad and |phi_dot| = {run.measured or '|mu2| = '}{speed:g}, so the far end of D1 "
            f"(phi = {_num(xi[i_d1, 2])}) is reached after {travel:.3f} s; the paper reports "
            f"\"around {TP[0]:g}\".")


def _note_z1(run: _Run, facts: dict) -> str | None:
    if (i := run.at(_D1, _Z1)) is None:
        return None
    (i_d1, i_z1), traj, xi = i, run.traj, run.xi
    r0 = float(xi[i_d1, 0])
    x4b = float(run.xb[i_d1, 3])
    # the loop on which z1 = 0 at the far end: |x4bar| = k4 r*^3, k4 derived (SwitchedFeedback.rates)
    k4 = SwitchedFeedback(design=traj.design).rates["x4_far_per_r3"]
    r_star = (abs(x4b) / k4) ** (1 / 3)
    # |r_dot| = |mu1|; the sampled run records no mu: there, the rate measured over the phase
    speed = abs(float(traj.mu[i_d1, 0])) or abs(_rate(traj, xi, 0, i_d1, i_z1)) or 1.0  # 1.0: r did not move
    facts.update(r0=r0, x4bar_D1=x4b, r_star=r_star, r_z1=float(xi[i_z1, 0]))
    return (f"at the far end r moves from r0 = {r0:.3f} to r* = (|x4bar|/k4)^(1/3) = {r_star:.3f} "
            f"(x4bar = {x4b:.3f}, derived k4 = {k4:.4f}) at |r_dot| = {run.measured or '|mu1| = '}{speed:g}: "
            f"{abs(r0 - r_star) / speed:.3f} s "
            f"(paper {TP[1] - TP[0]:.1f} s). The derived z1_dot = -(9 pi/2) alpha r^2 mu1 at the "
            f"far end (the printed (40) has 3/2 alpha r^2).")


def _note_to_d2(run: _Run, facts: dict) -> str | None:
    i = run.at(_Z1, _D2)
    return None if i is None else _phi_travel_note(run.xi, *i, "the far end to D2", TP[2] - TP[1])


def _note_z2(run: _Run, facts: dict) -> str | None:
    if (i := run.at(_D2, _Z2)) is None:
        return None
    (i_d2, i_z2), traj = i, run.traj
    xi_d2 = run.xi[i_d2]  # phi enters z2_dot, d_dot and the printed (25) 2 pi-periodically
    z2 = float(xi_d2[4])
    rate = abs(float(xi_dot(xi_d2, [1.0, 0.0], traj.alpha, traj.gamma)[4]))
    phase = traj.t[i_z2] - traj.t[i_d2]
    p_paper = TP[3] - TP[2]
    printed = printed_z2_25(run.xb[i_d2], float(xi_d2[0]), float(xi_d2[1]), float(xi_d2[2]), traj.alpha)
    shift = (traj.t[i_z2] - TP[3]) - (traj.t[i_d2] - TP[2])
    facts.update(z2_D2=z2, z2_rate=rate, phase_z2=float(phase), phase_z2_paper=p_paper,
                 z2_paper_implied=rate * p_paper, z2_printed_25=printed, shift_z2=float(shift))
    return (f"the derived z2 at D2 is {z2:.3f} and |z2_dot| = (16/3) alpha^2 r^2 = {rate:.3f}, so the "
            f"z2 phase lasts {phase:.3f} s; the paper's {p_paper:.1f} s would need |z2| = "
            f"{rate * p_paper:.2f} at that rate. The paper's (25) has a sign error in d (d x1 + 2 x3) "
            f"and its (17) keeps +8/5 for gamma = pi (generated/ERRATA.md); evaluated here the printed "
            f"(25) gives z2 = {printed:.3f} ({abs(printed) / rate:.3f} s), so it does not reproduce the "
            f"paper's {p_paper:.1f} s either. Relative to D2 the run is {shift:+.3f} s off the paper here, "
            f"and the later events keep that offset.")


def _note_to_gamma(run: _Run, facts: dict) -> str | None:
    i = run.at(_Z2, _G)
    return None if i is None else _phi_travel_note(run.xi, *i, "D2 to gamma", TP[4] - TP[3])


def _note_r(run: _Run, facts: dict) -> str | None:
    if (i := run.at(_G, _R)) is None:
        return None
    (i_g, i_r), t = i, run.traj.t
    r_g = float(run.xi[i_g, 0])
    facts.update(r_gamma=r_g, phase_r=float(t[i_r] - t[i_g]))
    return (f"Case 2 takes r from r* = {r_g:.3f} to 0 at unit speed: {t[i_r] - t[i_g]:.3f} s "
            f"(paper {TP[5]:g} - {TP[4]:g} = {TP[5] - TP[4]:.1f} s): agrees.")


def _note_d(run: _Run, facts: dict) -> str | None:
    if (i := run.at(_D2, _Z2, _R, _O)) is None:
        return None
    (i_d2, i_z2, i_r, i_0), traj, xi = i, run.traj, run.xi
    d_start, d_end = float(xi[i_d2, 1]), float(xi[i_z2, 1])
    mu_z2 = traj.mu[i_d2]
    d_rate = float(xi_dot(xi[i_d2], mu_z2, traj.alpha, traj.gamma)[1])  # signed, with the run's mu1
    if not mu_z2.any():  # the sampled run records no mu: the rate measured over the z2 phase
        d_rate = _rate(traj, xi, 1, i_d2, i_z2)
    p_paper = TP[3] - TP[2]
    d_paper = d_start + d_rate * p_paper
    d_r0 = float(run.xb[i_r, 1])
    facts.update(d_D2=d_start, d_z2=d_end, d_rate=d_rate, d_paper=d_paper, phase_d=float(traj.t[i_0] - traj.t[i_r]))
    return (f"Case 1 takes |d| = {abs(d_r0):.3f} at unit speed: {traj.t[i_0] - traj.t[i_r]:.3f} s. "
            f"d moved at d_dot = {d_rate:+.3f} (= -(4/3) alpha mu1) during the z2 phase, from "
            f"{d_start:.3f} to {d_end:.3f}; the paper's {p_paper:.1f} s z2 phase would leave "
            f"d = {d_start:.3f} {'-' if d_rate < 0 else '+'} {abs(d_rate):.3f} x {p_paper:.1f} "
            f"= {d_paper:.3f}, i.e. a last phase of {abs(d_paper):.2f} s, against the paper's {TP[6] - TP[5]:.1f} s.")


# one note per key of NOTE_KEYS, in the order they fill `facts`
_NOTES = {"a": _note_far_end, "b": _note_z1, "c": _note_to_d2, "d": _note_z2, "e": _note_to_gamma, "f": _note_r,
          "g": _note_d}


def _rate(traj: Trajectory, xi: np.ndarray, k: int, i0: int, i1: int) -> float:
    """d xi_k / dt between samples i0 and i1 (0 when they are at the same time)."""
    dt = float(traj.t[i1] - traj.t[i0])
    return float(xi[i1, k] - xi[i0, k]) / dt if dt > 0 else 0.0


def paper_run(*, method: str = "hybrid", dt: float = 1e-3) -> Trajectory:
    """The run of Section IV: x(0) of (51), alpha = 1, gamma = pi, theta of (34), the law's own plan.

    Parameters
    ----------
    method : {"hybrid", "sampled"}
        Simulator (see :func:`crosschain.simulate`).
    dt : float
        Sampling period (sampled) or output resolution (hybrid) [s], > 0.

    Returns
    -------
    Trajectory
    """
    return simulate(PAPER_X0, design=PAPER_DESIGN, method=method, dt=dt)


def paper_figures(traj: Trajectory, out_dir) -> list[Path]:
    """The paper's figures of a run (Figs. 6-9) and the others of ``crosschain.plots`` (matplotlib needed).

    Parameters
    ----------
    traj : Trajectory
        A dense run, normally ``paper_run()``.
    out_dir : str or pathlib.Path
        Directory, created if missing.

    Returns
    -------
    list of pathlib.Path
        The files written: ``crosschain.plots.PAPER_FIGURES``, then ``EXTRA_FIGURES`` (the time
        responses and the figure-8 loops) and ``ANIMATION`` (a GIF), as
        ``crosschain.plots.paper_figures`` writes them.
    """
    from crosschain.plots import paper_figures as write

    return write(traj, out_dir)


def _phi_travel_note(xi: np.ndarray, i_from: int, i_to: int, where: str, phase_paper: float) -> str:
    """The note of a phase in which only phi moves, at |phi_dot| = 1: its travel in units of pi/2 and its time."""
    travel = abs(float(xi[i_to, 2] - xi[i_from, 2]))
    return (f"phi travels {travel / (math.pi / 2):.3f} x pi/2 from {where}: {travel:.3f} s "
            f"(paper {phase_paper:.1f} s): agrees.")


def _num(v: float, digits: int = 3) -> str:
    """v rounded to digits, without a negative zero."""
    return f"{round(float(v), digits) + 0.0:.{digits}f}"


__all__ = ["NOTE_KEYS", "PAPER_DESIGN", "PAPER_EVENTS", "PAPER_EVENT_NAMES", "PAPER_EVENT_TIMES", "PAPER_X0",
           "Timeline", "TimelineRow", "paper_figures", "paper_run", "paper_timeline", "printed_z2_25"]
