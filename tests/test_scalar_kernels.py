"""The one-state kernels (generated/scalar_kernels.py) and the one-state path against the batch kernels.

The scalar kernels are the NumPy kernels' own operations (same CSE, same printed arithmetic)
on floats. +, -, *, /, sqrt, sin, cos agree to the bit; NumPy's array loops evaluate pow,
arccos and arctan2 with their own SIMD routines, which differ from the C library's by an ulp
(measured below), so functions that use those agree to a few ulps of the output's scale:

    |scalar - batch| <= ULPS * eps * (max |batch| over the column + |batch|)

ULPS = 16: an ulp of r (from pow/arccos) or of phi (from arctan2) moves the outputs by a few
ulps of their scale (z1, z2 are sums of terms of the size of the largest state, which cancel
near the switching sets, hence the column scale); measured <= 6 on these batches. The
discrete outputs (case, mode, mu, branch) must be identical.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
import sympy as sp

import crosschain
from crosschain._core import scalar as _onestate
from crosschain._core.kernels import LAW_FIELDS
from crosschain._generated import numpy_kernels as N
from crosschain._generated import scalar_helpers as H
from crosschain._generated import scalar_kernels as S
from derive.codegen.scalar_python import scalar_source
from derive.codegen.spec import Arg, Spec

from conftest import switching_set_xi

SEED = 20261216
EPS = np.finfo(float).eps
ULPS = 16  # see the module docstring
GKEYS = ("g0", "gpi")
GAMMA = {"g0": 0.0, "gpi": math.pi}
GAMMA_C = {"g0": 0.0, "gpi": -math.pi}
WEIGHTS = np.array([1, 1, 2, 3, 3])  # dilation weights of x1..x5 in (1)
DISCRETE = [LAW_FIELDS.index(k) for k in ("case", "mode", "mu1", "mu2", "branch")]
R_TARGET = LAW_FIELDS.index("r_target")
EXACT = ("crosschain_f", "crosschain_vector_fields", "crosschain_brackets", "crosschain_rotate")  # +, -, *, sin, cos


def assert_ulps(got, ref, what: str) -> None:
    """|got - ref| <= ULPS eps (column max |ref| + |ref|), nan where ref is nan (module docstring)."""
    got, ref = np.asarray(got, dtype=float).reshape(len(ref), -1), np.asarray(ref, dtype=float).reshape(len(ref), -1)
    assert got.shape == ref.shape, what
    assert np.array_equal(np.isnan(got), np.isnan(ref)), f"{what}: nan in different places"
    got, ref = np.nan_to_num(got, nan=0.0), np.nan_to_num(ref, nan=0.0)
    col = np.max(np.abs(ref), axis=0)
    err = np.abs(got - ref) / (EPS * (col + np.abs(ref)) + np.finfo(float).tiny)
    i, j = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() <= ULPS, f"{what}: {err.max():.1f} ulps at [{i}, {j}]: {got[i, j]!r} vs {ref[i, j]!r}"


def states(rng, g: str, lam: float, alpha: float, theta: float) -> np.ndarray:
    """Box states, states exactly on the switching sets (pre-rotated frame), r = 0, the origin;
    dilated by lam ((lam x1, lam x2, lam^2 x3, lam^3 x4, lam^3 x5) maps every set onto itself)."""
    xi = switching_set_xi(rng, GAMMA_C[g], per_psi=12, per_r0=20)
    on_sets = crosschain.rotate(crosschain.to_x(xi, alpha, GAMMA[g]), -theta)
    x = np.vstack([rng.uniform(-3, 3, (600, 5)), on_sets, np.zeros((1, 5))])
    return x * lam ** WEIGHTS


CASES = [(g, lam, plan) for g in GKEYS for lam in (1e-3, 1.0, 1e3) for plan in ((0, 0), (1, -1), (-1, 1))]


@pytest.mark.parametrize(("g", "lam", "plan"), CASES)
def test_scalar_law_is_the_batch_law(g, lam, plan):
    rng = np.random.default_rng([SEED, GKEYS.index(g), round(math.log10(lam)) + 3, plan[0] + 1])
    alpha, theta = rng.uniform(0.4, 2.5), rng.uniform(-math.pi, math.pi)
    x = states(rng, g, lam, alpha, theta)
    par = (alpha, theta, 1e-9, 1e-9 * (1 + lam), 1e-9 * (1 + lam) ** 3, *plan)
    batch = getattr(N, f"crosschain_law_{g}")(x, *par)
    one = np.array([getattr(S, f"crosschain_law_{g}")(row.tolist(), *par) for row in x])
    if lam == 1.0 and plan == (0, 0):  # every mode of Section III-D occurs: the switching sets are exercised
        assert set(batch[:, LAW_FIELDS.index("mode")].astype(int)) == set(range(8))
    np.testing.assert_array_equal(one[:, DISCRETE], batch[:, DISCRETE])
    # r_target = cbrt(|z2| / c) is compared as its cube: on z2 = 0 an ulp of z2 has a large cube root
    one[:, R_TARGET] **= 3
    batch[:, R_TARGET] **= 3
    assert_ulps(one, batch, f"law {g} lam={lam} plan={plan}")
    # the feedback is the law's u
    feedback = np.array([getattr(S, f"crosschain_feedback_{g}")(row.tolist(), *par) for row in x])
    np.testing.assert_array_equal(feedback, one[:, 4:6])


@pytest.mark.parametrize("g", GKEYS)
@pytest.mark.parametrize("lam", [1e-3, 1.0, 1e3])
def test_scalar_transforms_are_the_batch_transforms(g, lam):
    rng = np.random.default_rng([SEED, 7, GKEYS.index(g), round(math.log10(lam)) + 3])
    alpha = rng.uniform(0.4, 2.5)
    x = states(rng, g, lam, alpha, 0.0)
    xi = getattr(N, f"crosschain_x_to_xi_{g}")(x, alpha)
    mu = rng.uniform(-1, 1, (len(x), 2))
    xi_mu = [(r.tolist(), m.tolist(), alpha) for r, m in zip(xi, mu, strict=True)]
    cases = {
        "x_to_xi": (getattr(S, f"crosschain_x_to_xi_{g}"), [(r.tolist(), alpha) for r in x], xi),
        "xi_to_x": (getattr(S, f"crosschain_xi_to_x_{g}"), [(r.tolist(), alpha) for r in xi],
                    getattr(N, f"crosschain_xi_to_x_{g}")(xi, alpha)),
        "jacobian": (getattr(S, f"crosschain_jacobian_{g}"), [(r.tolist(), alpha) for r in xi],
                     getattr(N, f"crosschain_jacobian_{g}")(xi, alpha)),
        "xi_dot": (getattr(S, f"crosschain_xi_dot_{g}"), xi_mu,
                   getattr(N, f"crosschain_xi_dot_{g}")(xi, mu, alpha)),
        "mu_to_u": (S.crosschain_mu_to_u, xi_mu, N.crosschain_mu_to_u(xi, mu, alpha)),
        "inverse_r": (S.crosschain_inverse_r, [(r.tolist(), alpha) for r in x], N.crosschain_inverse_r(x, alpha)),
        "jacobian_det": (S.crosschain_jacobian_det, [(r.tolist(), alpha) for r in xi],
                         N.crosschain_jacobian_det(xi, alpha)),
    }
    for name, (fn, args, ref) in cases.items():
        assert_ulps(np.array([fn(*a) for a in args]), ref, f"{name} {g} lam={lam}")


def test_arithmetic_only_kernels_agree_to_the_bit():
    rng = np.random.default_rng([SEED, 8])
    x, u, th = rng.uniform(-3, 3, (500, 5)), rng.uniform(-2, 2, (500, 2)), 0.7
    ref = {"crosschain_f": N.crosschain_f(x, u), "crosschain_vector_fields": N.crosschain_vector_fields(x),
           "crosschain_brackets": N.crosschain_brackets(x), "crosschain_rotate": N.crosschain_rotate(x, th)}
    for name in EXACT:
        fn = getattr(S, name)
        args = {"crosschain_f": lambda i: (x[i].tolist(), u[i].tolist()),
                "crosschain_rotate": lambda i: (x[i].tolist(), th)}.get(name, lambda i: (x[i].tolist(),))
        got = np.array([fn(*args(i)) for i in range(len(x))])
        np.testing.assert_array_equal(got, ref[name].reshape(len(x), -1), err_msg=name)


def test_numpy_semantics_of_the_helpers():
    """_div, _pow, _fmin, _fmax, _sign (generated/scalar_helpers.py) return NumPy's values to the bit (sign of
    zero, nan, inf) where plain Python would raise, go complex or drop a nan."""
    vals = [0.0, -0.0, 1.5, -2.0, math.inf, -math.inf, math.nan]
    same = lambda a, b: (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))  # noqa: E731
    with np.errstate(all="ignore"):
        for a in vals:
            assert same(H._sign(a), float(np.sign(np.array([a]))[0])), a
            for b in vals:
                A, B = np.array([a]), np.array([b])
                assert same(H._div(a, b), float((A / B)[0])), (a, b)
                assert same(H._fmin(a, b), float(np.minimum(A, B)[0])), (a, b)
                assert same(H._fmax(a, b), float(np.maximum(A, B)[0])), (a, b)
            for e in (1 / 3, 1.5, -0.5):
                if not math.isinf(a):
                    assert same(H._pow(a, e) if a <= 0 else a**e, float((A ** e)[0])), (a, e)


def test_emitter_refuses_undeclared_symbols_and_unknown_functions():
    x, y, k = sp.symbols("x y k", real=True)
    arg = Arg("x", (x,), "the input", vector=False)
    with pytest.raises(ValueError, match="undeclared symbols k"):
        scalar_source(Spec("f", [arg], [x + k], (), "f", "out"))
    with pytest.raises(ValueError, match="undeclared symbols y"):
        scalar_source(Spec("f", [arg], [x], (), "f", "out", steps=[(k, x * y)]))
    for fn in (sp.gamma, sp.log):  # not translated with NumPy's semantics: refused
        with pytest.raises(ValueError, match=f"no scalar translation for {fn.__name__}"):
            scalar_source(Spec("f", [arg], [x + fn(x)], (), "f", "out"))


def test_exp_has_numpys_semantics_beyond_the_float_range():
    """exp is printed inline (the digital step's actuator lag): inf where math.exp would raise."""
    import math

    x = sp.Symbol("x", real=True)
    src, imports = scalar_source(Spec("f", [Arg("x", (x,), "the input", vector=False)], [sp.exp(x)], (), "f", "out"))
    ns: dict = {}
    exec(f"from math import {', '.join(imports)}\n" + src, ns)
    assert ns["f"](800.0) == math.inf and ns["f"](1.0) == math.exp(1.0) and ns["f"](-800.0) == 0.0


def test_a_branch_computes_only_its_own_temporaries():
    """A Piecewise step whose branch reads temporaries of its own is an if/elif chain with them inside
    (a sample pays only for the branch it takes), with the values of the conditional expression."""
    x, y, s = sp.symbols("x y s", real=True)
    heavy = sp.sin(x * y) ** 2 / y + sp.sin(x * y)  # CSE makes sin(x*y) a temporary of the first branch
    step = (s, sp.Piecewise((heavy, y > 0), (x + 1, True)))
    spec = Spec("f", [Arg("v", (x, y), "the input")], [s], (), "f", "out", steps=[step])
    src, imports = scalar_source(spec)
    assert "\n    if (y > 0.0):\n        _c0 = sin(x*y)\n" in src and "\n    else:\n        s = x + 1.0" in src, src
    ns: dict = {}
    exec(f"from math import {', '.join(imports)}\n" + src, ns)
    assert ns["f"]((0.5, 0.0)) == 1.5
    assert ns["f"]((0.5, 2.0)) == math.sin(1.0) ** 2 / 2.0 + math.sin(1.0)


def test_every_generated_function_documents_its_arguments_in_order():
    assert S.__all__ == N.__all__  # one scalar function for every batch kernel
    for name in S.__all__:
        fn = getattr(S, name)
        doc = inspect.getdoc(fn)
        params = list(inspect.signature(fn).parameters)
        assert params == list(inspect.signature(getattr(N, name)).parameters), name
        section = doc.split("Parameters\n----------\n", 1)[1].split("Returns", 1)[0]
        found = [line.split(" : ")[0] for line in section.splitlines() if " : " in line]
        assert found == params, (name, found)
        assert all(("shape (" in line or ": float" in line) for line in section.splitlines() if " : " in line)
        assert "Returns\n-------\n" in doc and ("shape (" in doc.split("Returns")[1] or "float" in doc), name


# --------------------------------------------------------------------------- the one-state path


@pytest.mark.parametrize("g", GKEYS)
def test_one_state_path_is_the_batch_path(g):
    """SwitchedFeedback(x), .case, .law, to_xi, to_x, xi_dot for one state against the same call on the batch."""
    rng = np.random.default_rng([SEED, 9, GKEYS.index(g)])
    alpha, theta = 0.8, 0.4
    x = np.vstack([states(rng, g, lam, alpha, theta)[::4] for lam in (1e-3, 1.0, 1e3)])
    K = crosschain.SwitchedFeedback(alpha=alpha, gamma=GAMMA[g], theta=theta, direction=1, tol=1e-9, scale=2.0)
    u, case, law = K(x), K.case(x), K.law(x)
    xi = crosschain.to_xi(x, alpha, GAMMA[g])
    mu = rng.uniform(-1, 1, (len(x), 2))
    back, rates = crosschain.to_x(xi, alpha, GAMMA[g]), crosschain.xi_dot(xi, mu, alpha, GAMMA[g])
    one = {"u": [], "xi": [], "x": [], "xi_dot": [], "mode": []}
    for i, row in enumerate(x):
        form = (row, row.tolist(), tuple(row.tolist()))[i % 3]  # every accepted form of one state
        assert K.case(form) == case[i]
        one["u"].append(K(form))
        one["mode"].append(int(K.law(form).mode[0]))
        one["xi"].append(crosschain.to_xi(form, alpha, GAMMA[g]))
        one["x"].append(crosschain.to_x(xi[i], alpha, GAMMA[g]))
        one["xi_dot"].append(crosschain.xi_dot(xi[i].tolist(), mu[i], alpha, GAMMA[g]))
    assert all(type(v) is np.ndarray and v.dtype == float for k in ("u", "xi", "x", "xi_dot") for v in one[k])
    np.testing.assert_array_equal(one["mode"], law.mode)
    assert_ulps(one["u"], u, "SwitchedFeedback(x)")
    assert_ulps(one["xi"], xi, "to_xi")
    assert_ulps(one["x"], back, "to_x")
    assert_ulps(one["xi_dot"], rates, "xi_dot")
    # r = 0: phi is set to gamma's representative, as on the batch
    r0 = np.array([0.0, 0.7, 0.0, 0.2, -0.1])
    np.testing.assert_array_equal(crosschain.to_xi(r0, 1.0, GAMMA[g]), crosschain.to_xi(r0[None], 1.0, GAMMA[g])[0])


def test_one_state_path_still_rejects_bad_input():
    K = crosschain.SwitchedFeedback()
    for bad in ([1.0, 2.0, math.nan, 0.0, 0.0], (0.0, math.inf, 0.0, 0.0, 0.0), [1.0] * 4,
                np.zeros(5, dtype=complex), ["1", 0.0, 0.0, 0.0, 0.0], np.zeros((5, 1))):
        with pytest.raises(ValueError, match="x"):
            K(bad)
        with pytest.raises(ValueError, match="x"):
            crosschain.to_xi(bad)
    with pytest.raises(ValueError, match="xi"):
        crosschain.to_x([-1.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="xi"):
        crosschain.xi_dot([-1.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="mu"):
        crosschain.xi_dot([1.0, 0.0, 0.0, 0.0, 0.0], [1.0, math.inf])


def test_huge_states_and_the_fallback_to_the_batch_kernel(monkeypatch):
    """Where NumPy overflows to inf and nan, so do the floats; should a Python float operation raise
    instead (OverflowError, ValueError), the one-state path is the batch kernel."""
    par = (1.0, 0.3, 1e-9, 1e-9, 1e-9, 0.0, 0.0)
    rng = np.random.default_rng([SEED, 10])
    for lam in (1e60, 1e120, 1e200, 1e300):
        for x in rng.uniform(-1, 1, (20, 5)) * lam:
            with np.errstate(all="ignore"):
                ref = N.crosschain_law_gpi(x[None], *par)[0]
            got = np.array(_onestate.law(1, x.tolist(), par[0], par[1], par[2:5], 0, 0))
            np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
            np.testing.assert_array_equal(got[DISCRETE], ref[DISCRETE])

    def overflowing(*args):
        raise OverflowError("math range error")

    x = [0.3, -0.2, 0.1, 0.5, -0.4]
    ref = N.crosschain_law_gpi(np.array([x]), *par)[0]
    monkeypatch.setattr(_onestate, "LAW", (overflowing, overflowing))
    np.testing.assert_array_equal(_onestate.law(1, x, par[0], par[1], par[2:5], 0, 0), ref)
