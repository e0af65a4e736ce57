"""Section 2: u = K(x), one call from Python and batches, NumPy / CasADi / C, against
sympy.lambdify of the unsimplified expressions (bench/_baseline.py)."""

from __future__ import annotations

import time

import numpy as np
from _common import BOX, GAMMA, SEED, fmt, log, target_row, timed

import crosschain

NAME = "controller"
TARGETS = {
    "c_call_us": ("<=", 2.0, "us", "u = K(x), one call of the compiled C law from Python"),
    "batch_states_per_s": (">=", 1e6, "states/s", "u = K(x) on 1e5 states, best of NumPy / CasADi"),
}

def backends():
    from crosschain import CFeedback
    from crosschain._backends.casadi import casadi_batch, feedback_function

    K = crosschain.SwitchedFeedback.for_initial_state(crosschain.PAPER_X0, alpha=1.0, gamma=GAMMA)
    C = CFeedback.from_feedback(K)
    F = feedback_function(GAMMA)
    name = F.name()
    par = (K.alpha, K.theta, *K.eps, K.direction, K.d2_point)  # the scalar inputs of crosschain_feedback_*
    return K, C, F, name, par, casadi_batch


def run(quick: bool) -> dict:
    from _baseline import Baseline

    K, C, F, name, par, casadi_batch = backends()
    x = np.array(crosschain.PAPER_X0)
    t0 = time.perf_counter()
    base = Baseline("pi")
    log(f"  baseline: derived in {base.build_s:.1f} s, lambdified in {base.lambdify_s:.1f} s "
        f"({base.code_chars / 1e3:.0f} kB of code for u)")
    u_ref = K(x)
    single = {
        "numpy": lambda: K(x),
        "casadi": lambda: F(x, *par),
        "c": lambda: C(x),
        "baseline": lambda: base(x, K.alpha, K.theta, K.eps),
    }
    agree = {k: float(np.max(np.abs(np.asarray(fn(), dtype=float).ravel() - u_ref))) for k, fn in single.items()}
    call = {}
    for k, fn in single.items():
        call[k] = timed(fn, min_time_s=0.05 if quick else 0.2, repeat=3 if quick else 7)
        log(f"  one call, {k:<8s}: {call[k]['best'] * 1e6:10.2f} us")
    n = 10_000 if quick else 100_000
    n_base = 200 if quick else 10_000
    X = np.random.default_rng(SEED).uniform(-BOX, BOX, size=(n, 5))
    U = K(X)
    batch_fns = {
        "numpy": lambda: K(X),
        "casadi_map": lambda: casadi_batch(name, X, *par),
        "casadi_map_compiled": lambda: casadi_batch(name, X, *par, compiled=True),
        "casadi_map_thread": lambda: casadi_batch(name, X, *par, compiled=True, parallelization="thread"),
        "c_batch": lambda: C.call_batch(X),
    }
    batch_agree = {k: float(np.max(np.abs(fn() - U))) for k, fn in batch_fns.items()}
    Xb = X[:n_base]
    batch_agree["baseline"] = float(np.max(np.abs(base(Xb, K.alpha, K.theta, K.eps) - U[:n_base])))
    batch = {}
    for k, fn in batch_fns.items():
        r = timed(fn, min_time_s=0.0, repeat=3 if quick else 5)
        batch[k] = {"states_per_s": n / r["best"], "s_per_batch": r["best"], "n": n}
        log(f"  batch of {n:.0e}, {k:<20s}: {n / r['best']:12.3e} states/s")
    r = timed(lambda: base(Xb, K.alpha, K.theta, K.eps), min_time_s=0.0, repeat=3)
    batch["baseline"] = {"states_per_s": n_base / r["best"], "s_per_batch": r["best"], "n": n_base}
    log(f"  batch of {n_base:.0e}, baseline            : {n_base / r['best']:12.3e} states/s")
    bl_call, bl_batch = call["baseline"]["best"], batch["baseline"]["states_per_s"]
    best_batch = max(("numpy", "casadi_map", "casadi_map_compiled", "casadi_map_thread"),
                     key=lambda k: batch[k]["states_per_s"])
    out = {
        "c_call_us": call["c"]["best"] * 1e6,
        "numpy_call_us": call["numpy"]["best"] * 1e6,
        "casadi_call_us": call["casadi"]["best"] * 1e6,
        "baseline_call_us": bl_call * 1e6,
        "call_speedup_vs_baseline": {k: bl_call / call[k]["best"] for k in ("numpy", "casadi", "c")},
        "call_timings": call,
        "batch_states_per_s": batch[best_batch]["states_per_s"],
        "batch_best_backend": best_batch,
        "batch": batch,
        "batch_speedup_vs_baseline": {k: batch[k]["states_per_s"] / bl_batch for k in batch_fns},
        "baseline_batch_states_per_s": bl_batch,
        "max_abs_diff_vs_numpy": {"one_call": agree, "batch": batch_agree},
        "baseline": {"what": "sympy.lambdify(cse=False) of the substituted law, Lemma 1 coordinates kept",
                     "build_s": base.build_s, "lambdify_s": base.lambdify_s, "code_chars_u": base.code_chars},
        "controller_total_s": time.perf_counter() - t0,
    }
    return out




def rows(res: dict) -> list[tuple[str, str, str, str]]:
    if "c_call_us" not in res:
        return []
    sp = res["call_speedup_vs_baseline"]
    bl = f"lambdify {fmt(res['baseline_call_us'])} us/call"
    out = target_row(res, "u = K(x), one call, C (ctypes)", "c_call_us", "us", f"{fmt(sp['c'])}x faster than {bl}")
    out += target_row(res, "u = K(x), one call, CasADi Function", "casadi_call_us", "us", f"{fmt(sp['casadi'])}x")
    out += target_row(res, "u = K(x), one call, NumPy (SwitchedFeedback)", "numpy_call_us", "us",
                      f"{fmt(sp['numpy'])}x")
    bs = res["batch_speedup_vs_baseline"]
    out += target_row(res, f"u = K(x), batch of {res['batch']['numpy']['n']:.0e}, best NumPy/CasADi "
                      f"({res['batch_best_backend']})", "batch_states_per_s", "states/s",
                      f"{fmt(bs[res['batch_best_backend']])}x lambdify's {fmt(res['baseline_batch_states_per_s'])} "
                      "states/s")
    out.append(("u = K(x), batch, C loop", f"{fmt(res['batch']['c_batch']['states_per_s'])} states/s", "",
                f"{fmt(bs['c_batch'])}x"))
    return out
