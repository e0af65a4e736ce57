"""The branching C of the law (generated/c/crosschain_feedback.c, derive/codegen/c_branching.py) against the
other backends.

``crosschain_law_<g>_fast`` (all 13 outputs) and ``crosschain_feedback_<g>_fast`` (u, what CFeedback calls)
against the generated NumPy kernel and CasADi's C of the same Spec, on seeded box states and on the
special states: the switching sets (test_backends.switching_states), D (x1 = x3 = 0), x1 = x2 = 0,
zeta = 0 (x3 = -x1 x2), the origin, and the box dilated (weights 1, 1, 2, 3, 3 of (1)) to very small
and very large sizes, tolerances dilated with it.

Tolerances: the discrete outputs (case, mode, mu1, mu2, branch) exactly; the continuous ones by
test_backends.assert_close (1e-12 relative plus 1e-12 of the column's largest value). The branching C
computes the same formulas in another association (constants of the parameters precomputed, sin and cos
of phi as Y/h and X/h from phi = atan2(Y, X), sin(b pi) = 0 instead of sin(3.14159...) = 1.2e-16, cube
roots correctly rounded to 0.67 ulp where glibc's err by 3): each a few ulp, amplified at most ~1e3 by
the inverse's Newton steps near zeta = 0, so 1e-12 (~4500 ulp) holds with margin and any wrong
coefficient, sign or branch fails it.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose, assert_array_equal

import crosschain
from crosschain import CFeedback, casadi_batch, compile_library
from crosschain._core.kernels import LAW_FIELDS
from crosschain._generated import numpy_kernels as K

from conftest import GAMMA, GKEYS, c_example_runs
from test_backends import DISCRETE, U_COLS, assert_close, continuous, switching_states

SEED = 20241216


@pytest.fixture(scope="module")
def library():
    """The default per-user build (compiled once per source digest, shared with the other tests that use it)."""
    return compile_library()


def fast(library, name: str, X: np.ndarray, par) -> np.ndarray:
    """<name>_fast of the library on every row of X (crosschain_fast_batch), par = the 7 scalar inputs."""
    lib = ctypes.CDLL(str(library))
    fn, prepare, nk = (getattr(lib, f"{name}_fast{s}") for s in ("", "_prepare", "_nk"))
    n_out = len(LAW_FIELDS) if name.startswith("crosschain_law_") else 2
    k = np.zeros(nk())
    p = np.asarray(par, dtype=float)
    assert prepare(ctypes.c_void_p(p.ctypes.data), ctypes.c_void_p(k.ctypes.data)) == 0
    X = np.ascontiguousarray(X, dtype=float)
    out = np.full((len(X), n_out), np.nan)
    batch = lib.crosschain_fast_batch
    batch.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p,
                      ctypes.c_void_p, ctypes.c_long]
    assert batch(ctypes.cast(fn, ctypes.c_void_p), len(X), X.ctypes.data, 5, k.ctypes.data, out.ctypes.data,
                 n_out) == 0
    return out


def dilate(X: np.ndarray, s: float) -> np.ndarray:
    """delta_s x = (s x1, s x2, s^2 x3, s^3 x4, s^3 x5): the dilation under which (1) is homogeneous."""
    return X * np.array([s, s, s**2, s**3, s**3])


def special_states(rng) -> np.ndarray:
    n = 60
    box = rng.uniform(-2, 2, (n, 5))
    d_set = box.copy()
    d_set[:, [0, 2]] = 0.0  # D: x1 = x3 = 0 (r = 0)
    x12 = box.copy()
    x12[:, :2] = 0.0
    zeta0 = box.copy()
    zeta0[:, 2] = -zeta0[:, 0] * zeta0[:, 1]  # zeta = 3 (x3 + x1 x2) / (4 alpha) = 0: phi at 0 or pi
    axes = np.vstack([np.eye(5), -np.eye(5)])
    return np.vstack([d_set, x12, zeta0, axes, np.zeros((1, 5))])


CASES = [  # (alpha, theta, plan, tol, scale)
    (1.0, 0.0, (0, 0), 1e-9, 1.0),
    (0.6, 0.9, (1, -1), 1e-9, 3.0),
    (2.5, -2.0, (-1, 1), 1e-6, 1.0),
    (0.3, 0.4, (0, 1), 1e-4, 2.0),
]


@pytest.mark.parametrize("g", GKEYS)
@pytest.mark.parametrize(("a", "theta", "plan", "tol", "scale"), CASES,
                         ids=[f"a{c[0]}-th{c[1]}-plan{c[2]}-tol{c[3]}" for c in CASES])
def test_branching_c_agrees_with_numpy_and_casadi(library, g, a, theta, plan, tol, scale):
    rng = np.random.default_rng([SEED, len(g), int(10 * a)])
    x = np.vstack([switching_states(g, a, theta, rng, n_box=1500), special_states(rng)])
    eps = (tol, tol * scale, tol * scale**3)
    par = (a, theta, *eps, *plan)
    ref = K.__dict__[f"crosschain_law_{GKEYS[g]}"](x, *par)
    modes = ref[:, LAW_FIELDS.index("mode")].astype(int)
    assert len(set(modes)) >= 7, np.unique(modes, return_counts=True)  # the branches are really exercised
    got = fast(library, f"crosschain_law_{GKEYS[g]}", x, par)
    casadi_c = casadi_batch(f"crosschain_law_{GKEYS[g]}", x, *par, compiled=True, library=library)
    for label, want in (("numpy", ref), ("casadi C", casadi_c)):
        assert_array_equal(got[:, DISCRETE], want[:, DISCRETE], err_msg=label)
        assert_close(continuous(got), continuous(want), label)
    u = fast(library, f"crosschain_feedback_{GKEYS[g]}", x, par)
    assert_allclose(u, ref[:, U_COLS], rtol=1e-12, atol=1e-12)
    cf = CFeedback(gamma=GAMMA[g], alpha=a, theta=theta, direction=plan[0], d2_point=plan[1], tol=tol,
                   scale=scale, library=library)
    assert_array_equal(cf.call_batch(x), u)  # CFeedback calls exactly this function
    assert_array_equal(np.array([cf(xi) for xi in x[::50]]), u[::50])


@pytest.mark.parametrize("g", GKEYS)
@pytest.mark.parametrize("s", [1e-49, 1e-6, 1e4, 1e49], ids=lambda s: f"size{s:g}")
def test_branching_c_at_extreme_sizes(library, g, s):
    """Tiny and huge states (eps dilated with them): at 1e+-49 the square of phi's atan2 arguments leaves
    [1e-290, 1e290] and sin, cos of phi come from the library instead of Y/h, X/h."""
    rng = np.random.default_rng([SEED, 3, len(g)])
    x = dilate(np.vstack([rng.uniform(-2, 2, (400, 5)), special_states(rng)]), s)
    par = (1.0, 0.3, 1e-9, 1e-9 * s, 1e-9 * s**3, 0, 0)
    ref = K.__dict__[f"crosschain_law_{GKEYS[g]}"](x, *par)
    assert np.all(np.isfinite(ref))
    got = fast(library, f"crosschain_law_{GKEYS[g]}", x, par)
    assert_array_equal(got[:, DISCRETE], ref[:, DISCRETE])
    assert_close(continuous(got), continuous(ref), f"size {s:g}")


def test_branching_c_on_cfeedback_eps_change(library):
    """CFeedback re-prepares its constants when eps changes: the r = 0 decision follows the new eps."""
    x = np.array([2e-7, 0.5, 0.0, 0.3, 0.1])
    cf = CFeedback(gamma=0.0, tol=1e-7, library=library)
    fb = crosschain.SwitchedFeedback(gamma=0.0, tol=1e-7)
    before = cf(x)
    cf.eps = fb.with_eps(1e-6, 1e-6, 1e-6).eps
    after = cf(x)
    assert_allclose(before, fb(x), rtol=1e-12, atol=1e-12)
    assert_allclose(after, fb.with_eps(1e-6, 1e-6, 1e-6)(x), rtol=1e-12, atol=1e-12)
    assert not np.allclose(before, after)  # r = 0 for the larger eps_r only: a different mode


# --------------------------------------------------------------------------- the emitter


def test_emitter_refuses_undeclared_symbols():
    from derive.codegen.c_branching import c_source
    from derive.codegen.spec import Arg, Spec

    x, y, hidden = sp.symbols("x y hidden", real=True)
    a = Arg("x", (x, y), "a state")
    with pytest.raises(ValueError, match="hidden"):
        c_source(Spec("probe_out", [a], [x + hidden], (1,), "probe", "value"))
    t = sp.Symbol("t_", real=True)
    with pytest.raises(ValueError, match="hidden"):
        c_source(Spec("probe_step", [a], [t], (1,), "probe", "value", steps=[(t, x * hidden)]))


def test_emitter_branches_and_documents(tmp_path):
    """A Piecewise step is an if / else chain, the branch-only step runs inside its branch, the parameter
    subexpression is prepared once, and the comment names the argument order and sizes."""
    import subprocess

    from crosschain._backends.build import GCC
    from derive.codegen.c_branching import c_source
    from derive.codegen.c_printer import HELPERS, helpers_source
    from derive.codegen.spec import Arg, Spec

    x1, x2, p = sp.symbols("x1 x2 p", real=True)
    heavy, out = sp.symbols("heavy_ out_", real=True)
    spec = Spec("probe", [Arg("x", (x1, x2), "a state"), Arg("p", (p,), "a parameter", vector=False)],
                [out], (1,), "A probe.", "(out,)",
                steps=[(heavy, sp.cbrt(x2) * sp.cos(p)), (out, sp.Piecewise((heavy, x1 > 0), (-x1, True)))])
    decl, src = c_source(spec)
    assert "probe_fast_prepare(par, k): par = (p)" in decl and "(1 doubles)" in decl and "(2 doubles)" in decl
    body = src[src.index("int probe_fast(const double"):]
    assert body.index("if (x1 > 0) {") < body.index("const double heavy_") < body.index("} else {")
    assert "cos(p)" not in body and "cos(p)" in src  # prepared once, not per state
    (tmp_path / "probe.h").write_text(decl)
    (tmp_path / HELPERS).write_text(helpers_source())
    code = f'#include "{HELPERS}"\n#include "probe.h"\n' + src
    (tmp_path / "probe.c").write_text(code + r"""
#include <stdio.h>
int main(void) {
    double k[PROBE_FAST_NK], par[1] = {0.5}, out[1], x[2][2] = {{1.0, 8.0}, {-3.0, 8.0}};
    probe_fast_prepare(par, k);
    for (int i = 0; i < 2; ++i) { probe_fast(x[i], k, out); printf("%.17g\n", out[0]); }
    return 0;
}
""")
    exe = tmp_path / "probe"
    subprocess.run([GCC, "-std=c99", "-O2", "-Wall", "-Werror", f"-I{tmp_path}", str(tmp_path / "probe.c"), "-o",
                    str(exe), "-lm"], check=True)
    got = [float(v) for v in subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()]
    assert_allclose(got, [2.0 * math.cos(0.5), 3.0], rtol=1e-15)


def test_inline_cbrt_and_cos_acos3_to_one_ulp(tmp_path):
    """The two helpers the branching C uses instead of glibc's calls, against 40-digit mpmath."""
    import subprocess

    import mpmath

    from crosschain._backends.build import GCC
    from derive.codegen.c_printer import HELPERS, helpers_source

    rng = np.random.default_rng([SEED, 9])
    xs = np.concatenate([rng.uniform(-1, 1, 1500) * 2.0 ** rng.integers(-1100, 1000, 1500),
                         [0.0, -0.0, 5e-324, -1e-310, 1e300, -8.0, 27.0, np.inf, -np.inf, np.nan]])
    args = np.concatenate([rng.uniform(-1, 1, 1500), [-1.0, -0.5, -0.4473, 0.0, 1 - 1e-16, 1.0]])
    (tmp_path / HELPERS).write_text(helpers_source())
    (tmp_path / "h.c").write_text(f'#include "{HELPERS}"\n' + r"""
#include <stdio.h>
int main(void) {
    double v[2];
    while (fread(v, sizeof(double), 2, stdin) == 2) {
        double out[2] = {crosschain_cbrt(v[0]), crosschain_cos_acos3(v[1])};
        fwrite(out, sizeof(double), 2, stdout);
    }
    return 0;
}
""")
    exe = tmp_path / "h"
    subprocess.run([GCC, "-std=c99", "-O2", "-Wall", "-Werror", f"-I{tmp_path}", str(tmp_path / "h.c"), "-o", str(exe),
                    "-lm"], check=True)
    n = max(len(xs), len(args))
    inp = np.stack([np.resize(xs, n), np.resize(args, n)], axis=1)
    got = np.frombuffer(subprocess.run([str(exe)], input=inp.tobytes(), check=True, capture_output=True).stdout)
    got = got.reshape(n, 2)
    mpmath.mp.dps = 40
    for (x, a), (c, ca) in zip(inp, got, strict=True):
        if not math.isfinite(x):
            assert (math.isnan(x) and math.isnan(c)) or c == x
        else:
            ref = float(mpmath.cbrt(abs(mpmath.mpf(x)))) * math.copysign(1.0, x)
            assert abs(c - ref) <= math.ulp(ref), (x, c, ref)
            assert math.copysign(1.0, c) == math.copysign(1.0, x)  # cbrt(-0) = -0
        ref = float(mpmath.cos(mpmath.acos(mpmath.mpf(a)) / 3))
        assert abs(ca - ref) <= math.ulp(ref), (a, ca, ref)


def test_standalone_branching_c_example_matches_the_numpy_kernel(tmp_path):
    """docs/examples/feedback_fast_main.c, built against generated/c/crosschain_feedback.c only."""
    import subprocess
    from pathlib import Path

    from crosschain._backends.build import GCC

    root = Path(__file__).resolve().parent.parent
    exe = tmp_path / "feedback_fast"
    subprocess.run([GCC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{root / 'generated' / 'c'}",
                    str(root / "docs" / "examples" / "feedback_fast_main.c"),
                    str(root / "generated" / "c" / "crosschain_feedback.c"), "-lm", "-o", str(exe)], check=True)
    rng = np.random.default_rng([SEED, 11])
    for x, par in c_example_runs(rng):
        args = [repr(float(v)) for v in x] + ([] if par is None else [repr(v) for v in par])
        proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=30, check=True)
        a, th, tol, dr, d2 = (1.0, 0.0, 1e-9, 0, 0) if par is None else par
        u_np = K.crosschain_feedback_gpi(np.array(x), a, th, tol, tol, tol, dr, d2)
        assert_allclose([float(v) for v in proc.stdout.split()], u_np, rtol=1e-12, atol=1e-12)
