"""Bench section ``closed``: the closed-form phases (derive/phases.py, crosschain._sim.hybrid).

Each figure is measured in the same run as its baseline, the implementation before the
closed forms (bench/hybrid_spectral.py: hand-written durations, Chebyshev integration of
the travel phases, one NumPy law call a phase):

- the paper's case (51): crosschain.simulate (the target), the engine with dense samples (dt = 1e-3) and
  events only, each as the best CPU time of this process;
- the 10,000-state Monte-Carlo of box 2 (seed 20240) on 2 processes, batch engine; the
  baseline's per-state time on a subset, extrapolated to 10,000 states on 2 ideal cores;
- ``tune``'s grid (136 candidates) a state, batch engine, against the same grid run
  candidate by candidate on the baseline;
- quality: ``tune(x0, objective="normalized", search="fine")`` on the 100 bench states, for the
  paper's law and (the target key) the unit-input law ``unit_input=True``, against the minimum
  time at ||u|| <= 1 (crosschain.optimal.min_time_norm).
"""

from __future__ import annotations

import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _common import BOX, SEED, stats, timed

import crosschain
from crosschain._law.feedback import SwitchedFeedback
from crosschain._sim.batch import run_batch
from crosschain._sim.hybrid import dense_samples, run_phases
from crosschain.montecarlo import default_t_max, draw_states, run_montecarlo, succeeded
from crosschain.tuning import DEFAULT_ALPHAS, DEFAULT_REFINE, default_thetas, tune

PLANS = tuple((dr, d2) for dr in (0, 1, -1) for d2 in (0, 1, -1))

NAME = "closed"
# key -> (op, value, unit, what), the protocol of bench/run.py (the (51) and the equal-authority targets)
TARGETS = {"closed_paper_simulate_ms": ("<=", 0.5, "ms", "(51): crosschain.simulate, hybrid, dense output"),
           "closed_mc_10000_s": ("<=", 3.0, "s", "10,000-state Monte-Carlo of box 2 on 2 cores"),
           "closed_tune_ms": ("<=", 50.0, "ms", "tune() a state"),
           "t_ratio_opt_norm_fine_median": ("<=", 2.0, "", "unit-input law (u = K/||K||), fine tuning: T / T_opt at "
                                                           "||u|| <= 1, median")}


def _best_of(fn, repeat: int) -> float:
    """Best CPU time of this process over repeat calls (one thread: the machine is shared, and wall
    time would count the other jobs)."""
    return timed(fn, min_time_s=0.0, max_number=1, repeat=repeat, clock=time.process_time)["best"]


def _engine(x0, dense: bool):
    K = SwitchedFeedback.for_initial_state(x0)
    run = run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps, t_max=100.0)
    if dense:
        return run, dense_samples(run, 1e-3)
    return run, None


def _paper(quick: bool) -> dict:
    from hybrid_spectral import spectral_hybrid

    x0 = np.array(crosschain.PAPER_X0)
    K = SwitchedFeedback.for_initial_state(x0)
    rep = 5 if quick else 50
    out = {
        "closed_paper_ms": _best_of(lambda: _engine(x0, True), rep) * 1e3,
        "closed_paper_events_ms": _best_of(lambda: _engine(x0, False), rep) * 1e3,
        "closed_paper_simulate_ms": _best_of(lambda: crosschain.simulate(x0), rep) * 1e3,
        "baseline_paper_ms": _best_of(lambda: spectral_hybrid(K, x0, 1e-3, 100.0, True), rep) * 1e3,
        "baseline_paper_events_ms": _best_of(lambda: spectral_hybrid(K, x0, 1e-3, 100.0, False), rep) * 1e3,
    }
    run, _ = _engine(x0, False)
    old = spectral_hybrid(K, x0, 1e-3, 100.0, False)
    out["closed_paper_t_final"] = run.t_final
    out["closed_paper_event_diff"] = max(abs(p.t - s) for p, s in zip(run.phases, old["starts"], strict=True))
    return out


def _mc_chunk(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    B = run_batch(X, alpha=1.0, gamma_index=1, t_max=default_t_max(BOX))
    ok = np.array([B.reached[i] and not B.error[i] and succeeded(X[i], B.x_final[i]) for i in range(len(X))])
    return ok, B.t_final


def _mc(quick: bool) -> dict:
    from hybrid_spectral import spectral_hybrid

    n = 2_000 if quick else 10_000
    X = draw_states(n, SEED, BOX)
    chunks = np.array_split(X, 16)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context()) as pool:
        list(pool.map(_mc_chunk, [X[:2], X[2:4]]))  # start the workers and load the Functions first
        t0 = time.perf_counter()
        parts = list(pool.map(_mc_chunk, chunks))
        wall = time.perf_counter() - t0
    # the user's path: crosschain.montecarlo.run_montecarlo (worker start-up included)
    t0 = time.perf_counter()
    rep = run_montecarlo(n, SEED, BOX, jobs=2, progress=False)
    public_s = time.perf_counter() - t0
    ok = np.concatenate([p[0] for p in parts])
    tf = np.concatenate([p[1] for p in parts])
    nb = 20 if quick else 100
    t0 = time.perf_counter()
    old = [spectral_hybrid(SwitchedFeedback.for_initial_state(x), x, 1e-3, default_t_max(BOX), False)
           for x in X[:nb]]
    per_state = (time.perf_counter() - t0) / nb
    diff = max(abs(o["t_final"] - t) for o, t in zip(old, tf[:nb], strict=True))
    return {"closed_mc_10000_s": wall * 10_000 / n, "closed_mc_extrapolated": n < 10_000, "closed_mc_states": n,
            "closed_mc_success_rate": float(ok.mean()), "closed_mc_median_t": float(np.median(tf[ok])),
            "baseline_mc_10000_s": per_state * 10_000 / 2, "baseline_mc_states": nb,
            "closed_mc_t_final_diff_vs_baseline": diff, "mc_public_10000_s": public_s * 10_000 / n,
            "mc_public_success_rate": rep.success_rate}


def _old_tune(x0) -> float:
    """tune's grid candidate by candidate on the baseline simulator (objective time); returns the best t."""
    from hybrid_spectral import spectral_hybrid

    def t_of(th, a, g, plan):
        K = SwitchedFeedback.for_initial_state(x0, alpha=a, gamma=g, theta=th, direction=plan[0],
                                               d2_point=plan[1])
        r = spectral_hybrid(K, x0, 1e-3, 100.0, False)
        return r["t_final"] if r["reached"] else math.inf

    cells = [(th, a, g) for th in default_thetas(x0) for a in DEFAULT_ALPHAS for g in (0.0, math.pi)]
    first = [t_of(*c, PLANS[0]) for c in cells]
    keep = [cells[i] for i in sorted(np.argsort(first)[:DEFAULT_REFINE])]
    return min(first + [t_of(*c, p) for p in PLANS[1:] for c in keep])


def _tune(quick: bool) -> dict:
    X = draw_states(3 if quick else 10, SEED + 5, BOX)
    times, best = [], []
    for x0 in X:
        t0 = time.perf_counter()
        c = tune(x0)
        times.append(time.perf_counter() - t0)
        best.append(c.t_final)
    t0 = time.perf_counter()
    t_old = _old_tune(X[0])
    old_s = time.perf_counter() - t0
    return {"closed_tune_ms": float(np.median(times)) * 1e3, "closed_tune_max_ms": float(np.max(times)) * 1e3,
            "baseline_tune_s": old_s, "closed_tune_same_best": bool(abs(t_old - best[0]) <= 1e-9)}


def _quality_one(x0) -> dict:
    from crosschain.optimal import min_time_norm

    t0 = time.perf_counter()
    s = tune(x0, objective="normalized", search="fine")
    fine_s = time.perf_counter() - t0
    tr = crosschain.simulate(x0)
    trf = crosschain.simulate(x0, design=s.design)
    # the unit-input law u = K/||K|| (the target): the same paths at ||u|| = 1, fine-tuned
    su = tune(x0, objective="normalized", search="fine", unit_input=True)
    tru = crosschain.simulate(x0, design=su.design)
    # the same T_opt as the optimal section (a third guess from tru changed none by > 1.3e-10, bench/optimal.py)
    opt = min_time_norm(x0, 1.0, guesses=[tr, trf])
    ok = bool(opt.success)
    return {"unit_t_final": su.t_final, "unit_t_default": su.t_default,
            "unit_design": {"alpha": su.alpha, "gamma": float(su.gamma), "theta": su.theta,
                            "direction": su.direction, "d2_point": su.d2_point},
            "ratio_unit": su.score / opt.T if ok else math.nan,
            "ratio_unit_default": su.t_default / opt.T if ok else math.nan,
            "unit_reproduces_t_final": bool(tru.t_final == su.t_final),
            "x0": list(map(float, x0)), "score": s.score, "t_final": s.t_final, "u_peak": s.u_peak,
            "design": {"alpha": s.alpha, "gamma": float(s.gamma), "theta": s.theta, "direction": s.direction,
                       "d2_point": s.d2_point},
            "n_evaluated": s.n_evaluated, "fine_s": fine_s, "t_opt_norm": opt.T, "opt_success": bool(opt.success),
            "ratio_paper_law": s.score / opt.T if opt.success else math.nan,
            "ratio_grid": s.t_first_plan / opt.T if opt.success else math.nan,
            "ratio_default": s.t_default / opt.T if opt.success else math.nan,
            "reproduces_t_final": bool(trf.t_final == s.t_final)}


def _quality(quick: bool) -> dict:
    states = draw_states(3 if quick else 100, SEED, BOX)  # the optimal section's 100 states
    t0 = time.perf_counter()
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context()) as pool:
        rows = list(pool.map(_quality_one, states))
    wall = time.perf_counter() - t0
    st = stats([r["ratio_unit"] for r in rows])
    return {"t_ratio_opt_norm_fine_median": st.get("median", math.nan), "t_ratio_opt_norm_fine": st,
            "t_ratio_opt_norm_fine_unit_default": stats([r["ratio_unit_default"] for r in rows]),
            "t_ratio_opt_norm_fine_paper_law": stats([r["ratio_paper_law"] for r in rows]),
            "fine_unit_reproduces": all(r["unit_reproduces_t_final"] for r in rows),
            "t_ratio_opt_norm_fine_grid": stats([r["ratio_grid"] for r in rows]),
            "t_ratio_opt_norm_fine_default": stats([r["ratio_default"] for r in rows]),
            "fine_tune_ms_median": float(np.median([r["fine_s"] for r in rows])) * 1e3,
            "fine_tune_candidates": rows[0]["n_evaluated"],
            "fine_reproduces": all(r["reproduces_t_final"] for r in rows),
            "fine_opt_failures": sum(not r["opt_success"] for r in rows), "fine_rows": rows, "fine_wall_s": wall}


def run(quick: bool) -> dict:
    out = {}
    for part in (_paper, _mc, _tune, _quality):
        out.update(part(quick))
    return out


def _f(v, d: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.{d}g}"


def _target(res: dict, key: str, unit: str) -> str:
    v = res.get(key)
    limit = TARGETS[key][1]
    met = v is not None and math.isfinite(v) and v <= limit
    return f"<= {limit:g} {unit} {'(met)' if met else '(**missed**)'}"


def rows(results: dict) -> list[tuple[str, str, str, str]]:
    r = results
    out = []
    if "closed_paper_ms" in r:
        out.append(("paper's case (51): `crosschain.simulate(x0)`, hybrid, dense output dt = 1e-3",
                    f"{_f(r['closed_paper_simulate_ms'])} ms", _target(r, "closed_paper_simulate_ms", "ms"),
                    f"engine + samples {_f(r['closed_paper_ms'])} ms, "
                    f"{_f(r['baseline_paper_ms'] / r['closed_paper_ms'])}x faster than the spectral hybrid "
                    f"({_f(r['baseline_paper_ms'])} ms); events only {_f(r['closed_paper_events_ms'])} ms vs "
                    f"{_f(r['baseline_paper_events_ms'])} ms"))
    if "closed_mc_10000_s" in r:
        ext = " (extrapolated)" if r["closed_mc_extrapolated"] else ""
        out.append(("Monte-Carlo, 10,000 states of box 2, 2 processes, batch engine" + ext,
                    f"{_f(r['closed_mc_10000_s'])} s", _target(r, "closed_mc_10000_s", "s"),
                    f"{_f(r['baseline_mc_10000_s'] / r['closed_mc_10000_s'])}x the spectral hybrid "
                    f"({_f(r['baseline_mc_10000_s'])} s, from {r['baseline_mc_states']} states on 1 core / 2); "
                    f"`run_montecarlo(jobs=2)` {_f(r['mc_public_10000_s'])} s with worker start-up"))
    if "closed_tune_ms" in r:
        out.append(("`tune(x0)`, 136 candidates a state, batch engine (median)", f"{_f(r['closed_tune_ms'])} ms",
                    _target(r, "closed_tune_ms", "ms"),
                    f"{_f(r['baseline_tune_s'] * 1e3 / r['closed_tune_ms'])}x the same grid on the spectral "
                    f"hybrid ({_f(r['baseline_tune_s'])} s)"))
    if "t_ratio_opt_norm_fine_median" in r:
        s = r["t_ratio_opt_norm_fine"]
        pl = r.get("t_ratio_opt_norm_fine_paper_law", {})
        out.append((f"**unit-input law** (u = K/‖K‖), `tune(objective='normalized', search='fine', unit_input=True)` "
                    f"({r['fine_tune_candidates']} candidates): T / T_opt at ‖u‖ <= 1, median (p90, max)",
                    f"{_f(s.get('median'))} ({_f(s.get('p90'))}, {_f(s.get('max'))})",
                    _target(r, "t_ratio_opt_norm_fine_median", ""),
                    f"unit-input default design {_f(r.get('t_ratio_opt_norm_fine_unit_default', {}).get('median'))}; "
                    f"paper's law fine-tuned {_f(pl.get('median'))} (p90 {_f(pl.get('p90'))}, "
                    f"{_f(r['fine_tune_ms_median'])} ms a state), default "
                    f"{_f(r['t_ratio_opt_norm_fine_default'].get('median'))}"))
    return out
