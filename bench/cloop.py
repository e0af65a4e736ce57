"""Section 2c: the generated C feedback in a plain C loop, and ``CFeedback.call_batch`` against it.

Two generated C versions of the same u = K(x), in one plain C loop program, timed inside C on the same
seeded states, interleaved, best of several rounds:

- the branching C (generated/c/crosschain_feedback.c, ``crosschain_feedback_<g>_fast``, derive/codegen/c_branching.py):
  what CFeedback calls, the headline;
- CasADi's C (generated/c/crosschain.c, ``crosschain_feedback_<g>``): every branch of every if_else, the
  baseline (and what ``compiled_function`` still serves).

Both are compiled with the flags of the compiled backend (-O2, portable: a robot build; without
-fPIC/-shared); -O3 -march=native is reported beside them for information only (full runs). call_batch (the branching
C through ctypes) is timed from Python. Every time is CPU time of the calling thread (the machine is
shared: wall time would count the others).
"""

from __future__ import annotations

import math
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import BOX, GAMMA, ROOT, SEED, fmt, log, target_row

NAME = "cloop"
TARGETS = {
    "c_loop_states_per_s": (">=", 5e6, "states/s", "the generated C feedback in a plain C loop, one core"),
    "c_batch_over_loop": ("<=", 1.5, "x", "CFeedback.call_batch time over the plain C loop's"),
}

LOOP_C = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "crosschain.h"
#include "crosschain_feedback.h"
static double seconds(struct timespec a, struct timespec b) {
  return (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
}
/* argv: n, states file (n x 5 doubles), output file (2 x n x 2: branching C, then CasADi), rounds, then
 * the 7 scalar inputs; prints the best seconds of the branching C, then of CasADi's C */
int main(int argc, char** argv) {
  long n = atol(argv[1]), k;
  int rounds = atoi(argv[4]), i, rep;
  double *X = malloc(sizeof(double) * 5 * n), *U = malloc(sizeof(double) * 4 * n), par[7], kk[FAST_NK];
  double best_fast = 1e30, best_casadi = 1e30;
  const casadi_real* arg[32]; casadi_real* res[8]; casadi_int iw[256]; casadi_real w[4096];
  FILE* f = fopen(argv[2], "rb");
  if (argc < 12 || !f || fread(X, sizeof(double), 5 * n, f) != (size_t)(5 * n)) return 3;
  fclose(f);
  for (i = 0; i < 7; ++i) { par[i] = atof(argv[5 + i]); arg[1 + i] = &par[i]; }
  FAST_PREPARE(par, kk);
  for (rep = 0; rep < rounds; ++rep) {
    struct timespec t0, t1, t2;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
    for (k = 0; k < n; ++k) FAST(X + 5 * k, kk, U + 2 * k);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
    for (k = 0; k < n; ++k) { arg[0] = X + 5 * k; res[0] = U + 2 * n + 2 * k; CASADI(arg, res, iw, w, 0); }
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t2);
    if (seconds(t0, t1) < best_fast) best_fast = seconds(t0, t1);
    if (seconds(t1, t2) < best_casadi) best_casadi = seconds(t1, t2);
  }
  printf("%.9e %.9e\n", best_fast, best_casadi);
  f = fopen(argv[3], "wb"); fwrite(U, sizeof(double), 4 * n, f); fclose(f);
  return 0;
}
"""


def _build(gcc: str, flags: list[str], name: str, tmp: Path, tag: str) -> Path:
    cdir = ROOT / "generated" / "c"
    exe = tmp / f"loop_{tag}"
    fast = f"{name}_fast"
    subprocess.run([gcc, *flags, f"-DFAST={fast}", f"-DFAST_PREPARE={fast}_prepare", f"-DFAST_NK={fast.upper()}_NK",
                    f"-DCASADI={name}", f"-I{cdir}", str(tmp / "loop.c"), str(cdir / "crosschain.c"),
                    str(cdir / "crosschain_feedback.c"), "-o", str(exe), "-lm"], check=True, capture_output=True)
    return exe


def run(quick: bool) -> dict:
    from crosschain import CFeedback
    from crosschain._backends.build import CFLAGS

    gcc = shutil.which("gcc")
    if gcc is None:
        log("  no gcc: section skipped")
        return {"cloop": {"skipped": "gcc not on PATH"}}
    n = 20_000 if quick else 100_000
    rounds = 3 if quick else 7
    X = np.random.default_rng(SEED).uniform(-BOX, BOX, size=(n, 5))
    C = CFeedback(gamma=GAMMA, alpha=1.0, theta=0.3, tol=1e-9, scale=3.0)
    par = (C.alpha, C.theta, *C.eps, C.direction, C.d2_point)
    name = C.name.removesuffix("_fast")
    flags = [f for f in CFLAGS if f not in ("-fPIC", "-shared")]
    native = ["-O3", "-march=native"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "loop.c").write_text(LOOP_C, encoding="utf-8")
        exes = {"shipped": _build(gcc, flags, name, tmp, "o2")}
        if not quick:  # information only: not worth a second build in make test's bench-ci
            try:
                exes["native"] = _build(gcc, native, name, tmp, "native")
            except subprocess.CalledProcessError:  # -march=native is not every compiler's
                pass
        X.tofile(tmp / "X.bin")
        best = {(tag, kind): math.inf for tag in exes for kind in ("fast", "casadi")}
        batch_s = math.inf
        C.call_batch(X[:100])
        outs = {}
        for _ in range(rounds):  # interleaved: every variant sees the same load
            for tag, exe in exes.items():
                proc = subprocess.run([str(exe), str(n), str(tmp / "X.bin"), str(tmp / f"U_{tag}.bin"), "1",
                                       *(repr(float(v)) for v in par)], check=True, capture_output=True, text=True)
                fast_s, casadi_s = (float(v) for v in proc.stdout.split())
                best[tag, "fast"] = min(best[tag, "fast"], fast_s)
                best[tag, "casadi"] = min(best[tag, "casadi"], casadi_s)
            t0 = time.thread_time()
            U = C.call_batch(X)
            batch_s = min(batch_s, time.thread_time() - t0)
        for tag in exes:
            outs[tag] = np.fromfile(tmp / f"U_{tag}.bin").reshape(2, n, 2)
    U_fast, U_casadi = outs["shipped"]
    loop_s, casadi_s = best["shipped", "fast"], best["shipped", "casadi"]
    same = bool(np.array_equal(U, U_fast))
    diff = float(np.max(np.abs(U_fast - U_casadi)))
    out = {"cloop": {"n": n, "rounds": rounds, "flags": flags, "loop_s": loop_s, "casadi_loop_s": casadi_s,
                     "call_batch_s": batch_s, "call_batch_same_outputs": same,
                     "max_abs_u_fast_minus_casadi": diff},
           "c_loop_states_per_s": n / loop_s, "c_loop_casadi_states_per_s": n / casadi_s,
           "c_loop_speedup_over_casadi": casadi_s / loop_s,
           "c_call_batch_states_per_s": n / batch_s, "c_batch_over_loop": batch_s / loop_s}
    if "native" in exes:
        out["cloop"]["native_flags"] = native
        out["c_loop_native_states_per_s"] = n / best["native", "fast"]
        out["c_loop_native_casadi_states_per_s"] = n / best["native", "casadi"]
    log(f"  plain C loop ({' '.join(flags)}): branching C {n / loop_s:.3e} states/s ({loop_s / n * 1e9:.0f} ns), "
        f"CasADi's C {n / casadi_s:.3e} states/s: {casadi_s / loop_s:.2f}x faster; max |u - u_casadi| {diff:.1e}")
    if "native" in exes:
        log(f"  with {' '.join(native)} (information only): branching C {out['c_loop_native_states_per_s']:.3e}, "
            f"CasADi's C {out['c_loop_native_casadi_states_per_s']:.3e} states/s")
    log(f"  call_batch {n / batch_s:.3e} states/s: {batch_s / loop_s:.2f}x the loop's time; outputs identical: {same}")
    return out


def rows(res: dict) -> list[tuple[str, str, str, str]]:
    if "c_loop_states_per_s" not in res:
        return []
    out = target_row(res, "u = K(x), generated C in a plain C loop (CPU time)", "c_loop_states_per_s", "states/s",
                     f"CasADi's C {fmt(res['c_loop_casadi_states_per_s'])} states/s "
                     f"({fmt(res['c_loop_speedup_over_casadi'])}x slower)")
    out += target_row(res, "CFeedback.call_batch over the plain C loop", "c_batch_over_loop", "x",
                      f"call_batch {fmt(res['c_call_batch_states_per_s'])} states/s")
    return out
