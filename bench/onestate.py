"""Section 2b: one state through the public functions (the generated scalar kernels) against the
NumPy kernel on a batch of one, the path the scalar kernels replaced."""

from __future__ import annotations

import time

import numpy as np
from _common import GAMMA, fmt, log, target_row, timed

import crosschain

NAME = "onestate"  # times are CPU time of the calling thread (time.thread_time)
LIMIT_US = 20.0
TARGETS = {f"onestate_{k}_us": ("<=", LIMIT_US, "us", f"{k} for one state")
           for k in ("feedback", "to_xi", "to_x", "xi_dot")}


def run(quick: bool) -> dict:
    x = np.array(crosschain.PAPER_X0)
    K = crosschain.SwitchedFeedback.for_initial_state(x, alpha=1.0, gamma=GAMMA)
    xi = crosschain.to_xi(x, 1.0, GAMMA)
    mu = np.array([1.0, 0.0])
    calls = {
        "feedback": (lambda: K(x), lambda: K(x[None])),
        "law": (lambda: K.law(x), lambda: K.law(x[None])),
        "to_xi": (lambda: crosschain.to_xi(x, 1.0, GAMMA), lambda: crosschain.to_xi(x[None], 1.0, GAMMA)),
        "to_x": (lambda: crosschain.to_x(xi, 1.0, GAMMA), lambda: crosschain.to_x(xi[None], 1.0, GAMMA)),
        "xi_dot": (lambda: crosschain.xi_dot(xi, mu, 1.0, GAMMA),
                   lambda: crosschain.xi_dot(xi[None], mu[None], 1.0, GAMMA)),
    }
    out: dict = {"onestate": {}}
    eps = np.finfo(float).eps
    for k, (one, batch) in calls.items():
        a, b = one(), batch()
        if k == "law":
            a, b = np.array(a.u), np.array(b.u)
        diff = float(np.max(np.abs(np.ravel(a) - np.ravel(b))) / (eps * max(1.0, float(np.max(np.abs(b))))))
        # CPU time of this thread: the machine is shared, wall time would count the other processes
        t1 = timed(one, min_time_s=0.05 if quick else 0.2, repeat=3 if quick else 7, clock=time.thread_time)["best"]
        tb = timed(batch, min_time_s=0.05 if quick else 0.2, repeat=3 if quick else 5, clock=time.thread_time)["best"]
        out["onestate"][k] = {"one_us": t1 * 1e6, "batch_of_one_us": tb * 1e6, "speedup": tb / t1,
                              "ulps_vs_batch": diff}
        out[f"onestate_{k}_us"] = t1 * 1e6
        log(f"  {k:<9s}: one state {t1 * 1e6:8.2f} us, NumPy batch of one {tb * 1e6:8.1f} us "
            f"({tb / t1:.0f}x), {diff:.1f} ulps apart")
    return out


def rows(res: dict) -> list[tuple[str, str, str, str]]:
    out = []
    for k, label in (("feedback", "u = K(x), one state, `SwitchedFeedback(x)`"), ("to_xi", "to_xi, one state"),
                     ("to_x", "to_x, one state"), ("xi_dot", "xi_dot, one state")):
        r = res.get("onestate", {}).get(k)
        if r:
            out += target_row(res, label, f"onestate_{k}_us", "us",
                              f"{fmt(r['speedup'])}x faster than the NumPy kernel on a batch of one "
                              f"({fmt(r['batch_of_one_us'])} us)")
    return out
