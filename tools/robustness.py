"""Robustness of the digital controller to input limits and measurement noise (docs/robustness.md).

A user-written exact zero-order-hold loop: the plant is (1) as printed (h1, h2 of Section II-A),
u is held for dt (the flow of (1) under constant u is affine in t, so x <- x + dt f(x, u)
is exact), the controller sees x + sigma n, n ~ N(0, I_5) drawn from a seeded generator, and
is called exactly once per sample. For every (dt, sigma) of the grid it runs the states of
``states()`` with both gamma and records

- ``sup``: max over the run of ||x||_inf (never unbounded);
- ``bound_inf``, ``bound_hom``: max of ||x||_inf and of the homogeneous size
  |x|_hom = max(|x1|, |x2|, |x3|^(1/2), |x4|^(1/3), |x5|^(1/3)) over the tail
  t in [T - T_TAIL, T] (the ultimate bound);
- ``rate``: mode changes per second over the tail, and ``peak_rate``: the most mode changes
  in any window of one second over the whole run;
- ``u_peak``: max_i |u_i| over the run (u_max = 1 must hold at every sample).

Usage: ``python tools/robustness.py [--quick] [--jobs 2] [--doc docs/robustness.md]
[--fig docs/figures/robustness.png] [--json out/robustness.json] [--from-json out/robustness.json]``
(``make robustness``; ``--from-json`` re-tabulates saved runs without simulating).
The Markdown table is printed and written between the markers of the doc.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

import crosschain

try:  # run as a script (tools/ on sys.path) or imported as tools.robustness
    from clients import paper_rhs
except ImportError:
    from tools.clients import paper_rhs

ROOT = Path(__file__).resolve().parent.parent
SIGMAS = (0.0, 1e-6, 1e-4, 1e-2)
DTS = (1e-2, 1e-3)
GAMMAS = (math.pi, 0.0)
T_RUN = 60.0  # s: every noiseless run from states() is done by ~25 s at u_max = 1
T_TAIL = 20.0  # s: the ultimate bound is the max over the last 20 s
MARK_BEGIN, MARK_END = "<!-- robustness-table: begin -->", "<!-- robustness-table: end -->"


def hom_size(x: np.ndarray) -> np.ndarray:
    """|x|_hom along axis -1: the size that matches the dilation of (1) (weights 1, 1, 2, 3, 3)."""
    a = np.abs(x)
    return np.max(np.stack([a[..., 0], a[..., 1], a[..., 2] ** 0.5, a[..., 3] ** (1 / 3),
                            a[..., 4] ** (1 / 3)]), axis=0)


def states(n_seeded: int = 4, seed: int = 21) -> np.ndarray:
    """(51) and n_seeded states uniform in [-2, 2]^5 (seeded)."""
    rng = np.random.default_rng(seed)
    return np.vstack([np.array(crosschain.PAPER_X0), rng.uniform(-2.0, 2.0, (n_seeded, 5))])


@dataclass
class RunStats:
    """One closed-loop run; see the module docstring for the quantities."""

    dt: float
    sigma: float
    gamma: float
    u_max: float | None
    state: int
    sup: float
    bound_inf: float
    bound_hom: float
    rate: float
    peak_rate: float
    u_peak: float
    n_changes: int
    done: bool
    t_done: float


def noisy_zoh_run(x0, *, dt: float, sigma: float, gamma: float, u_max: float | None, t_run: float,
                  t_tail: float, seed: int, state: int = 0, controller=None) -> RunStats:
    """One run of the user's loop: measure x + noise, u = ctrl(x_meas), hold u for dt."""
    make = controller or crosschain.DigitalController
    ctrl = make(dt, gamma=gamma, u_max=u_max)
    rng = np.random.default_rng(seed)
    n = round(t_run / dt)
    x = np.array(x0, dtype=float)
    xs = np.empty((n + 1, 5))
    xs[0] = x
    modes = np.empty(n, dtype=np.int64)
    u_peak, t_done = 0.0, math.nan
    noise = sigma * rng.standard_normal((n, 5)) if sigma > 0 else np.zeros((n, 5))
    for k in range(n):
        u = np.asarray(ctrl(x + noise[k]), dtype=float)
        modes[k] = int(ctrl.mode)
        u_peak = max(u_peak, float(np.max(np.abs(u))))
        if ctrl.done and math.isnan(t_done):
            t_done = k * dt
        x = x + dt * paper_rhs(x, u)  # exact: the flow of (1) under constant u is affine in t
        if not np.all(np.isfinite(x)):
            raise RuntimeError(f"unbounded: non-finite state at t = {(k + 1) * dt} (dt={dt}, sigma={sigma})")
        xs[k + 1] = x
    tail = xs[-round(t_tail / dt):]
    changes = np.flatnonzero(np.diff(modes)) + 1  # sample indices of mode changes
    tail_changes = np.count_nonzero(changes * dt >= t_run - t_tail)
    per_window = np.searchsorted(changes, changes + round(1.0 / dt)) - np.arange(changes.size)
    return RunStats(dt=dt, sigma=sigma, gamma=gamma, u_max=u_max, state=state,
                    sup=float(np.max(np.abs(xs))), bound_inf=float(np.max(np.abs(tail))),
                    bound_hom=float(np.max(hom_size(tail))), rate=tail_changes / t_tail,
                    peak_rate=float(per_window.max()) if changes.size else 0.0, u_peak=u_peak,
                    n_changes=int(changes.size), done=not math.isnan(t_done), t_done=t_done)


def _job(args) -> RunStats:
    i, x0, dt, sigma, gamma, u_max, t_run, t_tail = args
    seed = 1000 * i + round(-math.log10(sigma)) if sigma > 0 else 1000 * i
    return noisy_zoh_run(x0, dt=dt, sigma=sigma, gamma=gamma, u_max=u_max, t_run=t_run, t_tail=t_tail,
                         seed=seed, state=i)


def sweep(*, quick: bool = False, jobs: int = 2) -> list[RunStats]:
    xs0 = states(1 if quick else 4)
    dts = (1e-2,) if quick else DTS
    t_run, t_tail = (30.0, 10.0) if quick else (T_RUN, T_TAIL)
    grid = [(i, x0, dt, s, g, 1.0, t_run, t_tail) for dt in dts for s in SIGMAS for g in GAMMAS
            for i, x0 in enumerate(xs0)]
    grid += [(i, x0, dt, 0.0, g, None, t_run, t_tail) for dt in dts for g in GAMMAS for i, x0 in enumerate(xs0)]
    if jobs > 1:
        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            return pool.map(_job, grid, chunksize=1)
    return [_job(a) for a in grid]


def summarize(runs: list[RunStats]) -> list[dict]:
    """One row per (dt, sigma, u_max): worst case over states and gamma."""
    rows = []
    keys = sorted({(r.dt, r.sigma, r.u_max is None) for r in runs}, key=lambda k: (-k[0], k[2], k[1]))
    for dt, sigma, free in keys:
        sel = [r for r in runs if r.dt == dt and r.sigma == sigma and (r.u_max is None) == free]
        rows.append({
            "dt": dt, "sigma": sigma, "u_max": None if free else 1.0, "runs": len(sel),
            "done": sum(r.done for r in sel),
            "sup": max(r.sup for r in sel),
            "bound_inf": max(r.bound_inf for r in sel),
            "bound_hom": max(r.bound_hom for r in sel),
            "bound_hom_median": float(np.median([r.bound_hom for r in sel])),
            "ratio": (max(r.bound_hom for r in sel) / sigma ** (1 / 3)) if sigma > 0 else math.nan,
            "rate": max(r.rate for r in sel),
            "peak_rate": max(r.peak_rate for r in sel),
            "u_peak": max(r.u_peak for r in sel),
            "t_done_max": max((r.t_done for r in sel if r.done), default=math.nan),
        })
    return rows


def slopes(rows: list[dict]) -> dict[float, float]:
    """Least-squares slope of log bound_hom against log sigma (sigma > 0, u_max = 1), per dt."""
    out = {}
    for dt in sorted({r["dt"] for r in rows}, reverse=True):
        pts = [(math.log(r["sigma"]), math.log(r["bound_hom"])) for r in rows
               if r["dt"] == dt and r["sigma"] > 0 and r["u_max"] == 1.0]
        if len(pts) >= 2:
            a = np.array(pts)
            out[dt] = float(np.polyfit(a[:, 0], a[:, 1], 1)[0])
    return out


def table(rows: list[dict]) -> str:
    head = ("| dt | σ | u_max | done | sup ‖x‖∞ | ultimate ‖x‖∞ | ultimate ‖x‖hom (worst / median) "
            "| worst ‖x‖hom / σ^(1/3) | mode changes/s (tail, most in 1 s) | max ‖u‖∞ |\n"
            "|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        ratio = "-" if math.isnan(r["ratio"]) else f"{r['ratio']:.2f}"
        lines.append(
            f"| {r['dt']:g} | {r['sigma']:g} | {'none' if r['u_max'] is None else '1'} | {r['done']}/{r['runs']} "
            f"| {r['sup']:.3g} | {r['bound_inf']:.2e} | {r['bound_hom']:.2e} / {r['bound_hom_median']:.2e} "
            f"| {ratio} | {r['rate']:.2f}, {r['peak_rate']:.0f} | {r['u_peak']:.3g} |")
    sl = slopes(rows)
    lines.append("")
    lines.append("Slope of log(worst ultimate ‖x‖hom) against log(σ), u_max = 1: "
                 + ", ".join(f"dt = {dt:g}: {s:.3f}" for dt, s in sl.items()) + " (1/3 = 0.333).")
    return "\n".join(lines)


def figure(rows: list[dict], path: Path) -> None:
    """Ultimate bound, switching rate and peak input against sigma, at u_max = 1 (crosschain's style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crosschain._plotting.style import save
    from crosschain.plots import use_style

    use_style()
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.6), layout="constrained")
    for dt, mk, col in zip(sorted({r["dt"] for r in rows}, reverse=True), "os", ("C0", "C3"), strict=False):
        sel = [r for r in rows if r["dt"] == dt and r["sigma"] > 0 and r["u_max"] == 1.0]
        s = np.array([r["sigma"] for r in sel])
        kw = {"color": col, "marker": mk, "ms": 4}
        ax[0].loglog(s, [r["bound_hom"] for r in sel], "-", label=rf"$|x|_{{hom}}$ worst, dt = {dt:g} s", **kw)
        ax[0].loglog(s, [r["bound_hom_median"] for r in sel], ":", label=rf"$|x|_{{hom}}$ median, dt = {dt:g} s",
                     **kw)
        ax[0].loglog(s, [r["bound_inf"] for r in sel], "--", label=rf"$\|x\|_\infty$ worst, dt = {dt:g} s", **kw)
        ax[1].semilogx(s, [r["rate"] for r in sel], "-", label=f"last {T_TAIL:g} s, dt = {dt:g} s", **kw)
        ax[1].semilogx(s, [r["peak_rate"] for r in sel], ":", label=f"most in 1 s, dt = {dt:g} s", **kw)
        ax[2].semilogx(s, [r["u_peak"] for r in sel], "-", label=f"dt = {dt:g} s", **kw)
    s = np.array([1e-6, 1e-2])
    ax[0].loglog(s, s ** (1 / 3), "k:", label=r"$\sigma^{1/3}$")
    ax[0].loglog(s, s, "k-.", label=r"$\sigma$")
    ax[0].set(xlabel=r"noise $\sigma$ [-]", ylabel=f"ultimate bound over the last {T_TAIL:g} s [-]",
              title=r"ultimate bound, $u_{max} = 1$")
    ax[1].set(xlabel=r"noise $\sigma$ [-]", ylabel="mode changes [1/s]", title=r"switching rate, $u_{max} = 1$")
    ax[2].axhline(1.0, color="k", ls="--", lw=0.8, label=r"limit $u_{max} = 1$")
    ax[2].set(xlabel=r"noise $\sigma$ [-]", ylabel=r"peak $\|u\|_\infty$ over the run [1/s]",
              title="input against its limit", ylim=(0, 1.25))
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=6.5)
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path, dpi=110)


def write_doc(doc: Path, text: str) -> None:
    src = doc.read_text()
    if MARK_BEGIN not in src or MARK_END not in src:
        raise SystemExit(f"{doc}: markers {MARK_BEGIN} / {MARK_END} not found")
    pre, rest = src.split(MARK_BEGIN, 1)
    _, post = rest.split(MARK_END, 1)
    doc.write_text(f"{pre}{MARK_BEGIN}\n{text}\n{MARK_END}{post}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="one state and dt = 1e-2 only")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--doc", type=Path, default=None, help="Markdown file whose table section is rewritten")
    p.add_argument("--fig", type=Path, default=None)
    p.add_argument("--json", type=Path, default=None, help="write every run here")
    p.add_argument("--from-json", type=Path, default=None, help="re-tabulate the runs of an earlier --json")
    a = p.parse_args(argv)
    if a.jobs < 1:
        print("robustness: --jobs must be >= 1", file=sys.stderr)
        return 2
    if a.from_json:
        try:
            runs = [RunStats(**r) for r in json.loads(a.from_json.read_text())["runs"]]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"robustness: --from-json {a.from_json}: {exc}", file=sys.stderr)
            return 2
    else:
        runs = sweep(quick=a.quick, jobs=a.jobs)
    rows = summarize(runs)
    text = table(rows)
    print(text)
    if a.doc:
        write_doc(a.doc, text)
    if a.fig:
        figure(rows, a.fig)
    if a.json and not a.from_json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"rows": rows, "runs": [asdict(r) for r in runs]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
