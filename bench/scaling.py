"""Section 6: time per state vs batch size; reach time vs ||x0|| (figures docs/figures/bench_*.png)."""

from __future__ import annotations

import math
from pathlib import Path

import _common
import numpy as np
from _common import BOX, SEED, log, pyplot, save_figure, stats, timed
from controller import backends

import crosschain
from crosschain.montecarlo import final_tolerance

NAME = "scaling"


def _batch(quick: bool, fig_dir: Path) -> dict:
    K, C, _F, name, par, casadi_batch = backends()
    sizes = [1, 10, 100, 1_000, 10_000] + ([] if quick else [100_000, 1_000_000])
    rng = np.random.default_rng(SEED + 1)
    fns = {
        "NumPy (generated)": lambda X: K(X),
        "CasADi map (VM)": lambda X: casadi_batch(name, X, *par),
        "CasADi map (compiled)": lambda X: casadi_batch(name, X, *par, compiled=True),
        "C batch (ctypes)": lambda X: C.call_batch(X),
    }
    res: dict[str, list[float]] = {k: [] for k in fns}
    for n in sizes:
        X = rng.uniform(-BOX, BOX, size=(n, 5))
        for k, fn in fns.items():
            r = timed(lambda fn=fn, X=X: fn(X), min_time_s=0.02 if quick else 0.1, max_number=2000,
                      repeat=3)
            res[k].append(r["best"] / n)
    log("  per-state time vs batch size: " + ", ".join(
        f"{k} {v[-1] * 1e9:.0f} ns at {sizes[-1]:.0e}" for k, v in res.items()))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for (k, v), mk in zip(res.items(), "osd^", strict=True):
        ax.loglog(sizes, np.array(v) * 1e6, marker=mk, label=k)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.text(sizes[0], 1.05, "1 µs a state (1e6 states/s)", color="grey", fontsize=8, va="bottom")
    ax.set_xlabel("states in the batch")
    ax.set_ylabel("time per state [µs]")
    ax.set_title("u = K(x): time per state vs batch size")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    figure = save_figure(fig, fig_dir / "bench_batch_scaling.png")
    return {"batch_scaling": {"sizes": sizes, "s_per_state": res, "figure": figure}}


def _reach(quick: bool, fig_dir: Path) -> dict:
    from crosschain._law.feedback import homogeneous_size

    n = 40 if quick else 400
    rng = np.random.default_rng(SEED + 2)
    dirs = rng.standard_normal((n, 5))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    scales = 10.0 ** rng.uniform(-2, 3, n)
    X0 = dirs * scales[:, None]
    T = np.full(n, math.nan)
    for i, x0 in enumerate(X0):
        # judged as the Monte-Carlo judges: within final_tolerance(x0), which grows like the rounding of large loops
        tr = crosschain.simulate(x0, dense=False, t_max=1e5, tol=final_tolerance(x0))
        if tr.reached:
            T[i] = tr.t_final
    norms = np.linalg.norm(X0, axis=1)
    hs = np.array([homogeneous_size(x) for x in X0])
    ok = np.isfinite(T)
    plt = pyplot()
    # large states: the reach time grows like c s (s the homogeneous size); small ones: the
    # travel along the loop takes O(1) whatever the size (phi has weight 0 in the dilation)
    big = ok & (hs > 10.0)
    c_fit = float(np.median((T[big] - 2 * math.pi) / hs[big])) if np.any(big) else math.nan
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    a1.loglog(norms[ok], T[ok], ".", ms=4)
    a1.axhline(2 * math.pi, color="k", ls="--", lw=0.8, label=r"$2\pi$")
    xs = np.logspace(-2, 3, 50)
    a1.loglog(xs, xs, "k:", lw=0.8, label=r"$\|x_0\|$")
    a1.set_xlabel(r"$\|x_0\|_2$ [-]")
    a1.set_ylabel("reach time, hybrid [s]")
    a1.set_title(r"reach time vs $\|x_0\|$ ($\alpha = 1$, $\gamma = \pi$, $\theta$ of (34))")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend()
    a2.loglog(hs[ok], T[ok], ".", ms=4)
    ss = np.logspace(math.log10(max(hs[ok].min(), 1e-3)), math.log10(hs[ok].max()), 50)
    a2.loglog(ss, 2 * math.pi + c_fit * ss, "k--", lw=0.8, label=rf"$2\pi + {c_fit:.2f}\,s$ (median fit, s > 10)")
    a2.set_xlabel(r"homogeneous size s = max(|x1|, |x2|, |x3|$^{1/2}$, |x4|$^{1/3}$, |x5|$^{1/3}$) [-]")
    a2.set_ylabel("reach time, hybrid [s]")
    a2.set_title("against the dilation of (1)")
    a2.grid(True, which="both", alpha=0.3)
    a2.legend()
    figure = save_figure(fig, fig_dir / "bench_reach_time.png")
    q = T[ok] / (2 * math.pi + hs[ok])
    log(f"  reach time vs size: {int(ok.sum())}/{n} reached; T / (2 pi + s) in [{q.min():.2f}, {q.max():.2f}]; "
        f"fit T ~ 2 pi + {c_fit:.2f} s for s > 10")
    return {"reach_scaling": {"n": n, "reached": int(ok.sum()), "norms": norms.tolist(), "hsize": hs.tolist(),
                              "t_final": [None if not math.isfinite(t) else float(t) for t in T],
                              "t_over_2pi_plus_s": stats(q.tolist()), "c_fit": c_fit,
                              "figure": figure}}


def run(quick: bool) -> dict:
    return {**_batch(quick, _common.FIG_DIR), **_reach(quick, _common.FIG_DIR)}


def rows(res: dict) -> list[tuple[str, str, str, str]]:
    return []  # figures only
