"""A mechanical (2, 3, 5) system as derive/ holds it: two fields from its own constraints, a chart.

Every built-in machine (one module each in derive/systems/) and every user's file becomes a
:class:`Model`: the state symbols, the two fields in the state coordinates, the parameters with
their defaults and meaning, the chart in which the runtime writes the Hall frame and the CasADi
fields, and the named singular set. derive/systems/emit.py writes a Model into a folder of
generated NumPy, CasADi and C functions that crosschain.systems loads.

Charts: "translation" (s = q - q_ref, angles wrapped at run time) for five real coordinates;
"attitude" for a quaternion block whose chart is the Gibbs vector of the relative rotation
(the model supplies its own chart maps and the chart fields, which do not depend on q_ref).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import sympy as sp

from derive.systems.laurent import TrigRing


@dataclass(frozen=True)
class Param:
    """A parameter: its symbol, default value and meaning (with units)."""

    symbol: sp.Symbol
    default: float
    meaning: str


@dataclass
class Model:
    """One system: q_dot = g1(q) u1 + g2(q) u2 and what the runtime needs around it."""

    name: str
    state: tuple[sp.Symbol, ...]
    inputs: tuple[str, str]
    params: tuple[Param, ...]
    g1: sp.Matrix
    g2: sp.Matrix
    reference: str
    singular_set: str
    singular_function: sp.Expr  # zero exactly on the singular set (a nonzero constant: none)
    angles: tuple[int, ...] = ()
    chart: str = "translation"
    # the attitude chart: s(q, q_ref), q(s, q_ref), the chart fields in s
    chart_symbols: tuple[sp.Symbol, ...] = ()
    ref_symbols: tuple[sp.Symbol, ...] = ()
    to_chart: sp.Matrix | None = None
    from_chart: sp.Matrix | None = None
    chart_g: tuple[sp.Matrix, sp.Matrix] | None = None
    flow: sp.Matrix | None = None  # the exact state after holding u = (u1, u2) for h, where a closed form exists
    notes: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.state)
        if self.g1.shape != (n, 1) or self.g2.shape != (n, 1):
            raise ValueError(f"{self.name}: the fields must be columns of length {n}")
        if not self.chart_symbols:
            self.chart_symbols = tuple(sp.symbols("s_1:6", real=True))
        if not self.ref_symbols:
            self.ref_symbols = tuple(sp.Symbol(f"ref_{s}", real=True) for s in self.state)
        if self.chart == "translation":
            if n != 5:
                raise ValueError(f"{self.name}: a translation chart needs 5 coordinates, got {n}")
            s, r = sp.Matrix(self.chart_symbols), sp.Matrix(self.ref_symbols)
            self.to_chart = sp.Matrix(self.state) - r
            self.from_chart = r + s
            sub = dict(zip(self.state, r + s, strict=True))
            self.chart_g = (self.g1.subs(sub, simultaneous=True), self.g2.subs(sub, simultaneous=True))

    @property
    def param_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.params)

    @property
    def defaults(self) -> dict[sp.Symbol, float]:
        return {p.symbol: p.default for p in self.params}

    def hall_fields(self) -> tuple[tuple[sp.Matrix, ...], Sequence[sp.Symbol]]:
        """The fields whose Hall frame the runtime reports, and their coordinates: the state fields
        (translation chart) or the chart fields (attitude chart, evaluated at s = 0)."""
        if self.chart == "translation":
            return (self.g1, self.g2), self.state
        return self.chart_g, self.chart_symbols


U = sp.symbols("u1 u2", real=True)  # the inputs in every generated function
HOLD = sp.Symbol("hold", real=True)  # the hold time of a constant input


def triangular_flow(g1: sp.Matrix, g2: sp.Matrix, x: Sequence[sp.Symbol]) -> sp.Matrix | None:
    """The exact flow of g1 u1 + g2 u2 under a held u when the system is triangular (each coordinate's
    rate depends only on coordinates solved before it): iterated integrals in the hold time h.
    None when no such order exists."""
    t = sp.Symbol("t_hold", real=True)
    rhs = g1 * U[0] + g2 * U[1]
    known: dict[sp.Symbol, sp.Expr] = {}
    while len(known) < len(x):
        progress = False
        for k, c in enumerate(x):
            if c in known or rhs[k].free_symbols & (set(x) - set(known)):
                continue
            rate = rhs[k].subs({s: v.subs(HOLD, t) for s, v in known.items()}, simultaneous=True)
            known[c] = sp.expand(c + sp.integrate(sp.expand(rate), (t, 0, HOLD)))
            progress = True
        if not progress:
            return None
    return sp.Matrix([known[c] for c in x])


def bracket(f: sp.Matrix, g: sp.Matrix, x: Sequence[sp.Symbol]) -> sp.Matrix:
    """[f, g] = Dg f - Df g, unsimplified (the emitters' CSE shares the repeated parts)."""
    return g.jacobian(list(x)) * f - f.jacobian(list(x)) * g


def hall_frame(f1: sp.Matrix, f2: sp.Matrix, x: Sequence[sp.Symbol]) -> sp.Matrix:
    """The five Hall fields g1, g2, [g1,g2], [g1,[g1,g2]], [g2,[g1,g2]] as the columns of a 5 x 5."""
    f12 = bracket(f1, f2, x)
    return sp.Matrix.hstack(f1, f2, f12, bracket(f1, f12, x), bracket(f2, f12, x))


def canonical(expr, x: Sequence[sp.Symbol], angles: Sequence[sp.Symbol]) -> sp.Expr:
    """A polynomial in the sines and cosines of ``angles`` (and anything else) in its normal form: a sum
    of cos and sin of integer combinations of the angles (derive/systems/laurent.py), exact and fast."""
    if not angles:
        return sp.expand(expr)
    others = sorted(sp.sympify(expr).free_symbols - set(angles), key=str)
    return TrigRing(list(x), angles, [o for o in others if o not in set(x)]).to_expr(
        TrigRing(list(x), angles, [o for o in others if o not in set(x)]).from_expr(expr))


def solve_linear(A: sp.Matrix, B: sp.Matrix, x: Sequence[sp.Symbol], angles: Sequence[sp.Symbol]
                 ) -> tuple[sp.Matrix, sp.Expr]:
    """(adj(A) B, det A) with every entry in its normal form: A^-1 B = adj(A) B / det A (Cramer)."""
    free = sorted(set().union(*(e.free_symbols for e in (*A, *B))) - set(x), key=str)
    tr = TrigRing(list(x), angles, free) if angles else None

    def norm(e):
        return tr.to_expr(tr.from_expr(e)) if tr else sp.expand(e)

    det = norm(A.det(method="berkowitz"))
    adj = (A.adjugate(method="berkowitz") * B).applyfunc(norm)
    return adj, det


def kernel_fields(W: sp.Matrix, x: Sequence[sp.Symbol], free: Sequence[int],
                  angles: Sequence[sp.Symbol] = ()) -> tuple[sp.Matrix, sp.Matrix, sp.Expr]:
    """The fields of the Pfaffian W(q) q_dot = 0 with the velocities ``free`` as inputs (Cramer's rule).

    Returns (g1, g2, det): q_dot = g1 u1 + g2 u2 with u the free velocities, and det the minor of
    the solved-for columns (the fields' denominator: zero where this choice of inputs fails).
    """
    n = len(x)
    solved = [k for k in range(n) if k not in free]
    sol, det = solve_linear(W[:, solved], -W[:, list(free)], x, angles)
    cols = []
    for i in range(len(free)):
        g = [sp.Integer(0)] * n
        for j, k in enumerate(solved):
            g[k] = sp.cancel(sol[j, i] / det) if not angles else sol[j, i] / det
        g[free[i]] = sp.Integer(1)
        cols.append(sp.Matrix(g))
    return cols[0], cols[1], det


def no_slip_rows(point: sp.Matrix, heading: sp.Expr, x: Sequence[sp.Symbol]) -> list[sp.Expr]:
    """The row of W for a wheel at ``point`` rolling along ``heading``: no velocity across it."""
    normal = sp.Matrix([-sp.sin(heading), sp.cos(heading)])
    return [sp.expand((normal.T * point.diff(s))[0]) for s in x]


def unit(angle: sp.Expr) -> sp.Matrix:
    """(cos a, sin a)."""
    return sp.Matrix([sp.cos(angle), sp.sin(angle)])


__all__ = ["HOLD", "Model", "Param", "U", "bracket", "canonical",
           "hall_frame", "kernel_fields", "no_slip_rows", "solve_linear", "triangular_flow", "unit"]
