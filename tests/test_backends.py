"""Every backend of the generated code against the same reference values.

The reference is the derivation itself: derive/'s SymPy expressions (the
system (1), the figure-8 transform, its Jacobian, the mu-dynamics, the
feedback transformation (27) and the pieces of Lemma 1) evaluated with mpmath
at 40 digits. Against it: the generated NumPy kernels, the serialised CasADi
Functions (CasADi's virtual machine) and the compiled C library (through
casadi.external), and for the whole controller also CFeedback (ctypes) and
crosschain.SwitchedFeedback.
"""

from __future__ import annotations

import math
import os
import stat
import threading
import types

import mpmath
import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose, assert_array_equal

import crosschain
from crosschain import (
    MODE_NAMES,
    CFeedback,
    casadi_batch,
    compile_library,
    compiled_function,
    feedback_function,
    load_function,
)
from crosschain._backends import build as _compiled  # private modules only to patch the compiler, the cache
from crosschain._backends import casadi as _casadi  # and the chunk size
from crosschain._core.kernels import LAW_FIELDS
from crosschain._generated import numpy_kernels as K
from crosschain._generated import scalar_kernels as S
from derive.model import MU, XI, U, X, alpha, f
from derive.transform import w, zeta_sym

from conftest import GAMMA, GAMMA_C, GKEYS, derived, switching_set_xi

SEED = 20240917
N_REF = 120  # points per function and gamma for the 40-digit reference
DPS = 40
RTOL = 1e-12


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def derivation():
    """derive/'s transform, inverse and mu-dynamics for both gamma (conftest.derived, shared)."""
    return derived()


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """The generated C compiled once for this module, in a private folder."""
    return compile_library(tmp_path_factory.mktemp("clib"))


def mp_lambdify(args, exprs):
    """exprs (a list) as a function of the flattened symbols args, for mpmath numbers."""
    flat = [s for a in args for s in (a if isinstance(a, (tuple, list)) else (a,))]
    return sp.lambdify(flat, list(exprs), modules="mpmath")


def mp_function(args, exprs):
    """exprs evaluated with mpmath at DPS digits at double inputs, rounded to doubles."""
    fn = mp_lambdify(args, exprs)

    def call(*values):
        with mpmath.workdps(DPS):
            return np.array([float(mpmath.re(v)) for v in fn(*[mpmath.mpf(float(v)) for v in values])])

    return call


def reference(fn, *batches) -> np.ndarray:
    """fn at every row of the batches (each (n, k) or (n,))."""
    n = len(batches[0])
    rows = [np.hstack([np.atleast_1d(b[i]) for b in batches]) for i in range(n)]
    return np.array([fn(*row) for row in rows])


def one_state_at_a_time(fn):
    """The scalar kernel fn (one state, floats) applied row by row to batched inputs ((n, k), (n,) or shared)."""

    def call(*inputs):
        arrs = [np.asarray(v, dtype=float) for v in inputs]
        n = max(len(a) for a in arrs if a.ndim >= 1)
        row = lambda a, i: (a[i].tolist() if a.ndim == 2 else float(a[i])) if a.ndim >= 1 else float(a)  # noqa: E731
        return np.array([fn(*(row(a, i) for a in arrs)) for i in range(n)])

    return call


def backends(name, library):
    """name -> array (n, *out_shape), for the NumPy, scalar (one state), CasADi (VM) and compiled C backends."""
    return {
        "numpy": getattr(K, name),
        "scalar": one_state_at_a_time(getattr(S, name)),
        "casadi": lambda *a: casadi_batch(name, *a),
        "compiled": lambda *a: casadi_batch(name, *a, compiled=True, library=library),
    }


def assert_close(got, ref, what):
    """|got - ref| <= atol + 1e-12 |ref|, entry by entry, for (n, m) arrays.

    atol: outputs that pass near 0 do so by cancellation between terms of the
    size of that output over the batch, so double rounding leaves an absolute
    error of a few ulp of that size; atol = 1e-12 * (max |ref| of the column)
    allows ~1e4 ulp and still fails on any wrong coefficient or branch.
    """
    got, ref = np.asarray(got).reshape(len(ref), -1), np.asarray(ref).reshape(len(ref), -1)
    assert got.shape == ref.shape, (what, got.shape, ref.shape)
    atol = RTOL * np.max(np.abs(ref), axis=0)
    ok = np.abs(got - ref) <= atol + RTOL * np.abs(ref)
    i, j = np.unravel_index(np.argmin(ok), ok.shape)
    assert ok.all(), f"{what}: {(~ok).sum()} entries off, e.g. [{i}, {j}]: {got[i, j]!r} vs {ref[i, j]!r}"


def assert_matches(name, library, ref, *inputs):
    """Every backend of the generated function name equals ref (n, m) (see assert_close)."""
    for label, fn in backends(name, library).items():
        assert_close(fn(*inputs), ref, f"{name} [{label}]")


def sample_xi(rng, n):
    """(r, d, phi, z1, z2) with r in [0.05, 2.5], phi over two turns, and alpha in [0.3, 3]."""
    xi = np.column_stack([rng.uniform(0.05, 2.5, n), rng.uniform(-2, 2, n),
                          rng.uniform(-2 * np.pi, 2 * np.pi, n),
                          rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)])
    return xi, rng.uniform(0.3, 3.0, n)


# --------------------------------------------------------------------------- pieces vs SymPy


def test_f(library):
    rng = np.random.default_rng(SEED)
    x, u = rng.uniform(-3, 3, (N_REF, 5)), rng.uniform(-2, 2, (N_REF, 2))
    ref = reference(mp_function([X, U], f), x, u)
    assert_matches("crosschain_f", library, ref, x, u)


@pytest.mark.parametrize("g", GKEYS)
def test_forward_transform_and_jacobian(derivation, library, g):
    fig, _, _ = derivation[g]
    rng = np.random.default_rng([SEED, 1, len(g)])
    xi, a = sample_xi(rng, N_REF)
    assert_matches(f"crosschain_xi_to_x_{GKEYS[g]}", library, reference(mp_function([XI, alpha], fig.x), xi, a), xi, a)
    jac = reference(mp_function([XI, alpha], list(fig.jacobian)), xi, a)  # row-major, as the kernels
    assert_matches(f"crosschain_jacobian_{GKEYS[g]}", library, jac, xi, a)


@pytest.mark.parametrize("g", GKEYS)
def test_xi_dot(derivation, library, g):
    _, _, dyn = derivation[g]
    rng = np.random.default_rng([SEED, 2, len(g)])
    xi, a = sample_xi(rng, N_REF)
    mu = rng.uniform(-1.5, 1.5, (N_REF, 2))
    ref = reference(mp_function([XI, MU, alpha], dyn.xi_dot), xi, mu, a)
    assert_matches(f"crosschain_xi_dot_{GKEYS[g]}", library, ref, xi, mu, a)


@pytest.mark.parametrize("g", GKEYS)
def test_mu_to_u(derivation, library, g):
    """One generated (27) serves both gamma: it must equal the u_of_mu derived for each."""
    _, _, dyn = derivation[g]
    rng = np.random.default_rng([SEED, 3, len(g)])
    xi, a = sample_xi(rng, N_REF)
    mu = rng.uniform(-1.5, 1.5, (N_REF, 2))
    ref = reference(mp_function([XI, MU, alpha], dyn.u_of_mu), xi, mu, a)
    assert_matches("crosschain_mu_to_u", library, ref, xi, mu, a)


def inverse_reference(fig, inv, g):
    """xi(x) of Lemma 1 at DPS digits from derive's pieces: the positive root of the cubic (21) by
    numpy.roots + mpmath.findroot (not the generated closed form + Newton steps), then phi, d, z of (22)-(25).

    Each reference xi is checked to map back to x through derive's forward transform.
    """
    r_, d_, phi_ = XI[0], XI[1], XI[2]
    coeffs = mp_lambdify([X, alpha], [c.subs(zeta_sym, inv.zeta) for c in sp.Poly(inv.cubic, w).all_coeffs()])
    phi_raw = mp_lambdify([X, alpha, r_], [inv.phi_raw.subs(zeta_sym, inv.zeta)])
    d_of = mp_lambdify([X, alpha, r_, phi_], [inv.d])
    z_of = mp_lambdify([X, alpha, r_, d_, phi_], list(inv.z))
    fwd = mp_lambdify([XI, alpha], list(fig.x))
    tiny = mpmath.mpf(10) ** (-(DPS - 10))

    def xi_of(x, a):
        with mpmath.workdps(DPS):
            xm, am = [mpmath.mpf(float(v)) for v in x], mpmath.mpf(float(a))
            cs = coeffs(*xm, am)
            # Descartes: exactly one positive root w = r^2 (ERRATA, (21) root); located in double
            # precision by numpy.roots, then polished by Newton's method on the cubic at DPS digits
            (w0,) = [z.real for z in np.roots([float(c) for c in cs]) if z.real > 0 and abs(z.imag) <= 1e-9 * abs(z)]
            w_pos = mpmath.findroot(lambda v: mpmath.polyval(cs, v), mpmath.mpf(w0), solver="newton")
            r = mpmath.sqrt(w_pos)
            (ph,) = phi_raw(*xm, am, r)
            if g == "pi" and ph > 0:  # branch (-2 pi, 0] of (44)
                ph -= 2 * mpmath.pi
            (d,) = d_of(*xm, am, r, ph)
            z1, z2 = z_of(*xm, am, r, d, ph)
            back = fwd(r, d, ph, z1, z2, am)
            assert max(abs(b - v) for b, v in zip(back, xm, strict=True)) < tiny
            return np.array([float(v) for v in (r, d, ph, z1, z2)])

    return xi_of


@pytest.mark.parametrize("g", GKEYS)
def test_inverse_transform(derivation, library, g):
    """x_to_xi and inverse_r on states away from r = 0 and from the branch cut of phi."""
    fig, inv, _ = derivation[g]
    xi_of = inverse_reference(fig, inv, g)
    rng = np.random.default_rng([SEED, 4, len(g)])
    x = rng.uniform(-3, 3, (3 * N_REF // 2, 5))
    a = rng.uniform(0.3, 3.0, len(x))
    ref = np.array([xi_of(xr, ar) for xr, ar in zip(x, a, strict=True)])
    psi = ref[:, 2] - GAMMA_C[g]
    keep = (ref[:, 0] > 0.05) & (np.abs(psi) < np.pi - 1e-3)
    assert keep.sum() >= N_REF  # enough states survive the filter
    x, a, ref = x[keep], a[keep], ref[keep]
    assert_matches(f"crosschain_x_to_xi_{GKEYS[g]}", library, ref, x, a)
    assert_matches("crosschain_inverse_r", library, ref[:, 0], x, a)


# --------------------------------------------------------------------------- the whole controller


def switching_states(g, a, theta, rng, n_box=2000):
    """Box states and states placed exactly on the switching sets (in the pre-rotated frame)."""
    box = rng.uniform(-3, 3, (n_box, 5))
    rows = switching_set_xi(rng, GAMMA_C[g], per_psi=25, per_r0=40)
    on_sets = crosschain.to_x(rows, a, GAMMA[g])
    on_sets = crosschain.rotate(on_sets, -theta)  # x = Rot_theta x_bar
    return np.vstack([box, on_sets, np.zeros((1, 5))])


DISCRETE = [LAW_FIELDS.index(k) for k in ("case", "mode", "mu1", "mu2", "branch")]
CONTINUOUS = [i for i in range(len(LAW_FIELDS)) if i not in DISCRETE]  # u, psi, r, d, z, ...
U_COLS = [LAW_FIELDS.index("u1"), LAW_FIELDS.index("u2")]


def continuous(law: np.ndarray) -> np.ndarray:
    """The continuous law outputs in a well-conditioned form.

    r_target = cbrt(|z2| / c) (the loop size the z2 phase needs) is compared as
    its cube: on z2 = 0 the backends' z2 differ by rounding (~1e-16), whose cube
    root (~1e-5) says nothing about the backends, while r_target^3 is linear in z2.
    """
    out = law[:, CONTINUOUS].copy()
    if "r_target" in LAW_FIELDS:
        k = CONTINUOUS.index(LAW_FIELDS.index("r_target"))
        out[:, k] = out[:, k] ** 3
    return out


@pytest.mark.parametrize("g", GKEYS)
@pytest.mark.parametrize(("a", "theta"), [(1.0, 0.0), (0.6, 0.9)])
@pytest.mark.parametrize("plan", [(0, 0), (1, -1), (-1, 1)], ids=["own plan", "dir+ d2-", "dir- d2+"])
def test_controller_all_backends_agree(library, g, a, theta, plan):
    rng = np.random.default_rng([SEED, 5, len(g), int(10 * a)])
    x = switching_states(g, a, theta, rng)
    fb = crosschain.SwitchedFeedback(alpha=a, gamma=GAMMA[g], theta=theta, tol=1e-9, scale=1.0,
                                     direction=plan[0], d2_point=plan[1])
    par = (*fb.eps, *plan)  # every scalar input after alpha, theta: tolerances, then the plan
    law_np = K.__dict__[f"crosschain_law_{GKEYS[g]}"](x, a, theta, *par)
    # every mode of Section III-D occurs, so the switching sets are really exercised
    assert law_np.shape == (len(x), len(LAW_FIELDS))
    modes = law_np[:, LAW_FIELDS.index("mode")].astype(int)
    assert set(modes) == set(range(len(MODE_NAMES))), np.unique(modes, return_counts=True)
    laws = {
        "casadi": casadi_batch(f"crosschain_law_{GKEYS[g]}", x, a, theta, *par),
        "casadi-thread": casadi_batch(f"crosschain_law_{GKEYS[g]}", x, a, theta, *par, parallelization="thread"),
        "compiled": casadi_batch(f"crosschain_law_{GKEYS[g]}", x, a, theta, *par, compiled=True, library=library),
        "scalar": one_state_at_a_time(getattr(S, f"crosschain_law_{GKEYS[g]}"))(x, a, theta, *par),
    }
    # continuous outputs: assert_close; u (= B(xi) mu, |mu| <= 1, |u| <= ~30 here) below at 1e-12
    # relative and absolute; the discrete outputs exactly
    for label, out in laws.items():
        assert_array_equal(out[:, DISCRETE], law_np[:, DISCRETE], err_msg=label)
        assert_close(continuous(out), continuous(law_np), label)
    u_np = law_np[:, U_COLS]
    cf = CFeedback(gamma=GAMMA[g], alpha=a, theta=theta, tol=1e-9, scale=1.0, direction=plan[0],
                   d2_point=plan[1], library=library)
    assert (*cf.eps, cf.direction, cf.d2_point) == par
    us = {
        "numpy feedback": K.__dict__[f"crosschain_feedback_{GKEYS[g]}"](x, a, theta, *par),
        "casadi feedback": casadi_batch(f"crosschain_feedback_{GKEYS[g]}", x, a, theta, *par),
        "compiled feedback": casadi_batch(f"crosschain_feedback_{GKEYS[g]}", x, a, theta, *par, compiled=True,
                                          library=library),
        "CFeedback.__call__": np.array([cf(xr) for xr in x]),
        "CFeedback.call_batch (map)": cf.call_batch(x),
        "CFeedback.call_batch (ctypes loop)": np.vstack([cf.call_batch(x[i:i + 100]) for i in range(0, len(x), 100)]),
        "SwitchedFeedback": fb(x),
    }
    for label, u in us.items():
        assert_allclose(u, u_np, rtol=RTOL, atol=RTOL, err_msg=label)
    out = fb.law(x)
    assert_array_equal(out.case, law_np[:, LAW_FIELDS.index("case")].astype(int))
    assert_array_equal(out.mode, modes)


def test_feedback_function_single_call_matches_kernel(library):
    """feedback_function and compiled_function called once, outside any map."""
    x = np.array([-1.5, -0.1, -2.55, -1.58, 3.12])
    for g in GKEYS:
        par = (1e-9, 1e-9, 1e-9, 0, 0)  # tolerances, then the law's own plan
        ref = K.__dict__[f"crosschain_feedback_{GKEYS[g]}"](x, 1.0, 0.2, *par)
        for fn in (feedback_function(GAMMA[g]), feedback_function(g),
                   compiled_function(f"crosschain_feedback_{GKEYS[g]}", library)):
            assert fn.name() == f"crosschain_feedback_{GKEYS[g]}"
            u = np.asarray(fn(x, 1.0, 0.2, *par)).ravel()
            assert_allclose(u, ref, rtol=RTOL, atol=RTOL)


def test_cfeedback_tolerance_convention(library):
    """eps = (tol, tol*scale, tol*scale^3) as SwitchedFeedback: the scale decides r = 0 here."""
    x = np.array([2e-7, 0.5, 0.0, 0.3, 0.1])  # |x1| = 2e-7: r = 0 for eps_r = 3e-7, not for 1e-7
    for scale in (1.0, 3.0):
        fb = crosschain.SwitchedFeedback(alpha=1.0, gamma=0.0, tol=1e-7, scale=scale)
        cf = CFeedback(gamma=0.0, tol=1e-7, scale=scale, library=library)
        assert_allclose(cf.eps, fb.eps, rtol=0, atol=0)
        assert_allclose(cf(x), fb(x), rtol=RTOL, atol=RTOL)
        twin = CFeedback.from_feedback(fb.with_eps(1e-3, 1e-3, 1e-3), library=library)
        assert twin.eps == (1e-3, 1e-3, 1e-3)
    modes = [int(crosschain.SwitchedFeedback(gamma=0.0, tol=1e-7, scale=s).law(x).mode[0]) for s in (1.0, 3.0)]
    assert modes[0] != 6 and modes[1] == 6  # the two scales really classify x differently


def test_casadi_batch_chunks_and_broadcasts(library, monkeypatch):
    """Several chunks plus a padded tail, per-state and shared scalar inputs: same as the kernel."""
    monkeypatch.setattr(_casadi, "CHUNK", 64)
    rng = np.random.default_rng([SEED, 6])
    x, a = rng.uniform(-3, 3, (203, 5)), rng.uniform(0.3, 3, 203)
    for compiled in (False, True):
        got = casadi_batch("crosschain_x_to_xi_gpi", x, a, compiled=compiled, library=library)
        assert got.shape == (203, 5)
        assert_close(got, K.crosschain_x_to_xi_gpi(x, a), f"x_to_xi compiled={compiled}")
    J = casadi_batch("crosschain_jacobian_g0", x, 1.0)
    assert J.shape == (203, 5, 5)
    assert_close(J, K.crosschain_jacobian_g0(x, 1.0), "jacobian")
    assert casadi_batch("crosschain_inverse_r", x[:1], 1.0).shape == (1,)


def test_casadi_batch_from_several_threads_is_the_serial_result(library, monkeypatch):
    """The cached maps share their NumPy buffers; concurrent calls must not mix their chunks."""
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setattr(_casadi, "CHUNK", 32)  # many chunks per call, so the calls interleave
    rng = np.random.default_rng([SEED, 7])
    batches = [rng.uniform(-2, 2, (300, 5)) for _ in range(8)]
    par = (1.0, 0.4, 1e-9, 1e-9, 1e-9, 0, 0)  # alpha, theta, eps, the law's own plan
    serial = [casadi_batch("crosschain_feedback_gpi", x, *par, compiled=True, library=library) for x in batches]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda x: casadi_batch("crosschain_feedback_gpi", x, *par, compiled=True,
                                                        library=library), batches))
    for s_, t_ in zip(serial, threaded, strict=True):
        assert_array_equal(t_, s_)
    assert not np.array_equal(serial[0], serial[1])  # distinct batches, so a mix-up would show


# --------------------------------------------------------------------------- errors and caching


def test_compile_library_caches(library, monkeypatch):
    """The module's library was compiled into an empty folder; asking again never starts the compiler."""

    def no_compiler(*args, **kwargs):
        raise AssertionError(f"compiler started for a cached library: {args}")

    monkeypatch.setattr(_compiled.subprocess, "run", no_compiler)
    before = library.stat()
    build_dir = library.parent.parent
    first = compile_library(build_dir)  # known to this process
    monkeypatch.setattr(_compiled, "_LIBS", {})  # as a new process: found on disk by the source digest
    for again in (first, compile_library(build_dir), compile_library(str(build_dir))):
        assert again == library
        after = again.stat()
        assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    assert [p.name for p in library.parent.iterdir()] == [library.name]  # no temporary files left behind


def test_compile_library_digest_covers_the_included_headers(library, tmp_path, monkeypatch):
    """An edited helper header (#included by the sources) is a new library, not the cached one."""
    import importlib.resources
    import shutil

    src = importlib.resources.files("crosschain._generated") / "c"
    copy = tmp_path / "pkg" / "c"
    shutil.copytree(str(src), copy)
    helpers = copy / "crosschain_helpers.h"
    assert helpers.is_file()  # the hand-written helpers, emitted once and included
    monkeypatch.setattr(_compiled.importlib.resources, "files", lambda name: tmp_path / "pkg")

    def no_compiler(*args, **kwargs):
        raise RuntimeError("compiler started")  # the signal that the cache was (correctly) not used

    monkeypatch.setattr(_compiled.subprocess, "run", no_compiler)
    build_dir = library.parent.parent
    monkeypatch.setattr(_compiled, "_LIBS", {})
    assert compile_library(build_dir) == library  # the same sources: the cached library
    helpers.write_text(helpers.read_text() + "\n/* edited */\n")
    monkeypatch.setattr(_compiled, "_LIBS", {})
    with pytest.raises(RuntimeError, match="compiler started"):
        compile_library(build_dir)


def test_compile_library_without_or_with_failing_gcc(tmp_path, monkeypatch):
    monkeypatch.setattr(_compiled, "GCC", "no-such-compiler-for-crosschain")
    with pytest.raises(RuntimeError, match="not on PATH"):
        compile_library(tmp_path / "a")
    fake = tmp_path / "fake-gcc"
    fake.write_text("#!/bin/sh\necho 'crosschain.c:1: error: deliberate failure' >&2\nexit 1\n")
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setattr(_compiled, "GCC", str(fake))
    with pytest.raises(RuntimeError, match="deliberate failure"):
        compile_library(tmp_path / "b")
    leftovers = [p for p in (tmp_path / "b").rglob("*") if p.is_file()]
    assert leftovers == []


@pytest.mark.parametrize("bad", ["crosschain_nope", "crosschain_feedback", "", 3])
def test_unknown_name_raises(library, bad):
    for call in (lambda: load_function(bad), lambda: compiled_function(bad, library),
                 lambda: casadi_batch(bad, np.zeros((2, 5)))):
        with pytest.raises(ValueError, match=r"name: unknown generated function.*crosschain_f\b"):
            call()


def test_bad_arguments_raise(library):
    with pytest.raises(ValueError, match="gamma"):
        feedback_function(1.0)
    with pytest.raises(ValueError, match="gamma"):
        CFeedback(gamma=2.0, library=library)
    with pytest.raises(ValueError, match="alpha"):
        CFeedback(alpha=0.0, library=library)
    with pytest.raises(ValueError, match="tol"):
        CFeedback(tol=-1.0, library=library)
    with pytest.raises(ValueError, match="inputs"):
        casadi_batch("crosschain_f", np.zeros((3, 5)))
    with pytest.raises(ValueError, match="u: expected shape"):
        casadi_batch("crosschain_f", np.zeros((3, 5)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="u: batch of 4 rows"):
        casadi_batch("crosschain_f", np.zeros((3, 5)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="parallelization"):
        casadi_batch("crosschain_f", np.zeros((3, 5)), np.zeros(2), parallelization="openmp")
    with pytest.raises(ValueError, match="x: contains NaN"):
        casadi_batch("crosschain_f", np.full((3, 5), np.nan), np.zeros(2))


def test_cfeedback_validates_x(library):
    cf = CFeedback(gamma=math.pi, library=library)
    good = np.array([0.3, -0.2, 0.5, 0.1, -0.4])
    u = cf(good)
    for bad in (np.zeros(4), np.zeros((2, 5)), [1.0, 2.0], "abcde", np.zeros(5, dtype=complex)):
        with pytest.raises(ValueError, match="x"):
            cf(bad)
    for k in range(5):
        for v in (np.nan, np.inf, -np.inf):
            xb = good.copy()
            xb[k] = v
            with pytest.raises(ValueError, match="x: contains NaN or infinity"):
                cf(xb)
    assert_array_equal(cf(good), u)  # a rejected call leaves the instance usable
    assert_array_equal(cf(list(good)), u)  # lists and tuples of numbers
    assert_array_equal(cf(tuple(good)), u)
    assert_array_equal(cf([0, 0, 0, 0, 0]), cf(np.zeros(5)))
    with pytest.raises(ValueError, match="x"):
        cf([0.3, -0.2, 0.5, 0.1, [-0.4]])
    assert_array_equal(cf(good.astype(np.float32).astype(float)), cf(good.astype(np.float32)))
    out = cf(good)
    out[:] = 99.0  # the result is a copy, not the internal buffer
    assert_array_equal(cf(good), u)
    with pytest.raises(ValueError, match="X: expected a batch"):
        cf.call_batch(good)
    with pytest.raises(ValueError, match="X: contains NaN"):
        cf.call_batch(np.full((2, 5), np.inf))
    assert cf.call_batch(np.zeros((0, 5))).shape == (0, 2)


@pytest.mark.skipif(not hasattr(os, "getuid"), reason="POSIX ownership")
def test_default_build_dir_is_private(tmp_path, monkeypatch):
    """The default cache is <tmp>/crosschain-<uid>, and one owned by another user is refused."""
    monkeypatch.setattr(_compiled.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(_compiled, "_LIBS", {})
    assert _compiled.default_build_dir() == tmp_path / f"crosschain-{os.getuid()}"
    real_uid = os.getuid()
    monkeypatch.setattr(_compiled.os, "getuid", lambda: real_uid + 1)  # the folder we create is "foreign"
    with pytest.raises(RuntimeError, match="belongs to another user"):
        compile_library()


# --------------------------------------------------------------------------- CFeedback: keywords, threads


def test_cfeedback_takes_the_design_keywords_of_switched_feedback(library):
    """Keyword-only, with SwitchedFeedback's names: CFeedback(math.pi) cannot set alpha = pi."""
    import inspect

    params = inspect.signature(CFeedback).parameters
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in params.values())
    design = {"alpha", "gamma", "theta", "direction", "d2_point", "tol", "scale"}
    assert design | {"design", "library"} == set(params)
    assert design <= set(inspect.signature(crosschain.SwitchedFeedback).parameters)
    with pytest.raises(TypeError):
        CFeedback(math.pi, library=library)  # the old positional order (gamma, alpha)
    x = np.array([0.3, -0.2, 0.5, 0.1, -0.4])
    kw = {"alpha": 0.7, "gamma": 0.0, "theta": 0.3, "direction": -1, "d2_point": 1}
    fb = crosschain.SwitchedFeedback(**kw)
    cf = CFeedback(**kw, library=library)
    assert_allclose(cf(x), fb(x), rtol=RTOL, atol=RTOL)
    assert (cf.alpha, cf.gamma, cf.theta, cf.direction, cf.d2_point) == tuple(kw.values())
    assert cf.gamma is crosschain.Gamma.ZERO
    # the same choices as one design object, shared with SwitchedFeedback
    twin = CFeedback(design=crosschain.Design(**kw), library=library)
    assert twin.design == fb.design == cf.design
    assert_array_equal(twin(x), cf(x))
    assert repr(twin) == repr(cf)
    assert CFeedback.from_feedback(fb, library=library).design is fb.design
    with pytest.raises(ValueError, match="design: give either design= or alpha"):
        CFeedback(design=crosschain.Design(**kw), alpha=2.0, library=library)
    with pytest.raises(ValueError, match="design: theta is None"):
        CFeedback(design=crosschain.Design(**{**kw, "theta": None}), library=library)
    with pytest.raises(ValueError, match=r"design: expected a crosschain\.Design"):
        CFeedback(design=types.SimpleNamespace(**kw), library=library)
    with pytest.raises(ValueError, match="alpha: must be in the supported range"):
        CFeedback(alpha=1e4, library=library)  # the range SwitchedFeedback supports (crosschain.ALPHA_RANGE)


def test_cfeedback_shared_by_8_threads_is_the_serial_result(library):
    """One instance, 8 threads, 20,000 calls: every u is the serial u of its own state."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng([SEED, 8])
    X = rng.uniform(-2, 2, (2500, 5))
    cf = CFeedback(alpha=1.0, gamma=math.pi, theta=0.4, library=library)
    serial = np.array([cf(x) for x in X])
    serial_batch = cf.call_batch(X)
    assert_array_equal(serial_batch, serial)
    assert len(np.unique(serial, axis=0)) > 100  # distinct inputs: a call returning another state's u shows
    start = threading.Barrier(8)

    def work(k: int):
        order = np.random.default_rng(k).permutation(len(X))  # each thread its own order: calls overlap
        out = np.empty_like(serial)
        start.wait()
        for i in order:
            out[i] = cf(X[i])
        batches = [cf.call_batch(X[j:j + 50]) for j in range(0, len(X), 50)]
        return out, np.vstack(batches)

    with ThreadPoolExecutor(8) as pool:
        results = list(pool.map(work, range(8)))
    for single, batch in results:
        assert_array_equal(single, serial)
        assert_array_equal(batch, serial)


@pytest.mark.parametrize("g", ["0", "pi"])
def test_closed_form_step_all_backends_agree(library, g):
    """crosschain_step_<g> (the law and the closed form of its phase, derive/phases.py) in NumPy, CasADi's
    virtual machine and compiled C, at the start of every phase of real runs (every phase kind occurs)."""
    from crosschain._sim.closed_form import STEP_FIELDS
    from crosschain._sim.hybrid import run_phases

    rng = np.random.default_rng([SEED, 17, len(g)])
    rows, pars = [], []
    for x0 in np.vstack([[crosschain.PAPER_X0], rng.uniform(-2, 2, (12, 5)), [[0.0, 0.0, 0.0, 1.0, -2.0]]]):
        fb = crosschain.SwitchedFeedback.for_initial_state(x0, alpha=rng.choice([0.5, 1.0, 2.0]), gamma=GAMMA[g])
        run = run_phases(x0, alpha=fb.alpha, gamma_index=fb.gamma_index, theta=fb.theta, eps=fb.eps)
        for ph in run.phases:
            rows.append(ph.x)
            pars.append((fb.alpha, fb.theta, *fb.eps, 0.0, 0.0))
    x, p = np.array(rows), np.array(pars)
    name = f"crosschain_step_{GKEYS[g]}"
    ref = K.__dict__[name](x, *p.T)
    assert set(ref[:, STEP_FIELDS.index("mode")].astype(int)) >= {0, 1, 2, 3, 4, 5, 6}
    tail = slice(len(LAW_FIELDS), None)  # tau, x_end, u_peak after the law's outputs
    for label, out in {"casadi": casadi_batch(name, x, *p.T),
                       "compiled": casadi_batch(name, x, *p.T, compiled=True, library=library)}.items():
        assert_array_equal(out[:, DISCRETE], ref[:, DISCRETE], err_msg=label)
        assert_close(out[:, tail], ref[:, tail], label)


@pytest.mark.parametrize("g", ["0", "pi"])
def test_loop_coefficients_all_backends_agree(library, g):
    """crosschain_loop_coeffs_<g> (the travel's x, u in LOOP_MONOMIALS, derive/phases.py) in NumPy,
    the plain-float kernel the dense output calls, CasADi's virtual machine and compiled C."""
    from crosschain._generated import scalar_kernels as SK

    rng = np.random.default_rng([SEED, 19, len(g)])
    n = 40
    args = (rng.uniform(0, 3, n), rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-5, 5, n),
            rng.choice([-1.0, 1.0], n), rng.uniform(0.01, 50, n), rng.uniform(-np.pi, np.pi, n))
    name = f"crosschain_loop_coeffs_{GKEYS[g]}"
    ref = K.__dict__[name](*args)  # (n, 7, K)
    assert ref.shape[1:] == (7, len(K.LOOP_MONOMIALS))
    scalar = np.array([SK.__dict__[name](*(float(a[i]) for a in args)) for i in range(n)]).reshape(ref.shape)
    assert_close(scalar, ref, "scalar")
    for label, fn in {"casadi": crosschain.load_function(name), "compiled": compiled_function(name, library)}.items():
        # CasADi and C return the 70 outputs flat, in the spec's row-major order of (7, K)
        out = np.array([np.array(fn(*(float(a[i]) for a in args))) for i in range(n)])
        assert_close(out.reshape(ref.shape), ref, label)


def test_unit_input_law_agrees_on_every_backend(library):
    """Design(unit_input=True): u = K(x) / ||K(x)||. SwitchedFeedback (scalar and batch kernels),
    CFeedback (one call and call_batch), feedback_function(unit_input=True) (CasADi) and the
    solve_ivp phases give the same u, of norm 1; the
    generated travel integrand agrees between NumPy, CasADi and the compiled C."""
    rng = np.random.default_rng(41)
    X = rng.uniform(-2, 2, (200, 5))
    for i, g in enumerate(GAMMA):
        d = crosschain.Design(alpha=0.8 + i, gamma=GAMMA[g], theta=0.4, unit_input=True)
        fb = crosschain.SwitchedFeedback(design=d)
        cf = CFeedback.from_feedback(fb, library=library)
        assert cf.design.unit_input
        U = fb(X)
        assert_allclose(np.hypot(U[:, 0], U[:, 1]), 1.0, rtol=0, atol=4e-16)
        assert_allclose(cf.call_batch(X), U, rtol=RTOL, atol=RTOL)
        for x in X[:25]:
            assert_allclose(cf(x), fb(x), rtol=RTOL, atol=RTOL)
            assert_allclose(crosschain.switching_events(fb, x).u_start, fb(x), rtol=0, atol=0)
        assert_array_equal(cf(np.zeros(5)), np.zeros(2))  # the origin: 0, not 0 / 0
        # the CasADi Function (the generated law wrapped with the normalisation)
        fu = crosschain.feedback_function(GAMMA[g], unit_input=True)
        for x in (*X[:10], np.zeros(5)):
            assert_allclose(np.array(fu(x, d.alpha, d.theta, *fb.eps, 0, 0)).ravel(), fb(x), rtol=RTOL, atol=RTOL)
    phi, r, a = rng.uniform(-7, 7, 30), rng.uniform(0, 3, 30), rng.uniform(0.01, 50, 30)
    ref = K.crosschain_travel_norm(phi, r, a)
    for fn in (crosschain.load_function("crosschain_travel_norm"),
               compiled_function("crosschain_travel_norm", library)):
        got = np.array([float(fn(p, rr, aa)) for p, rr, aa in zip(phi, r, a, strict=True)])
        assert_allclose(got, ref, rtol=RTOL, atol=RTOL)
