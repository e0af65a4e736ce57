"""Bench section "digital": the cost of one DigitalController step (protocol: docs/INTERFACES).

Measured in one run, on the closed loop from (51) at dt = 1e-2 (every phase, the decisions at
phase ends included):

- Python: ``u = ctrl(x)`` (the generated scalar kernel), median and mean per sample; target
  <= 20 us. Baseline in the same run: ``crosschain.f(x, u)`` for one state (a NumPy call a
  user's loop makes anyway), so the ratio travels across machines. A default controller runs
  the plain step (delay = lag = u_min = 0 substituted); the general step, which a controller
  told a delay, a lag or a quantum runs, is measured on the same loop, interleaved run by run.
- C: docs/examples/digital_main.c ``--bench N`` (the struct API of generated/c, -O2), ns per
  sample including its plant step; target <= 1 us. Baseline: the Python step, same run.
"""

from __future__ import annotations

import math
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

NAME = "digital"


def _python_step_us(n_runs: int) -> tuple[float, float, int, float]:
    """(median, mean, samples a run) of the default step and the median of the general step, on
    alternate runs of the same loop (a busy machine slows both alike)."""
    import crosschain
    from crosschain import flow_constant_input
    from crosschain._law import digital as impl

    per: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(n_runs):
        for general in (False, True):
            ctrl = crosschain.DigitalController(1e-2)
            if general:
                ctrl._step, ctrl._par = impl._STEP[ctrl.gamma_index], ctrl.params
            x = np.array(crosschain.PAPER_X0)
            while not ctrl.done:
                t0 = time.perf_counter()
                u = ctrl(x)
                per[general].append(time.perf_counter() - t0)
                x = flow_constant_input(x, u, 1e-2)
    plain = per[False]
    return (statistics.median(plain) * 1e6, statistics.fmean(plain) * 1e6, len(plain) // n_runs,
            statistics.median(per[True]) * 1e6)


def _baseline_us(n: int) -> float:
    import crosschain

    x, u = np.array(crosschain.PAPER_X0), np.array([0.3, -0.2])
    t0 = time.perf_counter()
    for _ in range(n):
        crosschain.f(x, u)
    return (time.perf_counter() - t0) / n * 1e6


def _c_step_ns(n: int) -> float | None:
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    cdir = ROOT / "generated" / "c"
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "digital"
        subprocess.run([gcc, "-O2", f"-I{cdir}", str(ROOT / "docs" / "examples" / "digital_main.c"),
                        str(cdir / "crosschain_digital.c"), "-lm", "-o", str(exe)], check=True,
                       capture_output=True)
        runs = [float(subprocess.run([str(exe), "--bench", str(n)], check=True, capture_output=True,
                                     text=True).stdout.split()[0]) for _ in range(3)]
    return min(runs)


def run(quick: bool) -> dict:
    n_runs = 1 if quick else 5
    med, mean, samples, general = _python_step_us(n_runs)
    base = _baseline_us(2000 if quick else 20000)
    c_ns = _c_step_ns(200_000 if quick else 2_000_000)
    return {"python_step_median_us": med, "python_step_mean_us": mean, "samples_per_run": samples,
            "python_general_step_median_us": general, "plain_over_general": med / general,
            "baseline_f_us": base, "python_step_over_f": med / base,
            "c_step_ns": c_ns, "c_over_python": (c_ns * 1e-3 / med) if c_ns is not None else math.nan}


def rows(results: dict) -> list[tuple[str, str, str, str]]:
    r = results
    if "python_step_median_us" not in r:  # the section did not run (bench/run.py --sections ...)
        return []
    c = "n/a (no gcc)" if r["c_step_ns"] is None else f"{r['c_step_ns'] / 1e3:.3f} us"

    def met(value: float | None, target: float, unit: str) -> str:
        return f"<= {target:g} {unit}" + ("" if value is None else " (met)" if value <= target else " (**missed**)")

    return [
        ("DigitalController step from Python (median, loop from (51))", f"{r['python_step_median_us']:.1f} us",
         met(r["python_step_median_us"], 20, "us"), f"{r['python_step_over_f']:.2f}x crosschain.f(x, u)"),
        *([("DigitalController step from Python, told a delay, lag or quantum (the general step)",
            f"{r['python_general_step_median_us']:.1f} us", "",
            f"the default step is {r['plain_over_general']:.2f}x it")]
          if "python_general_step_median_us" in r else []),  # (a results file from before the general row)
        ("DigitalController step in C (struct API, -O2, incl. plant)", c,
         met(None if r["c_step_ns"] is None else r["c_step_ns"] / 1e3, 1, "us"),
         f"{r['c_over_python']:.3f}x the Python step"),
    ]


if __name__ == "__main__":
    import json

    res = run("--quick" in sys.argv)
    print(json.dumps(res, indent=1))
    for row in rows(res):
        print(" | ".join(row))
