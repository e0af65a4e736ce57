"""Switches and reach time of the switched feedback against the size of x0 (docs/montecarlo.md).

Draws N states x0 = l v / ||v||, v uniform in [-1, 1]^5, with log10 l uniform in
[-2, 3] (seeded), simulates each with the hybrid simulator, and compares the
reach time with the time the structure of the law predicts, in closed form
from x0 alone (no integration): the phase sequence travel -> z1 at the far end
of D1 -> travel -> z2 at D2 -> travel -> Case 2 -> Case 1, whose durations are
the rates of the derived mu-dynamics (see :func:`plan_times`).

Usage: ``python tools/montecarlo_scaling.py [--n 2000] [--seed 11] [--jobs 2]
[--out docs/figures/montecarlo_scaling.png] [--doc docs/montecarlo.md]``. Prints a summary table
(Markdown), which --doc writes between the page's markers.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import sys
from functools import partial
from pathlib import Path

import numpy as np

import crosschain
from crosschain._law.feedback import homogeneous_size
from crosschain.montecarlo import final_tolerance

ROOT = Path(__file__).resolve().parent.parent
HALF_PI = 0.5 * math.pi


def _sgnp(v: float) -> float:
    return 1.0 if v >= 0 else -1.0


def _cbrt(v: float) -> float:
    return math.copysign(abs(v) ** (1.0 / 3.0), v)


def plan_times(x0, alpha: float, gamma: float) -> dict:
    """Closed-form reach times of the law's plans from x0 (r > 0 after the pre-rotation).

    Every rate is generated (``crosschain_rates_<g>``: k4 = ``x4_far_per_r3``, g2u = ``z2_d2``, and
    the c of the far ends: ``SwitchedFeedback.rates``), the plan the law picks is the law's own
    generated cost (``SwitchedFeedback.plan_cost``), and d_dot comes from the generated xi_dot: nothing is retyped.

    Plans (derive/law.py): ``near`` (the paper's: travel to the nearer far end of
    D1 and move r to r* there), ``consistent`` (the far end on the side of
    sgn(z1), where r* = (r^3 + |z1|/k4)^(1/3) >= r), ``grow`` (enlarge r at
    phi = gamma first, then the consistent plan). Each is the sum of

    - travel: |Delta phi| at unit speed (mu2 = +-1): to the far end, pi/2 to D2,
      pi/2 back to phi = gamma;
    - z1 at the far end: |r - r*| (r_dot = +-mu1), which also moves z2 by
      (z2_dot / r_dot) = 3 c r^2, i.e. by c (r*^3 - r^3) (c: ``c_far_plus``/``c_far_minus``);
    - z2 at D2: |z2| / (g2u r*^2), during which d moves at d_dot = +-(4/3) alpha mu1 (xi_dot);
    - Case 2: r* (r_dot = -1 at phi = gamma); Case 1: |d| (x2 -> 0 at unit speed).

    Returns
    -------
    dict
        ``near``, ``consistent``, ``grow`` (nan when not applicable), ``choice``
        (the plan the law's cost picks: 0 near, 1 consistent, 2 grow) and
        ``predicted`` (the time of that plan).
    """
    x0 = np.asarray(x0, dtype=float)
    a = float(alpha)
    g = crosschain.Gamma.of(gamma)
    gc = g.center
    theta = crosschain.prerotation_angle(x0)
    r, d, phi, z1, z2 = crosschain.to_xi(crosschain.rotate(x0, theta), a, g)
    psi = phi - gc
    K = crosschain.SwitchedFeedback(alpha=a, gamma=g, theta=theta)
    rates = K.rates  # generated: derive/law.py switching_rates
    k4 = rates["x4_far_per_r3"]  # |x4 - z1| = k4 r^3 at the far end (16)
    g2u = rates["z2_d2"]  # |z2_dot / mu1| = g2u r^2 at D2
    c_far = {1.0: rates["c_far_plus"], -1.0: rates["c_far_minus"]}  # dz2 = c_s (r_to^3 - r_from^3)

    def after_far_end(side: float, r_from: float, r_to: float, x4_far: float, z2_now: float, d_now: float):
        """Time from arriving at the far end (on `side`) to the origin."""
        if r_to <= 0.0:
            return math.inf
        z2p = z2_now + c_far[side] * (r_to**3 - r_from**3)
        b = _sgnp(x4_far)  # the law's branch at the far end: D2 is reached at psi = b pi / 2
        phi2 = gc + b * HALF_PI
        t_z2 = abs(z2p) / (g2u * r_to**2)
        d_rate = float(crosschain.xi_dot([1.0, d, phi2, 0.0, 0.0], [1.0, 0.0], a, g)[1])  # d_dot per mu1 at D2
        dp = d_now + d_rate * _sgnp(z2p) * t_z2  # mu1 = sgn(z2) in the z2 phase
        return abs(r_from - r_to) + HALF_PI + t_z2 + HALF_PI + r_to + abs(dp)

    def far_plan(side: float, r_now: float, psi_now: float, z2_now: float) -> tuple[float, float]:
        x4_far = z1 + side * k4 * r_now**3  # x4_bar on arrival (z1 is constant while travelling)
        r_star = _cbrt(abs(x4_far) / k4)
        return abs(side * math.pi - psi_now) + after_far_end(side, r_now, r_star, x4_far, z2_now, d), r_star

    s_near, s_con = _sgnp(psi), _sgnp(z1)
    t_near, _ = far_plan(s_near, r, psi, z2)
    t_con, _ = far_plan(s_con, r, psi, z2)
    rg = _cbrt(abs(z2) / g2u)
    t_grow = math.nan
    if rg > r * (1 + 1e-9):
        # at phi = gamma with r = rg the law re-plans; psi = 0 there, so sgn(psi) = +1
        t_after, _ = far_plan(s_con, rg, 0.0, z2)
        t_grow = abs(psi) + (rg - r) + t_after
    # the plan the law's cost picks (the generated steps of the law itself, derive/law.py)
    choice = int(K.plan_cost(x0)["choice"])
    predicted = (t_near, t_con, t_grow)[choice]
    best = float(np.nanmin([t_near, t_con, t_grow]))
    return {"near": t_near, "consistent": t_con, "grow": t_grow, "choice": choice, "predicted": predicted,
            "best": best, "r": float(r), "psi": float(psi)}


def _one(x0, alpha: float, gamma: float) -> tuple[float, int, bool, dict]:
    # judged as the Monte-Carlo judges: within final_tolerance(x0), which grows like the rounding of large loops
    traj = crosschain.simulate(x0, alpha=alpha, gamma=gamma, dense=False, t_max=1e7, tol=final_tolerance(x0))
    return traj.t_final, traj.n_switches, traj.reached, plan_times(x0, alpha, gamma)


def draw(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v = rng.uniform(-1.0, 1.0, (n, 5))
    lam = 10.0 ** rng.uniform(-2.0, 3.0, n)
    return v / np.linalg.norm(v, axis=1, keepdims=True) * lam[:, None]


def run(n: int, seed: int, alpha: float, gamma: float, jobs: int) -> dict:
    X = draw(n, seed)
    work = partial(_one, alpha=alpha, gamma=gamma)
    if jobs > 1:
        with multiprocessing.get_context().Pool(jobs) as pool:
            out = pool.map(work, X, chunksize=25)
    else:
        out = [work(x) for x in X]
    return {
        "x0": X, "norm": np.linalg.norm(X, axis=1), "hsize": np.array([homogeneous_size(x) for x in X]),
        "T": np.array([o[0] for o in out]), "switches": np.array([o[1] for o in out]),
        "reached": np.array([o[2] for o in out]),
        "pred": np.array([o[3]["predicted"] for o in out]), "near": np.array([o[3]["near"] for o in out]),
        "choice": np.array([o[3]["choice"] for o in out]), "best": np.array([o[3]["best"] for o in out]),
    }


def envelope(hs: np.ndarray, T: np.ndarray, travel_max: float) -> float:
    """Smallest c with T <= travel_max + c s over the sample (the homogeneous part of the time)."""
    return float(np.max((T - travel_max) / hs))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=2000, help="states per gamma (default 2000)")
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--alpha", type=float, default=1.0)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", default=str(ROOT / "docs" / "figures" / "montecarlo_scaling.png"))
    p.add_argument("--doc", type=Path, default=None, help="Markdown page whose table (between markers) is rewritten")
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crosschain._plotting.style import save
    from crosschain.plots import use_style

    use_style()

    results = {g: run(args.n, args.seed, args.alpha, g, args.jobs) for g in (0.0, math.pi)}
    fig, axs = plt.subplots(2, 3, figsize=(16, 8.5), layout="constrained")
    ax = axs[:, :2]
    colors = {0.0: "tab:blue", math.pi: "tab:orange"}
    names = {0.0: r"$\gamma = 0$", math.pi: r"$\gamma = \pi$"}
    rows = ["| gamma | reached | max mode changes | max \\|T/T_pred - 1\\| | near / consistent / grow chosen "
            "| T min / median / max [s] | c in T <= 3 pi + c s | median T_best [s] | T > 1.01 T_best |",
            "|---|---|---|---|---|---|---|---|---|"]
    for g, res in results.items():
        ok = res["reached"]
        rel = np.abs(res["T"][ok] / res["pred"][ok] - 1.0)
        slow = np.mean(res["T"][ok] > 1.01 * res["best"][ok])
        counts = [int(np.sum(res["choice"] == k)) for k in range(3)]
        c = envelope(res["hsize"][ok], res["T"][ok], 3 * math.pi)
        T = res["T"][ok]
        rows.append(f"| {'pi' if g else '0'} | {ok.sum()}/{ok.size} | {res['switches'].max()} | {rel.max():.2e} | "
                    f"{counts[0]} / {counts[1]} / {counts[2]} | {T.min():.3f} / {np.median(T):.2f} / {T.max():.1f} | "
                    f"{c:.2f} | {np.median(res['best'][ok]):.2f} | {100 * slow:.1f} % |")
        kw = {"s": 6, "alpha": 0.5, "color": colors[g], "label": names[g]}
        jitter = (0.15 if g else -0.15)
        ax[0, 0].scatter(res["norm"], res["switches"] + jitter, **kw)
        ax[0, 1].scatter(res["norm"], res["T"], **kw)
        ax[1, 0].scatter(res["hsize"], res["T"], **kw)
        ax[1, 1].scatter(res["pred"][ok], res["T"][ok], **kw)
        ratio = res["T"][ok] / res["best"][ok]
        axs[0, 2].hist(ratio, bins=np.logspace(0, math.log10(max(ratio.max(), 1.01)) + 0.01, 40), histtype="step",
                       color=colors[g], label=names[g])
        axs[1, 2].scatter(res["best"][ok], res["T"][ok], **kw)
        s_line = np.logspace(-2, 3, 100)
        ax[1, 0].plot(s_line, 3 * math.pi + c * s_line, color=colors[g], lw=1,
                      label=rf"$3\pi + {c:.2f}\,s$ ({names[g]})")
    ax[0, 0].axhline(8, color="k", ls="--", lw=1, label="8: the paper's sequence + D exit")
    ax[0, 0].axhline(10, color="k", ls=":", lw=1, label="10: with the loop enlargement")
    ax[0, 0].set(xscale="log", xlabel=r"$\|x_0\|_2$ [-]", ylabel="mode changes",
                 title=r"mode changes ($\gamma = 0$ drawn 0.15 lower, $\pi$ 0.15 higher)")
    ax[0, 1].set(xscale="log", yscale="log", xlabel=r"$\|x_0\|_2$ [-]", ylabel="reach time T [s]",
                 title="reach time")
    ax[1, 0].set(xscale="log", yscale="log", xlabel="homogeneous size s of x0 [-]", ylabel="reach time T [s]",
                 title="reach time vs homogeneous size")
    lim = [min(r["pred"].min() for r in results.values()), max(r["pred"].max() for r in results.values())]
    ax[1, 1].plot(lim, lim, "k--", lw=1, label=r"$T = T_{pred}$")
    ax[1, 1].set(xscale="log", yscale="log", xlabel=r"$T_{pred}$ (closed form from x0) [s]",
                 ylabel="T simulated [s]", title="simulated vs predicted")
    axs[0, 2].set(xscale="log", yscale="log", xlabel=r"$T / T_{best}$ [-]", ylabel="states",
                  title="law's plan vs the fastest of its three plans")
    blim = [min(r["best"].min() for r in results.values()), max(r["T"].max() for r in results.values())]
    axs[1, 2].plot(blim, blim, "k--", lw=1, label=r"$T = T_{best}$")
    axs[1, 2].set(xscale="log", yscale="log", xlabel=r"$T_{best}$ = min(near, consistent, grow) [s]",
                  ylabel="T simulated [s]", title="reach time vs the fastest plan")
    for a_ in axs.flat:
        a_.legend(fontsize=7, loc="best")
        a_.grid(True, which="both", alpha=0.3)
    fig.suptitle(rf"Hybrid closed loop, $\alpha = {args.alpha}$: {args.n} states per $\gamma$")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save(fig, out, dpi=110)
    print("\n".join(rows))
    print(f"\nfigure: {out}", file=sys.stderr)
    if args.doc:
        sys.path.insert(0, str(ROOT))
        from tools._pages import write_between

        write_between(args.doc, "montecarlo-scaling", "\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
