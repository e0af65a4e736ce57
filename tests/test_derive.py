"""The paper check (generated/paper_check.json) re-verified numerically, and the generated tree.

derive/paper/verify.py decides every row by symbolic simplification. Here each row built from a
printed formula (derive.paper.printed.PRINTED) is decided again by evaluation: the printed formula
and the quantity re-derived by derive.transform / derive.dynamics / derive.lie are evaluated
at 50 seeded random points in 30-digit mpmath arithmetic. "holds" rows must agree to 1e-12
relative, "erratum" rows must differ somewhere by more than 1e-6, so a wrong symbolic verdict
(a simplification that returns 0 too eagerly, or fails to) cannot hide. The rows that are
statements rather than formulas get their own numerical checks below.

Also tested: ERRATA.md lists exactly the erratum rows; every generated file carries its
provenance; ``python -m derive --out DIR`` reproduces generated/ byte for byte; the
``--check`` comparison reports a modified file; the free-symbol guard of derive.codegen.

The bracket convention on hand-worked brackets is tested in tests/test_lie.py.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
import os
import re
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import casadi
import mpmath
import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from derive import lie
from derive.__main__ import _compare_dirs
from derive.codegen.casadi_functions import casadi_function
from derive.codegen.numpy_batch import numpy_source
from derive.codegen.spec import Arg, Spec
from derive.dynamics import ddot, rdot
from derive.model import U, X, alpha, d, f, h1, h2, mu1, mu2, phi, r, theta, x1, x2, x3, x4, x5, z1, z2
from derive.paper.printed import PRINTED, qdot2, s, zeta
from derive.transform import literal_loop_integrals, rotation_block, w, zeta_sym

from conftest import GAMMA_C, GENERATED, ROOT, derived

SEED = 20240612
N_POINTS = 50
DPS = 30  # working precision of the numerical re-check (decimal digits)
HOLDS_RTOL = 1e-12  # "holds": printed and derived agree to this relative accuracy ...
ERRATUM_RTOL = 1e-6  # ... "erratum": they differ somewhere by more than this (relative, floor 1)
# at 30 digits the rounding of a formula of ~100 operations is ~1e-28 relative: 1e-12 is a
# pure identity test, while any real discrepancy (a wrong coefficient, sign or term) is O(1).


def load_rows() -> list[dict]:
    """Rows of paper_check.json (a list, or a dict with provenance and "rows")."""
    data = json.loads((GENERATED / "paper_check.json").read_text(encoding="utf-8"))
    return data["rows"] if isinstance(data, dict) else data


ROWS = load_rows()
BY_EQ = {row["eq"]: row for row in ROWS}


# ----------------------------------------------------------------------------- coverage

# Every numbered equation from (2) to (44) that states something checkable. Left out:
#   (11), (12)  notation C_k = cos(k phi), S_k = sin(k phi);
#   (13), (14)  the definition of the loop x1 = r C, x2 = alpha r S2 + d: they *define* the
#               coordinates r, d, phi (every other row checks their consequences);
#   (18), (19)  the definition of xi and of the state space M;
#   (43)        the definition of the design parameter gamma in {0, pi}.
# (45)-(48) define the sets sigma_0..sigma_3 (and (49) is their nesting, true by definition).
# (35)-(39) are one statement (the pre-rotation and the invariance of (1)) and one row.
EXPECTED_EQS = {2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 16, 17, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32,
                33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 44}
DEFINITIONS = {11, 12, 13, 14, 18, 19, 43}


def eq_numbers(label: str) -> set[int]:
    """Equation numbers a row label refers to: "(26) z1_dot" -> {26}, "(35)-(39)" -> 35..39."""
    rng = re.match(r"^\((\d+)\)-\((\d+)\)", label)
    if rng:
        return set(range(int(rng.group(1)), int(rng.group(2)) + 1))
    return {int(n) for n in re.findall(r"^\((\d+)\)", label)}


def test_rows_are_well_formed():
    assert len(ROWS) == len(BY_EQ), "row labels must be unique"
    for row in ROWS:
        assert set(row) == {"eq", "status", "printed", "derived", "note"}, row
        assert row["status"] in ("holds", "erratum"), row
        assert all(isinstance(row[k], str) and row[k] for k in row), row


def test_every_checkable_equation_is_covered():
    covered = set().union(*(eq_numbers(row["eq"]) for row in ROWS))
    assert EXPECTED_EQS <= covered, f"equations without a row: {sorted(EXPECTED_EQS - covered)}"
    assert not (covered & DEFINITIONS), "a definition has a row: move it out of DEFINITIONS"
    assert EXPECTED_EQS | DEFINITIONS == set(range(2, 45)), "every number in 2..44 is accounted for"


def test_lemmas_are_covered():
    labels = set(BY_EQ)
    # Lemma 1: (20) the singular set, (21) the polynomial and its unique positive root, (22)-(25)
    assert {"(20)", "(21)", "(21) root", "(22)", "(23)", "(24)", "(25)"} <= labels
    # Lemma 2: every component of (26) and both of (27), and the proof (28)-(33)
    assert {f"(26) {k}_dot" for k in ("r", "d", "phi", "z1", "z2")} <= labels
    assert {"(27) u1", "(27) u2", "(28)", "(29)", "(30)", "(31)", "(32)"} <= labels
    # Lemma 3, for both gammas: both points of D1 where phi can be (phi = gamma and the far
    # end gamma +- pi, in the branch (gamma - pi, gamma + pi]), both points of D2, and mu1 = 0
    for key, gc, pts40, pts41 in (("0", 0, ("0", "pi", "-pi"), ("pi/2", "-pi/2")),
                                  ("pi", -math.pi, ("-pi", "0", "-2*pi"), ("-pi/2", "-3*pi/2"))):
        assert {f"(40) phi={p} (gamma={key})" for p in pts40} <= labels
        assert {f"(41) phi={p} (gamma={key})" for p in pts41} <= labels
        assert f"(42) (gamma={key})" in labels
        for p in pts40:  # the points really are D1 = {gamma, gamma +- pi} of this gamma
            assert min(abs(float(sp.sympify(p)) - gc - k * math.pi) for k in (-1, 0, 1)) < 1e-12
    assert {"III-D Case 3, D1", "III-D Case 3, D2", "(50)", "III-D Case 2", "III-D Case 1"} <= labels


# ---------------------------------------------------------------- derivation, recomputed


@cache
def derivation() -> dict:
    """The derived objects, recomputed from derive/ (not read from generated/)."""
    shared = derived()  # the figure-8 map, inverse and mu-dynamics: conftest's, once a test process
    figs, invs, dyns = ({g: v[k] for g, v in shared.items()} for k in range(3))
    return {"fig": figs, "inv": invs, "dyn": dyns, "lit": literal_loop_integrals(PRINTED["(15)"])}


def _flat(obj) -> list[sp.Expr]:
    if isinstance(obj, sp.MatrixBase):
        return [sp.sympify(e) for e in obj]
    if isinstance(obj, (tuple, list)):
        return [e for item in obj for e in _flat(item)]
    return [sp.sympify(obj)]


def formula_pairs() -> dict[str, tuple[list[sp.Expr], list[sp.Expr]]]:
    """(printed, derived) per row label, with the substitutions derive/paper/verify.py makes.

    The derived side comes from derive.lie / derive.transform / derive.dynamics; the printed
    side is derive.paper.printed.PRINTED. Rows that are statements are checked in their own tests.
    """
    D = derivation()
    fig0, figpi, inv0 = D["fig"]["0"], D["fig"]["pi"], D["inv"]["0"]
    dyn0 = D["dyn"]["0"]
    on = dict(zip((x1, x2, x3, x4, x5), fig0.x, strict=True))  # x = x(xi), gamma = 0
    on3 = {k: on[k] for k in (x1, x2, x3)}
    h3 = lie.lie_bracket(h1, h2, X)
    pairs = {
        "(2)": (PRINTED["(2)"], h3),
        "(3)": (PRINTED["(3)"], lie.lie_bracket(h1, h3, X)),
        "(4)": (PRINTED["(4)"], lie.lie_bracket(h2, h3, X)),
    }
    g1, g2, g3 = PRINTED["(6)"]
    u3 = PRINTED["(7)"]
    pairs["(6)"] = (g1 * sp.Symbol("u1") + g2 * sp.Symbol("u2") + g3 * u3, f)
    pairs["(7)"] = (u3, f[2])
    # (8)-(10): the printed 1-form, with dx3 expanded through (1), against rows 3-5 of (1)
    names = {"x1": x1, "x2": x2, "x3": x3}
    for eq, k in (("(8)", 2), ("(9)", 3), ("(10)", 4)):
        (ca_, cb_), (na, nb), _area = PRINTED[eq]
        form = [sp.Integer(0), sp.Integer(0)]
        for coef, name in ((ca_, na), (cb_, nb)):
            if name == "x3":
                form[0] += coef * h1[2]
                form[1] += coef * h2[2]
            else:
                form[0 if names[name] == x1 else 1] += coef
        pairs[f"{eq} 1-form"] = (form, [h1[k], h2[k]])
    pairs["(15)"] = (PRINTED["(15)"], fig0.F[0])
    pairs["(16)"] = (PRINTED["(16)"] - z1, fig0.F[1])
    pairs["(17)"] = (PRINTED["(17)"] - z2, fig0.F[2])
    pairs["(44)"] = (PRINTED["(44)"], x4 - figpi.F[1])
    pairs["(44) z2 companion"] = (PRINTED["(17)"] - z2, figpi.F[2])
    pairs["(21)"] = (PRINTED["(21)"], inv0.cubic.subs({w: s**2, zeta_sym: zeta}))
    pairs["(22)"] = (PRINTED["(22)"].subs(on3), sp.atan2(sp.sin(phi), sp.cos(phi)))
    pairs["(23)"] = (PRINTED["(23)"], inv0.d)
    pairs["(24)"] = (PRINTED["(24)"], inv0.z[0])
    pairs["(25)"] = (PRINTED["(25)"], inv0.z[1])
    for k, name in enumerate(("r", "d", "phi", "z1", "z2")):
        pairs[f"(26) {name}_dot"] = (PRINTED["(26)"][k], dyn0.xi_dot[k])
    for k in range(2):
        pairs[f"(27) u{k + 1}"] = (PRINTED["(27)"][k], dyn0.u_of_mu[k])
    chain = dyn0.x_dot_chain
    pairs["(28)"] = (PRINTED["(28)"], chain[0])
    pairs["(29)"] = (PRINTED["(29)"], chain[1])
    pairs["(30)"] = (PRINTED["(30)"].subs(on3), chain[2])
    dd = sp.solve(dyn0.ddot_constraint, ddot)[0]  # d_dot in r_dot, from the x3 row of (1)
    for eq in ("(31a)", "(31)"):
        lhs, rhs = PRINTED[eq]
        pairs[eq] = (lhs.subs(on3).subs(ddot, dd), rhs.subs(on3))
    pairs["(32)"] = (PRINTED["(32)"], dyn0.xi_dot[0:3, 0])
    pairs["(33) z1 first line"] = (PRINTED["(33) z1 first line"].subs(on3),
                                   sp.diff(dyn0.xi_dot[3], mu1) / sp.cos(phi) * rdot)
    pairs["(33) z2 first line"] = (PRINTED["(33) z2 first line"].subs(on3), dyn0.xi_dot[4])
    # Lemma 3: every (40)/(41)/(42) row, at the point its label names, for its gamma
    for label in BY_EQ:
        m = re.match(r"^\((4[01])\) phi=(\S+) \(gamma=(0|pi)\)$", label)
        if m:
            p = sp.sympify(m.group(2))
            dyn = D["dyn"][m.group(3)]
            pairs[label] = ([e.subs(phi, p) for e in PRINTED[f"({m.group(1)})"]],
                            [e.subs(phi, p) for e in dyn.xi_dot])
        m = re.match(r"^\(42\) \(gamma=(0|pi)\)$", label)
        if m:
            pairs[label] = (PRINTED["(42)"], [e.subs(mu1, 0) for e in D["dyn"][m.group(1)].xi_dot])
    return {k: (_flat(a), _flat(b)) for k, (a, b) in pairs.items()}


# symbols are matched by name: PRINTED["(7)"] uses plain Symbol("u1"), the model real u1
def random_points(n: int = N_POINTS, seed: int = SEED) -> list[dict[str, mpmath.mpf]]:
    rng = np.random.default_rng(seed)
    positive = {"r", "alpha", "s", "rho"}
    names = ["x1", "x2", "x3", "x4", "x5", "u1", "u2", "r", "d", "phi", "z1", "z2", "alpha", "mu1", "mu2",
             "rdot", "ddot", "phidot", "qdot2", "s", "theta", "rho"]
    pts = []
    for _ in range(n):
        pt = {}
        for name in names:
            if name in positive:
                v = rng.uniform(0.2, 2.5)
            elif name == "phi":
                v = rng.uniform(-2 * math.pi, 2 * math.pi)
            else:
                v = rng.uniform(-2.0, 2.0)
            pt[name] = mpmath.mpf(float(v))
        pts.append(pt)
    return pts


def evaluate(exprs: list[sp.Expr], points: list[dict]) -> list[list[mpmath.mpf]]:
    """Each expression at each point (mpmath, DPS digits); symbols looked up by name."""
    syms = sorted(set().union(*(e.free_symbols for e in exprs)), key=str)
    fn = sp.lambdify(syms, exprs, modules="mpmath")
    with mpmath.workdps(DPS):
        return [[mpmath.mpf(v) for v in fn(*(pt[str(sy)] for sy in syms))] for pt in points]


def numeric_verdict(printed: list, derived: list, points: list[dict]) -> tuple[float, float]:
    """Largest relative difference: (scaled by max(|a|, |b|), scaled by max(|a|, |b|, 1))."""
    assert len(printed) == len(derived), "printed and derived differ in size"
    a, b = evaluate(printed, points), evaluate(derived, points)
    worst_rel, worst_floor = 0.0, 0.0
    with mpmath.workdps(DPS):
        for pa, pb in zip(a, b, strict=True):
            for va, vb in zip(pa, pb, strict=True):
                diff = abs(va - vb)
                # floor 1e-10: at points of size 0.2-2.5 a nonzero value of these formulas is far
                # larger, so only an exact zero on both sides (0 = 0 entries) uses the floor
                scale = max(abs(va), abs(vb))
                worst_rel = max(worst_rel, float(diff / max(scale, mpmath.mpf("1e-10"))))
                worst_floor = max(worst_floor, float(diff / max(scale, 1)))
    return worst_rel, worst_floor


@cache
def pairs_cached() -> dict:
    return formula_pairs()


FORMULA_ROWS = [eq for eq in BY_EQ if re.match(
    r"^\((2|3|4|6|7|15|16|17|44|21|22|23|24|25|28|29|30|31a|31|32)\)$|^\((8|9|10)\) 1-form$|"
    r"^\(44\) z2 companion$|^\(2[67]\) |^\(33\) |^\(4[012]\) ", eq)]


@pytest.mark.parametrize("eq", FORMULA_ROWS)
def test_formula_row_status_holds_numerically(eq):
    printed, derived = pairs_cached()[eq]
    worst_rel, worst_floor = numeric_verdict(printed, derived, random_points())
    if BY_EQ[eq]["status"] == "holds":
        assert worst_rel <= HOLDS_RTOL, f"{eq} is 'holds' but differs by {worst_rel:.3g} (relative)"
    else:
        assert worst_floor > ERRATUM_RTOL, f"{eq} is 'erratum' but agrees to {worst_floor:.3g}"


def test_29_is_exactly_the_qdot2_typo():
    printed, derived = pairs_cached()["(29)"]
    worst, _ = numeric_verdict([e.subs(qdot2, ddot) for e in printed], derived, random_points())
    assert worst <= HOLDS_RTOL


# --- the printed integrals of (15)-(17), by quadrature --------------------------------

_t = sp.Symbol("t_", real=True)


def _loop_integrands() -> list[sp.Expr]:
    """Integrands of the first lines of (15)-(17) along the loop (13)-(14) at angle _t.

    (16)-(17) use x3 as printed in (15), as the paper does."""
    q1, q2 = r * sp.cos(_t), alpha * r * sp.sin(2 * _t) + d
    x3c = PRINTED["(15)"].subs(phi, _t)
    return [-q2 * sp.diff(q1, _t) + q1 * sp.diff(q2, _t),
            -x3c * sp.diff(q1, _t) + q1 * sp.diff(x3c, _t),
            -x3c * sp.diff(q2, _t) + q2 * sp.diff(x3c, _t)]


@pytest.mark.parametrize("k", [0, 1, 2], ids=["(15)", "(16)", "(17)"])
def test_printed_integral_rows_by_quadrature(k):
    eq = ("(15)", "(16)", "(17)")[k]
    closed = (PRINTED["(15)"], PRINTED["(16)"] - z1, PRINTED["(17)"] - z2)[k]
    integrand = sp.lambdify((_t, r, d, alpha), _loop_integrands()[k], modules="mpmath")
    closed_fn = sp.lambdify((r, d, alpha, phi), closed, modules="mpmath")
    lit_fn = sp.lambdify((r, d, alpha, phi), derivation()["lit"][k], modules="mpmath")
    worst_closed, worst_lit = 0.0, 0.0
    with mpmath.workdps(DPS):
        for pt in random_points(20, seed=SEED + k):
            rr, dd_, aa, pp = pt["r"], pt["d"], pt["alpha"], pt["phi"]
            integral = mpmath.quad(lambda t, rr=rr, dd_=dd_, aa=aa: integrand(t, rr, dd_, aa), [0, pp])
            scale = max(abs(integral), 1)
            worst_closed = max(worst_closed, float(abs(integral - closed_fn(rr, dd_, aa, pp)) / scale))
            worst_lit = max(worst_lit, float(abs(integral - lit_fn(rr, dd_, aa, pp)) / scale))
    # the row's "derived" is derive.transform.literal_loop_integrals: it must be the integral
    assert worst_lit <= HOLDS_RTOL
    if BY_EQ[f"{eq} integral"]["status"] == "holds":
        assert worst_closed <= HOLDS_RTOL
    else:
        assert worst_closed > ERRATUM_RTOL


# --- (8)-(10) "= integral dx_a ^ dx_b": the holonomy over a closed loop against its area


def _h_fields(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h1, h2 of (1), typed from the paper independently of derive/ and the runtime."""
    return (np.array([1.0, 0.0, -x[1], -x[2] - x[0] * x[1], -x[1] ** 2]),
            np.array([0.0, 1.0, x[0], x[0] ** 2, -x[2] + x[0] * x[1]]))


def _loop_run(q, dq, x0, n=20001):
    """(1) along the closed planar path q(t), t in [0, 2 pi]: states at n uniform times."""

    def rhs(t, x):
        a, b = _h_fields(x)
        u = dq(t)
        return a * u[0] + b * u[1]

    tt = np.linspace(0.0, 2 * math.pi, n)
    sol = solve_ivp(rhs, (0.0, 2 * math.pi), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=tt)
    assert sol.success
    return sol.y.T


def _shoelace(a: np.ndarray, b: np.ndarray) -> float:
    """Signed area of the closed polygon (a_i, b_i), counter-clockwise positive."""
    return 0.5 * float(np.sum(a[:-1] * b[1:] - a[1:] * b[:-1]))


@pytest.mark.parametrize("eq", ["(8)", "(9)", "(10)"])
def test_area_rows_by_integrating_a_closed_loop(eq):
    """Delta x_k over a loop closed in the (x_a, x_b) plane, over the polygon's area.

    (8): an ellipse in (x1, x2). (9), (10): a figure-8 in (x1, x2), tilted by 0.7 rad, whose
    x1-x2 area is zero, so x3 closes too and the loop is closed in (x1, x3) and (x2, x3)."""
    if eq == "(8)":
        q = lambda t: (0.3 + 1.2 * math.cos(t), -0.4 + 0.7 * math.sin(t))  # noqa: E731
        dq = lambda t: (-1.2 * math.sin(t), 0.7 * math.cos(t))  # noqa: E731
    else:
        c, s_ = math.cos(0.7), math.sin(0.7)
        p = lambda t: (1.1 * math.cos(t), 0.8 * math.sin(2 * t) + 0.3)  # noqa: E731
        dp = lambda t: (-1.1 * math.sin(t), 1.6 * math.cos(2 * t))  # noqa: E731
        q = lambda t: (c * p(t)[0] - s_ * p(t)[1], s_ * p(t)[0] + c * p(t)[1])  # noqa: E731
        dq = lambda t: (c * dp(t)[0] - s_ * dp(t)[1], s_ * dp(t)[0] + c * dp(t)[1])  # noqa: E731
    xs = _loop_run(q, dq, np.array([*q(0.0), 0.5, -0.2, 0.1]))
    assert_allclose(xs[-1, :2], xs[0, :2], atol=1e-12)  # closed in q
    _, (na, nb), printed_factor = PRINTED[eq]
    ia, ib = int(na[1]) - 1, int(nb[1]) - 1
    k = {"(8)": 2, "(9)": 3, "(10)": 4}[eq]
    assert abs(xs[-1, max(ia, ib)] - xs[0, max(ia, ib)]) < 1e-10  # closed in (x_a, x_b)
    area = _shoelace(xs[:, ia], xs[:, ib])
    assert abs(area) > 0.1  # not a degenerate loop
    ratio = (xs[-1, k] - xs[0, k]) / area
    # polygon area with 20001 vertices on a smooth curve: relative error ~ (2 pi / 2e4)^2 = 1e-7
    assert abs(ratio - 2.0) < 1e-5, ratio
    assert BY_EQ[f"{eq} area"]["derived"].startswith("2 x area")
    holds = abs(ratio - printed_factor) <= 1e-5
    assert BY_EQ[f"{eq} area"]["status"] == ("holds" if holds else "erratum")


# --- rows that are statements ----------------------------------------------------------


def _np_fields(exprs, syms):
    return sp.lambdify(syms, exprs, modules="numpy")


def test_5_larc_determinant_and_growth_vector_numerically():
    h3 = lie.lie_bracket(h1, h2, X)
    cols = [h1, h2, h3, lie.lie_bracket(h1, h3, X), lie.lie_bracket(h2, h3, X)]
    fn = _np_fields(sp.Matrix.hstack(*cols), X)
    rng = np.random.default_rng(SEED)
    dets, ranks = [], set()
    for xv in rng.uniform(-3, 3, size=(N_POINTS, 5)):
        M = np.array(fn(*xv), dtype=float)
        dets.append(np.linalg.det(M))
        ranks.add(tuple(np.linalg.matrix_rank(M[:, :k]) for k in (2, 3, 5)))
    assert_allclose(dets, 72.0, rtol=1e-12)  # entries are small integers and x's: det exact to ~1e-14
    assert BY_EQ["(5)"]["derived"].endswith("= 72") and BY_EQ["(5)"]["status"] == "holds"
    assert ranks == {(2, 3, 5)}
    assert BY_EQ["(5) growth"]["derived"] == "(2, 3, 5)" and BY_EQ["(5) growth"]["status"] == "holds"


def test_20_r_zero_is_x1_x3_zero_and_z_is_x4_x5():
    fig0 = derivation()["fig"]["0"]
    fn = _np_fields(list(fig0.x), (r, d, phi, z1, z2, alpha))
    rng = np.random.default_rng(SEED)
    for dd_, pp, zz1, zz2, aa in rng.uniform(-2, 2, size=(N_POINTS, 5)):
        xv = np.array(fn(0.0, dd_, pp, zz1, zz2, abs(aa) + 0.1), dtype=float)
        assert_allclose(xv, [0.0, dd_, 0.0, zz1, zz2], atol=1e-15)
    # conversely r > 0 keeps (x1, x3) off zero along the whole loop: x1^2 + x3^2 >= c r^2 min(1, r)^2
    grid = np.linspace(-math.pi, math.pi, 2001)
    for rr, dd_, aa in rng.uniform(0.05, 2, size=(N_POINTS, 3)):
        xv = np.array([np.broadcast_to(c, grid.shape) for c in fn(rr, dd_ - 1, grid, 0.0, 0.0, aa)])
        assert np.min(np.hypot(xv[0], xv[2])) > 1e-3 * rr * min(rr, 1)
    assert BY_EQ["(20)"]["status"] == "holds"


def test_21_root_is_the_unique_positive_root_on_the_loop():
    D = derivation()
    fig0 = D["fig"]["0"]
    P = sp.lambdify((s, x1, x2, x3, alpha), PRINTED["(21)"], modules="mpmath")
    onx = sp.lambdify((r, d, phi, alpha), list(fig0.x[:3]), modules="mpmath")
    with mpmath.workdps(DPS):
        for pt in random_points():
            rr, aa = pt["r"], pt["alpha"]
            q1, q2, q3 = onx(rr, pt["d"], pt["phi"], aa)
            zz = 3 * (q3 + q1 * q2) / (4 * aa)
            terms = [rr**6, 3 * q1**2 * rr**4, zz**2 * rr**2, 4 * q1**6]
            assert abs(P(rr, q1, q2, q3, aa)) <= 1e-25 * max(abs(t) for t in terms)
            roots = np.roots([1.0, 3 * float(q1) ** 2, -float(zz) ** 2, -4 * float(q1) ** 6])  # in w = s^2
            pos = [z for z in roots if abs(z.imag) <= 1e-9 * max(1, abs(z)) and z.real > 0]
            assert len(pos) == 1
            assert_allclose(math.sqrt(pos[0].real), float(rr), rtol=1e-9)
    assert BY_EQ["(21) root"]["status"] == "holds"


def test_iiic_singular_set_printed_is_wrong():
    """det dx/dxi = 4 alpha r^2 (2C^4 - C^2 + 2)/3: zero on r = 0 (x1 = x3 = 0) only, and
    nonzero at the states with x1 = x2 = 0, x3 != 0 that the paper calls singular."""
    fig0 = derivation()["fig"]["0"]
    J = sp.lambdify((r, d, phi, z1, z2, alpha), fig0.jacobian, modules="numpy")
    X_of = sp.lambdify((r, d, phi, z1, z2, alpha), list(fig0.x), modules="numpy")
    rng = np.random.default_rng(SEED)
    for rr, dd_, pp, zz1, zz2, aa in rng.uniform(0.1, 2, size=(N_POINTS, 6)):
        det = np.linalg.det(np.array(J(rr, dd_, pp, zz1, zz2, aa), dtype=float))
        c = math.cos(pp)
        assert_allclose(det, 4 * aa * rr**2 * (2 * c**4 - c**2 + 2) / 3, rtol=1e-10)
        # xi = (r, 0, pi/2, z) maps to x1 = x2 = 0, x3 = 4/3 alpha r^2 != 0; the Jacobian is regular
        xv = np.array(X_of(rr, 0.0, math.pi / 2, zz1, zz2, aa), dtype=float)
        assert_allclose(xv[:3], [0.0, 0.0, 4 * aa * rr**2 / 3], rtol=1e-13, atol=1e-15)
        assert abs(np.linalg.det(np.array(J(rr, 0.0, math.pi / 2, zz1, zz2, aa), dtype=float))) > 1e-3
    J0 = np.array(J(0.0, 0.3, 0.4, 0.1, 0.2, 1.0), dtype=float)
    assert np.all(J0[:, 2] == 0.0)  # at r = 0 the phi column vanishes: singular
    assert BY_EQ["III-C singular set"]["status"] == "erratum"


def test_34_prerotation_angle_aligns_q_with_x1():
    M = sp.lambdify((theta, *X), rotation_block(theta) * sp.Matrix(X), modules="numpy")
    th_fn = sp.lambdify((x1, x2), PRINTED["(34)"], modules="numpy")
    rng = np.random.default_rng(SEED)
    for xv in rng.uniform(-2, 2, size=(N_POINTS, 5)):
        xb = np.array(M(th_fn(xv[0], xv[1]), *xv), dtype=float).ravel()
        assert_allclose(xb[:2], [math.hypot(xv[0], xv[1]), 0.0], atol=1e-14)
    assert BY_EQ["(34)"]["status"] == "holds"


def test_35_39_rotation_invariance_numerically():
    M = rotation_block(theta)
    R = sp.Matrix([[sp.cos(theta), sp.sin(theta)], [-sp.sin(theta), sp.cos(theta)]])
    lhs = sp.lambdify((theta, *X, *U), M * f, modules="numpy")
    xb, ub = sp.symbols("xb1:6", real=True), sp.symbols("ub1:3", real=True)
    f_bar = sp.lambdify((*xb, *ub), f.subs(dict(zip(X, xb, strict=True))).subs(dict(zip(U, ub, strict=True))))
    Mx = sp.lambdify((theta, *X), M * sp.Matrix(X))
    Ru = sp.lambdify((theta, *U), R * sp.Matrix(U))
    rng = np.random.default_rng(SEED)
    for v in rng.uniform(-2, 2, size=(N_POINTS, 8)):
        th, xv, uv = v[0] * 2, v[1:6], v[6:8]
        a = np.array(lhs(th, *xv, *uv), dtype=float).ravel()
        b = np.array(f_bar(*np.ravel(Mx(th, *xv)), *np.ravel(Ru(th, *uv))), dtype=float).ravel()
        assert_allclose(a, b, atol=1e-13 * max(1, np.max(np.abs(a))))
    assert BY_EQ["(35)-(39)"]["status"] == "holds"


def _xi_dot_fn(key: str):
    return sp.lambdify((r, d, phi, alpha, mu1, mu2), list(derivation()["dyn"][key].xi_dot), modules="numpy")


GAMMA_ROW = {"0": "", "pi": " (gamma=pi)"}  # suffix of the Section III-D rows for gamma = pi


@pytest.mark.parametrize("key", ["0", "pi"])
def test_iiid_case3_d1_printed_rule_fails(key):
    """mu1 = -sgn(z1) on D1: at phi = gamma it cannot move z1; at one far end it increases |z1|."""
    fn, gc = _xi_dot_fn(key), GAMMA_C[key]
    rng = np.random.default_rng(SEED)
    signs = rng.choice([-1.0, 1.0], size=N_POINTS)
    for (rr, dd_, aa, zz), sg in zip(rng.uniform(0.2, 2, size=(N_POINTS, 4)), signs, strict=True):
        zz1 = sg * zz
        m1 = -np.sign(zz1)  # the printed rule
        assert abs(fn(rr, dd_, gc, aa, m1, 0.0)[3]) < 1e-12 * rr**2  # z1 does not move at phi = gamma
        # d|z1|/dt at the two far ends gamma -+ pi: the rule is right at one, wrong at the other
        rates = [np.sign(zz1) * fn(rr, dd_, far, aa, m1, 0.0)[3] for far in (gc - math.pi, gc + math.pi)]
        assert sorted(np.sign(rates)) == [-1.0, 1.0]
    assert BY_EQ["III-D Case 3, D1" + GAMMA_ROW[key]]["status"] == "erratum"


def test_iiid_case3_d2_printed_rule_holds():
    """mu1 = sgn(z2) on D2 decreases |z2| at both points of D2, for both gammas."""
    rng = np.random.default_rng(SEED)
    for key in ("0", "pi"):
        fn, gc = _xi_dot_fn(key), GAMMA_C[key]
        signs = rng.choice([-1.0, 1.0], size=(N_POINTS, 1))
        for rr, dd_, aa, zz2 in rng.uniform(0.2, 2, size=(N_POINTS, 4)) * np.hstack([np.ones((N_POINTS, 3)),
                                                                                      signs]):
            for p in (gc + math.pi / 2, gc - math.pi / 2):
                assert np.sign(zz2) * fn(rr, dd_, p, aa, np.sign(zz2), 0.0)[4] < 0
    assert BY_EQ["III-D Case 3, D2"]["status"] == "holds"
    assert BY_EQ["III-D Case 3, D2 (gamma=pi)"]["status"] == "holds"


def test_50_printed_rule_stops_at_phi_gamma():
    """At phi = gamma, z1 = 0, z2 != 0, (50) gives mu = (0, -sgn(0)) = 0: the state rests off sigma2."""
    for key in ("0", "pi"):
        fn, gc = _xi_dot_fn(key), GAMMA_C[key]
        mu = (0.0, -float(np.sign(gc - gc)))
        assert mu == (0.0, 0.0)
        assert np.all(np.array(fn(0.7, 0.3, gc, 1.2, *mu), dtype=float) == 0.0)
    assert BY_EQ["(50)"]["status"] == "erratum"


@pytest.mark.parametrize("key", ["0", "pi"])
def test_iiid_case2_moves_r_alone(key):
    """At phi = gamma, mu1 = -sgn(C) decreases r and leaves d, z1, z2 unchanged (sigma2 kept)."""
    fn, gc = _xi_dot_fn(key), GAMMA_C[key]
    rng = np.random.default_rng(SEED)
    for rr, dd_, aa in rng.uniform(0.05, 2, size=(N_POINTS, 3)):
        v = np.array(fn(rr, dd_ - 1, gc, aa, -np.sign(math.cos(gc)), 0.0), dtype=float)
        assert_allclose(v, [-1.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12 * max(1, dd_**2 + rr**2))
    assert BY_EQ["III-D Case 2" + GAMMA_ROW[key]]["status"] == "holds"


def test_iiid_case1_printed_rule_cannot_move_d():
    """At phi = gamma, d_dot = 0 for every mu1: mu1 = -sgn(d) leaves d where it is."""
    for key in ("0", "pi"):
        fn, gc = _xi_dot_fn(key), GAMMA_C[key]
        for dd_ in (-1.3, 0.4):
            for rr in (0.0, 0.5):
                assert abs(fn(rr, dd_, gc, 1.0, -np.sign(dd_), 0.0)[1]) < 1e-15
    assert BY_EQ["III-D Case 1"]["status"] == "erratum"


STATEMENT_ROWS = {"(5)", "(5) growth", "(8) area", "(9) area", "(10) area", "(15) integral", "(16) integral",
                  "(17) integral", "(20)", "(21) root", "III-C singular set", "(34)", "(35)-(39)",
                  "III-D Case 3, D1", "III-D Case 3, D2", "(50)", "III-D Case 2", "III-D Case 1",
                  "III-D Case 3, D1 (gamma=pi)", "III-D Case 3, D2 (gamma=pi)", "III-D Case 2 (gamma=pi)"}


def test_every_row_is_rechecked_numerically():
    unchecked = set(BY_EQ) - set(FORMULA_ROWS) - STATEMENT_ROWS
    assert not unchecked, f"rows without a numerical re-check: {sorted(unchecked)}"
    assert set(pairs_cached()) == set(FORMULA_ROWS)


# ------------------------------------------------------------------------------ ERRATA.md


def test_errata_md_lists_exactly_the_erratum_rows():
    text = (GENERATED / "ERRATA.md").read_text(encoding="utf-8")
    body, _, holds_part = text.partition("\n## Rows that hold\n")
    assert holds_part, "ERRATA.md has no 'Rows that hold' section"
    headings = re.findall(r"^## (.+)$", body, flags=re.M)
    errata = [row for row in ROWS if row["status"] == "erratum"]
    assert headings == [row["eq"] for row in errata]
    for row in errata:
        section = body.split(f"\n## {row['eq']}\n", 1)[1].split("\n## ", 1)[0]
        assert f"- printed: `{row['printed']}`" in section
        assert f"- derived: `{row['derived']}`" in section
        assert f"- why: {row['note']}" in section
    table = re.findall(r"^\| (.+?) \| `", holds_part, flags=re.M)
    assert table == [row["eq"] for row in ROWS if row["status"] == "holds"]
    n_err = len(errata)
    assert f"{len(ROWS)} checks, {len(ROWS) - n_err} hold, {n_err} errata." in text


# ----------------------------------------------------------------------------- provenance


def generated_files(root: Path = GENERATED) -> list[Path]:
    """The files MANIFEST.json describes: all of generated/ but generated/systems/, whose folders carry their own
    manifest.json (the format crosschain.systems.load reads; tests/test_systems_generated.py checks them)."""
    return sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and p.relative_to(root).parts[0] != "systems")


def header_lines(emitter: str) -> list[str]:
    return [f"Generated by {emitter} -- DO NOT EDIT BY HAND.",
            "Regenerate with: make generate  (python -m derive)",
            f"SymPy {sp.__version__}, CasADi {casadi.__version__}"]


COMMENT = {".py": ("", "# "), ".c": ("/*\n", " * "), ".h": ("/*\n", " * "), ".md": ("<!--\n", "  ")}
MANIFEST = json.loads((GENERATED / "MANIFEST.json").read_text())


def test_header_names_an_existing_script():
    assert (ROOT / "derive" / "__main__.py").is_file()
    assert "generate:" in (ROOT / "Makefile").read_text() and "$(PY) -m derive" in (ROOT / "Makefile").read_text()


def test_every_generated_file_names_the_emitter_module_that_wrote_it():
    """MANIFEST.json's written_by covers every file of generated/ and names a module of derive/codegen/."""
    assert set(MANIFEST["written_by"]) == {p.relative_to(GENERATED).as_posix() for p in generated_files()}
    for path, emitter in MANIFEST["written_by"].items():
        assert emitter.startswith("derive/codegen/") and (ROOT / emitter).is_file(), (path, emitter)
    assert MANIFEST["written_by"]["c/crosschain_helpers.h"] == "derive/codegen/c_printer.py"
    assert MANIFEST["written_by"]["numpy_kernels.py"] == "derive/codegen/numpy_batch.py"


@pytest.mark.parametrize("path", [p.relative_to(GENERATED).as_posix() for p in generated_files()])
def test_generated_file_has_provenance(path):
    p = GENERATED / path
    emitter = MANIFEST["written_by"][path]
    if p.suffix in COMMENT:
        opening, prefix = COMMENT[p.suffix]
        expected = opening + "".join(prefix + line + "\n" for line in header_lines(emitter))
        assert p.read_text(encoding="utf-8").startswith(expected), f"{path}: no provenance header"
    elif p.suffix == ".casadi" or path == "paper_check.json":
        # a CasADi serialisation cannot carry a comment, and the issue fixes paper_check.json as a bare list
        # of rows: generated/MANIFEST.json records their provenance and digests
        assert MANIFEST["files"][path] == hashlib.sha256(p.read_bytes()).hexdigest()
        assert MANIFEST["sympy"] == sp.__version__ and MANIFEST["casadi"] == casadi.__version__
        if p.suffix == ".casadi":
            assert MANIFEST["functions"][p.stem]["file"] == p.name
    elif p.suffix == ".json":
        data = json.loads(p.read_text(encoding="utf-8"))
        assert isinstance(data, dict), f"{path}: JSON without provenance fields"
        assert data.get("generated_by") == emitter == "derive/codegen/manifest.py"
        assert data.get("regenerate") == "make generate  (python -m derive)"
        assert data.get("sympy") == sp.__version__ and data.get("casadi") == casadi.__version__
    else:
        pytest.fail(f"{path}: unexpected kind of generated file; teach this test its header")


def test_one_manifest_lists_every_generated_function():
    """One manifest (generated/MANIFEST.json): its function table is the NumPy module's, file for file."""
    from crosschain._generated import numpy_kernels

    manifest = json.loads((GENERATED / "MANIFEST.json").read_text())
    assert sorted(p.relative_to(GENERATED).as_posix() for p in GENERATED.rglob("MANIFEST.json")) == ["MANIFEST.json"]
    on_disk = {p.stem for p in (GENERATED / "casadi").glob("*.casadi")}
    assert set(manifest["functions"]) == on_disk == set(numpy_kernels.__all__) and on_disk
    # every .casadi file and paper_check.json, and nothing else, has its digest recorded
    assert set(manifest["files"]) == {f"casadi/{n}.casadi" for n in on_disk} | {"paper_check.json"}
    for name, entry in manifest["functions"].items():
        fn = getattr(numpy_kernels, name)
        assert entry["inputs"] == list(inspect.signature(fn).parameters), name


# -------------------------------------------------------------------- reproduction, --check


@pytest.mark.slow  # ~25 s; make check-generated (in make test) does the same with PYTHONHASHSEED=12345
def test_python_m_derive_reproduces_generated_byte_identically(tmp_path):
    out = tmp_path / "generated"
    # a hash seed other than the Makefile's 0: the output must not depend on set ordering
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    proc = subprocess.run([sys.executable, "-m", "derive", "--out", str(out)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert len(generated_files(out)) == len(generated_files()) > 20
    assert _compare_dirs(out, GENERATED) == []


def _copy(dst: Path) -> Path:
    shutil.copytree(GENERATED, dst, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def test_compare_dirs_reports_modified_missing_and_extra_files(tmp_path):
    a, b = _copy(tmp_path / "a"), _copy(tmp_path / "b")
    assert _compare_dirs(a, b) == []
    with open(b / "numpy_kernels.py", "a", encoding="utf-8") as fh:
        fh.write("# edited by hand\n")
    casadi_file = sorted((b / "casadi").glob("*.casadi"))[0]
    data = bytearray(casadi_file.read_bytes())
    data[len(data) // 2] ^= 1  # one bit, same size
    casadi_file.write_bytes(bytes(data))
    (b / "ERRATA.md").unlink()
    (b / "stray.txt").write_text("x")
    # in b, ERRATA.md is missing, stray.txt was not generated, two files differ
    assert _compare_dirs(a, b) == ["ERRATA.md (missing)", "stray.txt (not generated)",
                                   f"casadi/{casadi_file.name}", "numpy_kernels.py"]


# ----------------------------------------------------------------------- free-symbol guard


def _spec(outputs, steps=()):
    return Spec("crosschain_probe", [Arg("x", (x1, x2), "state"), Arg("alpha", (alpha,), "a", vector=False)],
                outputs, (len(outputs),), "probe", "out", steps=list(steps))


def test_free_symbol_guard_raises_for_an_undeclared_symbol():
    _spec([x1 * alpha + x2]).check_free_symbols()  # declared: no error
    with pytest.raises(ValueError, match=r"crosschain_probe: output 1 has undeclared symbols x3"):
        _spec([x1, x3 + x1]).check_free_symbols()
    tmp = sp.Symbol("tmp_")
    _spec([tmp + 1], steps=[(tmp, x1 * x2)]).check_free_symbols()  # earlier step: allowed
    with pytest.raises(ValueError, match=r"step tmp_ has undeclared symbols d, r"):
        _spec([tmp], steps=[(tmp, r * d + x1)]).check_free_symbols()
    # both emitters refuse such a spec instead of printing an unbound name
    for emit in (numpy_source, casadi_function):
        with pytest.raises(ValueError, match="undeclared symbols x3"):
            emit(_spec([x3]))


# ----------------------------------------------------------------------- the catalogue (derive/specs.py)


def test_catalogue_appends_a_source_and_rejects_duplicate_names(monkeypatch):
    """A branch adds generated functions with one line: its source's specs come last, in its order."""
    from derive import specs

    base = [s.name for s in specs.build_specs(derivation()["fig"], derivation()["inv"], derivation()["dyn"])]
    from crosschain._generated import numpy_kernels

    assert base == list(numpy_kernels.__all__)  # the catalogue's order is the emitted order
    extra = [_spec([x1 + x2]), Spec("crosschain_probe2", [Arg("x", (x1,), "state")], [2 * x1], (1,), "p", "o")]
    # the catalogue's first source stands in for the whole one (building it is ~15 s of SymPy a time)
    first = specs.CATALOGUE[:1]
    head = [s.name for s in first[0](derivation()["fig"], derivation()["inv"], derivation()["dyn"])]
    assert head == base[:len(head)]
    monkeypatch.setattr(specs, "CATALOGUE", [*first, lambda figs, invs, dyns: extra])
    got = [s.name for s in specs.build_specs(derivation()["fig"], derivation()["inv"], derivation()["dyn"])]
    assert got == [*head, "crosschain_probe", "crosschain_probe2"]
    monkeypatch.setattr(specs, "CATALOGUE", [*first, lambda figs, invs, dyns: extra,
                                             lambda figs, invs, dyns: extra[:1]])
    with pytest.raises(ValueError, match="two generated functions are named crosschain_probe"):
        specs.build_specs(derivation()["fig"], derivation()["inv"], derivation()["dyn"])


def test_emit_casadi_writes_the_c_without_changing_directory(tmp_path, monkeypatch):
    """No os.chdir (process-wide state): the C is generated straight into a temporary folder."""
    from derive.codegen import casadi_functions
    from derive.codegen.manifest import function_table

    def no_chdir(path):
        raise AssertionError(f"the CasADi emitter changed the working directory to {path}")

    monkeypatch.setattr(os, "chdir", no_chdir)
    written = casadi_functions.emit(tmp_path, [_spec([x1 * alpha + x2])])
    assert function_table([_spec([x1 * alpha + x2])]) == {
        "crosschain_probe": {"file": "crosschain_probe.casadi", "inputs": ["x", "alpha"], "input_sizes": [2, 1],
                             "out_shape": [1], "summary": "probe"}}
    c_src = (tmp_path / "c" / "crosschain.c").read_text()
    assert "crosschain_probe" in c_src and c_src.startswith("/*\n * Generated by derive/codegen/casadi_functions.py")
    assert (tmp_path / "casadi" / "crosschain_probe.casadi").is_file()
    assert sorted(p.relative_to(tmp_path).as_posix() for p in written) == [
        "c/crosschain.c", "c/crosschain.h", "casadi/crosschain_probe.casadi"]
