"""Sections 4/5: reach time of the switched (and the tuned) law over the minimum time under the same
bounds (its own input box, and the frame-free ||u|| <= 1 at equal authority).

At equal authority four laws are compared on the same states and the same T_opt: the paper's law
(default design, and fine-tuned at T max||u||), and the unit-input law u = K(x) / ||K(x)||
(Design(unit_input=True): the same paths at ||u|| = 1 throughout; default design, and fine-tuned).
The target key ``t_ratio_opt_norm_tuned_median`` is the fine-tuned **unit-input** law; the paper's
law fine-tuned is ``t_ratio_opt_norm_paper_tuned_median``."""

from __future__ import annotations

import math
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _common import BOX, SEED, fmt, log, stats

import crosschain
from crosschain.optimal import min_time, min_time_norm, switched_bounds
from crosschain.tuning import tune

NAME = "optimal"
# key -> (op, value, unit, what), the protocol of bench/run.py (the equal-authority targets)
TARGETS = {"t_ratio_opt_norm_tuned_median": ("<=", 2.0, "", "unit-input law (u = K/||K||), fine-tuned: T / T_opt at "
                                                            "||u|| <= 1, median")}
LAWS = ("paper_default", "paper_fine", "unit_default", "unit_fine")  # the equal-authority comparison
# the digital controller in a plain zero-order-hold loop: DigitalController(dt, unit_input=True) on the
# fine-tuned unit-input design, against the paper's law fine-tuned at T max||u|| (the baseline), each at
# ||u|| <= 1 (the paper's law's reach time scaled by its peak norm), on the same T_opt
DIGITAL_DTS = (1e-2, 1e-3)
DIGITAL_TARGET = 1.5
for _dt in DIGITAL_DTS:
    TARGETS[f"digital_unit_ratio_median_{_dt:g}"] = (
        "<=", DIGITAL_TARGET, "", f"DigitalController(dt={_dt:g}, unit_input=True), fine-tuned design: T / T_opt "
        "at ||u|| <= 1 in a ZOH loop, median")


def _digital(x0, design, dt: float) -> tuple[float, float, bool]:
    """(reach time, peak ||u||, done to 1e-6 on the plant) of DigitalController(dt, design=design) in a ZOH loop."""
    ctrl = crosschain.DigitalController(dt, design=design)
    x, n, peak = np.array(x0, dtype=float), 0, 0.0
    while not ctrl.done and n < 200_000:
        u = ctrl(x)
        peak = max(peak, math.hypot(float(u[0]), float(u[1])))
        x = crosschain.flow_constant_input(x, u, dt)
        n += 1
    return n * dt, peak, bool(ctrl.reached and np.abs(x).max() <= 1e-6)


def _digital_rows(x0, unit_design, paper_design, t_opt: float, ok: bool) -> dict:
    out = {}
    for dt in DIGITAL_DTS:
        for law, design in (("unit", unit_design), ("paper", paper_design)):
            t, peak, done = _digital(x0, design, dt)
            # at equal authority: the same samples' path run at peak ||u|| = 1 takes t * peak ((1) is driftless;
            # the continuous rows' T max||u||); the unit-input law's peak is 1 to rounding
            out[f"digital_{law}_{dt:g}"] = dict(t=t, peak=peak, done=done,
                                                 ratio=t * peak / t_opt if ok and done else math.nan)
    return out


def _quality_one(x0) -> dict:
    """Switched, tuned, and the minimum time under each one's own input bounds, for one state."""
    x0 = np.asarray(x0, dtype=float)
    t_start = time.perf_counter()
    out: dict = {"x0": x0.tolist()}
    tr = crosschain.simulate(x0, dt=1e-3)
    out["t_switched"] = tr.t_final
    if not tr.reached:
        out["error"] = "switched law did not reach the origin"
        return out
    b = switched_bounds(tr)
    opt = min_time(x0, *b, theta=tr.theta, guesses=[tr])
    out.update(bounds=list(b), theta=tr.theta, t_opt=opt.T, opt_success=opt.success, opt_guess=opt.guess,
               opt_all=opt.all_T, ratio=tr.t_final / opt.T if opt.success else math.nan)
    c = tune(x0)
    trt = crosschain.simulate(x0, alpha=c.alpha, gamma=c.gamma, theta=c.theta, direction=c.direction,
                              d2_point=c.d2_point, dt=1e-3)
    bt = switched_bounds(trt)
    optt = min_time(x0, *bt, theta=trt.theta, guesses=[trt])
    out.update(t_tuned=trt.t_final, t_tuned_own_plan=c.t_first_plan,
               tuned=dict(alpha=c.alpha, gamma=c.gamma, theta=c.theta, direction=c.direction,
                          d2_point=c.d2_point),
               tuned_reproduces=bool(trt.t_final == c.t_final), bounds_tuned=list(bt), t_opt_tuned=optt.T,
               opt_tuned_success=optt.success,
               ratio_tuned=trt.t_final / optt.T if optt.success else math.nan)
    # equal actuator authority: ||u|| <= 1 in every frame, each law's path run at peak norm 1
    cn = tune(x0, objective="normalized", search="fine")  # the finest search
    trn = crosschain.simulate(x0, alpha=cn.alpha, gamma=cn.gamma, theta=cn.theta, direction=cn.direction,
                              d2_point=cn.d2_point, dt=1e-3)
    # the unit-input law u = K(x)/||K(x)||: the same paths at ||u|| = 1 (its reach time is already at the bound)
    tru = crosschain.simulate(x0, design=crosschain.Design(unit_input=True), dt=1e-3)
    cu = tune(x0, objective="normalized", search="fine", unit_input=True)
    truf = crosschain.simulate(x0, design=cu.design, dt=1e-3)
    # T_opt as before the unit-input law (guesses: the default and the fine-tuned paper law). Adding the
    # fine-tuned unit-input trajectory as a third guess changed no T_opt of the 100 states by more than
    # 1.3e-10 (relative; measured 2026-12-16) and costs one more IPOPT solve a state, so it is not a guess here
    optn = min_time_norm(x0, 1.0, guesses=[tr, trn])
    ok = optn.success
    out.update(u_peak=tr.u_peak, u_peak_tuned=trt.u_peak, t_opt_norm=optn.T, opt_norm_success=ok,
               opt_norm_guess=optn.guess, opt_norm_all=optn.all_T,
               tuned_norm=dict(alpha=cn.alpha, gamma=cn.gamma, theta=cn.theta, direction=cn.direction,
                               d2_point=cn.d2_point),
               t_tuned_norm=trn.t_final, u_peak_tuned_norm=trn.u_peak,
               tuned_norm_reproduces=bool(trn.t_final == cn.t_final and trn.u_peak == cn.u_peak),
               t_tuned_norm_own_plan=cn.t_first_plan, t_default_norm=tr.t_final * tr.u_peak,
               ratio_norm=tr.t_final * tr.u_peak / optn.T if ok else math.nan,
               ratio_norm_tuned=cn.score / optn.T if ok else math.nan,
               ratio_norm_time_tuned=trt.t_final * trt.u_peak / optn.T if ok else math.nan,
               t_unit_default=tru.t_final, u_peak_unit_default=tru.u_peak, t_unit_fine=cu.t_final,
               u_peak_unit_fine=truf.u_peak, unit_fine_reproduces=bool(truf.t_final == cu.t_final),
               tuned_unit=dict(alpha=cu.alpha, gamma=cu.gamma, theta=cu.theta, direction=cu.direction,
                               d2_point=cu.d2_point),
               ratio_norm_unit=tru.t_final / optn.T if ok and tru.reached else math.nan,
               ratio_norm_unit_tuned=cu.t_final / optn.T if ok else math.nan)
    out.update(_digital_rows(x0, cu.design, cn.design, optn.T, ok))
    out["elapsed_s"] = time.perf_counter() - t_start
    return out


def _paper_fine_T() -> float:
    """Discretisation: T_opt of the paper's case again on a twice finer grid (N = 120)."""
    tr = crosschain.simulate(crosschain.PAPER_X0, dt=1e-3)
    return min_time(crosschain.PAPER_X0, *switched_bounds(tr), theta=tr.theta, N=120, guesses=[tr]).T


def run(quick: bool) -> dict:
    from crosschain.montecarlo import draw_states

    n = 1 if quick else 100
    states = [np.array(crosschain.PAPER_X0), *draw_states(n, SEED, BOX)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(2) as pool:
        fine_T = pool.submit(_paper_fine_T)  # alongside the states: it is as long as two of them
        rows = list(pool.map(_quality_one, states))
        fine_T = fine_T.result()
    wall = time.perf_counter() - t0
    paper, mc_rows = rows[0], rows[1:]
    ratios = [r.get("ratio", math.nan) for r in mc_rows]
    ratios_t = [r.get("ratio_tuned", math.nan) for r in mc_rows]
    gains = [r["t_switched"] / r["t_tuned"] for r in mc_rows if "t_tuned" in r]
    # what the plan search (direction of travel, point of D2) adds to tuning alpha, gamma, theta
    plan_gains = [r["t_tuned_own_plan"] / r["t_tuned"] for r in mc_rows if "t_tuned" in r]
    forced = sum(1 for r in mc_rows if "tuned" in r and (r["tuned"]["direction"] or r["tuned"]["d2_point"]))
    s, st = stats(ratios), stats(ratios_t)
    below = [r for r in mc_rows if math.isfinite(r.get("ratio", math.nan)) and r["ratio"] < 1.0]
    sn, snt, sntt, snu, snut = (stats([r.get(k, math.nan) for r in mc_rows])
                                for k in ("ratio_norm", "ratio_norm_tuned", "ratio_norm_time_tuned", "ratio_norm_unit",
                                          "ratio_norm_unit_tuned"))
    laws = dict(zip(LAWS, (sn, snt, snu, snut), strict=True))
    gains_n = [r["t_default_norm"] / (r["t_tuned_norm"] * r["u_peak_tuned_norm"]) for r in mc_rows
               if "t_tuned_norm" in r]
    below_n = [r for r in mc_rows
               for k in ("ratio_norm", "ratio_norm_tuned", "ratio_norm_unit", "ratio_norm_unit_tuned")
               if math.isfinite(r.get(k, math.nan)) and r[k] < 1.0]
    log(f"  T_switched / T_opt: paper {paper['ratio']:.3f} (N=60: T_opt {paper['t_opt']:.4f}, N=120: "
        f"{fine_T:.4f}); {n} states median {s.get('median', math.nan):.3f} max {s.get('max', math.nan):.3f} "
        f"min {s.get('min', math.nan):.3f}; tuned median {st.get('median', math.nan):.3f}; "
        f"failures {n - s['n']} / {n - st['n']}; {wall:.1f} s")
    log(f"  at ||u|| <= 1: paper {paper.get('ratio_norm', math.nan):.3f} -> tuned "
        f"{paper.get('ratio_norm_tuned', math.nan):.3f}; {n} states median {sn.get('median', math.nan):.3f} -> "
        f"{snt.get('median', math.nan):.3f} (time-tuned {sntt.get('median', math.nan):.3f}); failures "
        f"{n - sn['n']}")
    log("  equal authority, median (p90): " + "; ".join(
        f"{k} {v.get('median', math.nan):.3f} ({v.get('p90', math.nan):.3f})" for k, v in laws.items()))
    return {
        "t_ratio_opt_paper": paper["ratio"],
        "t_opt_paper": paper["t_opt"],
        "t_opt_paper_N120": fine_T,
        "t_switched_paper": paper["t_switched"],
        "t_ratio_opt_median": s.get("median", math.nan),
        "t_ratio_opt_max": s.get("max", math.nan),
        "t_ratio_opt_min": s.get("min", math.nan),
        "t_ratio_opt": s,
        "t_ratio_opt_tuned_paper": paper.get("ratio_tuned", math.nan),
        "t_ratio_opt_tuned_median": st.get("median", math.nan),
        "t_ratio_opt_tuned": st,
        "tuned_speedup_median": float(np.median(gains)) if gains else math.nan,
        "tuned_speedup": stats(gains),
        "tuned_speedup_paper": paper["t_switched"] / paper["t_tuned"],
        "tuned_paper": paper.get("tuned"),
        "tuned_plan_speedup_median": float(np.median(plan_gains)) if plan_gains else math.nan,
        "tuned_plan_speedup": stats(plan_gains),
        "tuned_forced_plan_states": forced,
        # the same at equal actuator authority (||u|| <= 1, min_time_norm; objective "normalized")
        "t_ratio_opt_norm_paper": paper.get("ratio_norm", math.nan),
        "t_opt_norm_paper": paper.get("t_opt_norm", math.nan),
        "t_ratio_opt_norm_median": sn.get("median", math.nan),
        "t_ratio_opt_norm_max": sn.get("max", math.nan),
        "t_ratio_opt_norm": sn,
        # the paper's law fine-tuned at T max||u|| (the target key until the unit-input law)
        "t_ratio_opt_norm_paper_tuned_paper": paper.get("ratio_norm_tuned", math.nan),
        "t_ratio_opt_norm_paper_tuned_median": snt.get("median", math.nan),
        "t_ratio_opt_norm_paper_tuned": snt,
        # the target: the unit-input law u = K/||K|| fine-tuned (its reach time is at ||u|| = 1)
        "t_ratio_opt_norm_tuned_paper": paper.get("ratio_norm_unit_tuned", math.nan),
        "t_ratio_opt_norm_tuned_median": snut.get("median", math.nan),
        "t_ratio_opt_norm_tuned": snut,
        "t_ratio_opt_norm_unit_median": snu.get("median", math.nan),
        "t_ratio_opt_norm_unit_paper": paper.get("ratio_norm_unit", math.nan),
        "t_ratio_opt_norm_laws": laws,
        "unit_fine_reproduces": all(r.get("unit_fine_reproduces", False) for r in rows),
        "t_ratio_opt_norm_time_tuned_median": sntt.get("median", math.nan),
        "t_ratio_opt_norm_time_tuned": sntt,
        "tuned_norm_speedup_median": float(np.median(gains_n)) if gains_n else math.nan,
        "tuned_norm_speedup": stats(gains_n),
        "tuned_norm_paper": paper.get("tuned_norm"),
        "quality_opt_norm_failures": n - sn["n"],
        "quality_norm_ratio_below_1": len(below_n),
        "quality_states": n,
        "quality_opt_failures": n - s["n"],
        "quality_opt_tuned_failures": n - st["n"],
        "quality_ratio_below_1": len(below),
        "quality_wall_s": wall,
        "quality_N": 60,
        "quality_rows": rows,
        **_digital_summary(mc_rows),
    }


def _digital_summary(mc_rows: list) -> dict:
    """Per dt and law: the median (and p90) T / T_opt at ||u|| <= 1, and how many runs were done to 1e-6."""
    out = {}
    for dt in DIGITAL_DTS:
        for law in ("unit", "paper"):
            cells = [r[f"digital_{law}_{dt:g}"] for r in mc_rows if f"digital_{law}_{dt:g}" in r]
            st = stats([c["ratio"] for c in cells])
            out[f"digital_{law}_ratio_{dt:g}"] = st
            out[f"digital_{law}_ratio_median_{dt:g}"] = st.get("median", math.nan)
            out[f"digital_{law}_done_{dt:g}"] = [sum(c["done"] for c in cells), len(cells)]
            out[f"digital_{law}_peak_max_{dt:g}"] = max((c["peak"] for c in cells), default=math.nan)
    log("  digital, equal authority, median T/T_opt: " + "; ".join(
        f"dt {dt:g}: unit {out[f'digital_unit_ratio_median_{dt:g}']:.3f} "
        f"({out[f'digital_unit_done_{dt:g}'][0]}/{out[f'digital_unit_done_{dt:g}'][1]} done), paper fine-tuned "
        f"{out[f'digital_paper_ratio_median_{dt:g}']:.3f}" for dt in DIGITAL_DTS))
    return out


def rows(res: dict) -> list[tuple[str, str, str, str]]:
    out = []
    if "t_ratio_opt_median" in res:
        n = res["quality_states"]
        out.append(("T_switched / T_opt, paper's case", fmt(res["t_ratio_opt_paper"]), ">= 1",
                    "minimum time under the law's own input bounds"))
        out.append((f"T_switched / T_opt, {n} states of [-2, 2]^5, median (max)",
                    f"{fmt(res['t_ratio_opt_median'])} ({fmt(res['t_ratio_opt_max'])})", ">= 1", ""))
        out.append(("tuned law: T_tuned / T_opt, median", fmt(res["t_ratio_opt_tuned_median"]), ">= 1",
                    f"tuning shortens the reach time {fmt(res['tuned_speedup_median'])}x (median); the plan "
                    f"search's share {fmt(res['tuned_plan_speedup_median'])}x, max "
                    f"{fmt(res['tuned_plan_speedup'].get('max', math.nan))}x"))
    if "t_ratio_opt_norm_median" in res:
        out.append(("at equal authority ‖u‖ <= 1: T_switched max‖u‖ / T_opt, paper (median)",
                    f"{fmt(res['t_ratio_opt_norm_paper'])} ({fmt(res['t_ratio_opt_norm_median'])})", ">= 1",
                    f"the time-tuned law: median {fmt(res['t_ratio_opt_norm_time_tuned_median'])}"))
        laws = res.get("t_ratio_opt_norm_laws", {})
        pt = laws.get("paper_fine", {})
        out.append(("paper's law fine-tuned at equal authority (`objective=\"normalized\"`), median (p90)",
                    f"{fmt(pt.get('median', math.nan))} ({fmt(pt.get('p90', math.nan))})", ">= 1",
                    f"{fmt(res['tuned_norm_speedup_median'])}x faster than the default at the same ‖u‖ (median)"))
        ud, uf = laws.get("unit_default", {}), laws.get("unit_fine", {})
        met = math.isfinite(res["t_ratio_opt_norm_tuned_median"]) and res["t_ratio_opt_norm_tuned_median"] <= 2.0
        out.append(("**unit-input law** u = K/‖K‖ (`Design(unit_input=True)`), fine-tuned: T / T_opt, median (p90)",
                    f"{fmt(uf.get('median', math.nan))} ({fmt(uf.get('p90', math.nan))})",
                    f"<= 2 {'(met)' if met else '(**missed**)'}",
                    f"default design {fmt(ud.get('median', math.nan))} (p90 {fmt(ud.get('p90', math.nan))}); the "
                    "same paths as the paper's law at ‖u‖ = 1 throughout"))
    for dt in DIGITAL_DTS:
        key = f"digital_unit_ratio_median_{dt:g}"
        if key not in res:
            continue
        st, base = res[f"digital_unit_ratio_{dt:g}"], res[f"digital_paper_ratio_{dt:g}"]
        done, n = res[f"digital_unit_done_{dt:g}"]
        met = math.isfinite(res[key]) and res[key] <= DIGITAL_TARGET and done == n
        out.append((f"**DigitalController(dt={dt:g}, unit_input=True)**, fine-tuned design, ZOH loop: T / T_opt at "
                    f"‖u‖ <= 1, median (p90); done to 1e-6",
                    f"{fmt(res[key])} ({fmt(st.get('p90', math.nan))}); {done}/{n}",
                    f"<= {DIGITAL_TARGET:g}, all done {'(met)' if met else '(**missed**)'}",
                    f"paper's law fine-tuned in the same loop {fmt(base.get('median', math.nan))} "
                    f"(p90 {fmt(base.get('p90', math.nan))}), peak ‖u‖ {fmt(res[f'digital_unit_peak_max_{dt:g}'])}"))
    return out
