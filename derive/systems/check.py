"""Every derived machine against its published form: the rows of generated/systems/SYSTEMS.md and check.json.

A row compares one quantity as derived (derive/systems/<machine>.py, from the machine's own
constraints) with the quoted form (derive/systems/quoted.py): "holds" when they are equal, exactly
(normal forms of trigonometric polynomials, derive/systems/laurent.py) or, for the determinants of
the snake and the trailer, in exact rational arithmetic at seeded random points of the Weierstrass
parametrisation (a nonzero rational function vanishes at such a point with probability 0: each
point is an exact test); "differs" records the difference. Growth vectors are counted at seeded
random points in floating point (ranks by SVD, relative tolerance 1e-9) and, on the singular sets,
at exact points with 40-digit arithmetic.
"""

from __future__ import annotations

import random
from dataclasses import asdict, dataclass

import mpmath
import numpy as np
import sympy as sp
from sympy.polys.domains import QQ_I

from derive import lie
from derive.systems.laurent import FieldAlgebra, TrigRing
from derive.systems.model import Model, canonical, hall_frame

SEED = 20260118
POINTS = 12  # exact determinant points per system
GROWTH_POINTS = 200  # floating-point growth checks per parameter set
RANK_TOL = 1e-9


@dataclass
class Row:
    system: str
    item: str
    source: str
    quoted: str
    derived: str
    status: str  # "holds" or "differs"
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def same(a, b, x, angles) -> bool:
    """a == b as functions: the normal form of numer(a) denom(b) - numer(b) denom(a) is zero."""
    na, da = sp.fraction(sp.together(sp.sympify(a)))
    nb, db = sp.fraction(sp.together(sp.sympify(b)))
    return canonical(sp.expand(na * db - nb * da), x, angles) == 0


def fields_row(m: Model, key: str, q: dict) -> Row:
    g = getattr(m, key)
    ok = all(same(g[k], q[key][k], m.state, [m.state[i] for i in m.angles]) for k in range(len(m.state)))
    return Row(m.name, f"field {key}", q["source"], _flat(q[key]), _flat(g), "holds" if ok else "differs",
               "derived from the constraints; equal as functions (normal forms)" if ok else "")


def _flat(M) -> str:
    return "(" + ", ".join(str(e) for e in M) + ")"


def _rational_point(rng: random.Random, angles, plain, params) -> tuple[dict, dict]:
    """(trig substitution sin/cos -> rationals, values of z, y, plain and params) at a random exact point."""
    trig, vals = {}, {}
    for a in angles:
        t = sp.Rational(rng.randint(-97, 97), rng.randint(1, 61))
        c, s = (1 - t**2) / (1 + t**2), 2 * t / (1 + t**2)
        trig[a] = (c, s)
        vals[a] = (c + sp.I * s, c - sp.I * s)
    for v in (*plain, *params):
        vals[v] = sp.Rational(rng.randint(1, 200), rng.randint(1, 100))
    return trig, vals


def _eval_trig(expr, trig, vals):
    e = sp.expand_trig(sp.sympify(expr))
    rep = {}
    for a, (c, s) in trig.items():
        rep[sp.cos(a)], rep[sp.sin(a)], rep[sp.tan(a)] = c, s, s / c
    e = e.xreplace(rep)
    return sp.nsimplify(e.xreplace({k: v for k, v in vals.items() if not isinstance(v, tuple)}))


def det_at_points(m: Model, den: sp.Expr, quoted_det: sp.Expr, n: int = POINTS) -> tuple[bool, list[str]]:
    """det of the Hall frame against quoted_det at n exact random points; the fields are numerators / den."""
    angles = [m.state[i] for i in m.angles]
    plain = [c for c in m.state if c not in angles]
    tr = TrigRing(m.state, angles, m.param_symbols)
    D = tr.from_expr(den)
    alg = FieldAlgebra(tr, D)
    power = 0 if den == 1 else 1
    f1 = alg.field([canonical(sp.cancel(e * den), m.state, angles) for e in m.g1], power)
    f2 = alg.field([canonical(sp.cancel(e * den), m.state, angles) for e in m.g2], power)
    f12 = alg.bracket(f1, f2)
    cols = [f1, f2, f12, alg.bracket(f1, f12), alg.bracket(f2, f12)]
    rng = random.Random(SEED)
    shown, ok = [], True
    for _ in range(n):
        trig, vals = _rational_point(rng, angles, plain, m.param_symbols)
        point = []
        for a in tr.angles:
            point.append(QQ_I.from_sympy(vals[a][0]))
        for a in tr.angles:
            point.append(QQ_I.from_sympy(vals[a][1]))
        point += [QQ_I.from_sympy(vals[v]) for v in tr.plain]
        H = sp.Matrix([[QQ_I.to_sympy(cols[j][0][i](*point)) for j in range(5)] for i in range(5)])
        Dv = QQ_I.to_sympy(D(*point))
        det = sp.nsimplify(sp.expand(H.det(method="bareiss") / Dv**sum(c[1] for c in cols)))
        want = _eval_trig(quoted_det, trig, vals)
        ok &= sp.simplify(det - want) == 0
        if len(shown) < 2:
            shown.append(f"{det} (quoted {want})")
    return ok, shown


def growth_counts(m: Model, params: dict, sampler, n: int = GROWTH_POINTS) -> dict[tuple, int]:
    """Growth vectors (ranks of D1, D2, D3) at n sampled points (floating point)."""
    H = hall_frame(m.g1, m.g2, m.state).subs(params)
    f = sp.lambdify(m.state, H, "numpy")
    rng = np.random.default_rng(SEED)
    counts: dict[tuple, int] = {}
    for _ in range(n):
        M = np.array(f(*sampler(rng)), dtype=float)
        key = tuple(_rank(M[:, :k]) for k in (2, 3, 5))
        counts[key] = counts.get(key, 0) + 1
    return counts


def _rank(M, tol=RANK_TOL) -> int:
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > tol * max(s[0], 1e-300)))


def growth_exact(fields, x, point: dict, depth: int = 4) -> tuple[int, ...]:
    """Growth vector at a point with 40-digit arithmetic: ranks of the brackets up to each length."""
    table = lie.bracket_table(list(fields), list(x), depth)
    with mpmath.workdps(40):
        ranks = []
        for k in range(1, depth + 1):
            cols = [vec for w, _, vec in table if lie.bracket_word_length(w) <= k]
            M = mpmath.matrix([[sp.N(e.subs(point), 40) for e in col] for col in cols]).T
            s = mpmath.svd_r(M, compute_uv=False)
            ranks.append(int(sum(1 for v in s if v > mpmath.mpf(10) ** -25 * max(s))))
            if ranks[-1] == len(x):
                break
    return tuple(ranks)


__all__ = ["Row", "det_at_points", "growth_counts", "growth_exact", "same"]
