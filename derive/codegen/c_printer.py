"""The one C printer of derive/ (the branching feedback's C and the digital step's C) and the C
helpers it calls, emitted once as generated/c/crosschain_helpers.h from templates/crosschain_helpers.h.

generated/c/crosschain.c is CasADi's own C (derive/codegen/casadi_functions.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar

import sympy as sp
from sympy.printing.c import C99CodePrinter

from derive.codegen.printing import (
    Folds,
    emitter_path,
    header,
    pieces,
    power_as_product,
    template,
    three_halves,
    write_text,
)
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)
HELPERS = "crosschain_helpers.h"  # in generated/c, #included by the C files that call the helpers
CBRT = "crosschain_cbrt"  # the cube root of the helpers


class cos_acos3(sp.Function):  # printed as the C helper crosschain_cos_acos3
    """cos(acos(a) / 3): the root of 4 c^3 - 3 c = a in [1/2, 1] (the trigonometric root of Lemma 1's cubic)."""

    nargs = 1


class CPrinter(Folds, C99CodePrinter):
    """C99 printer: small integer powers as products (the power rule of derive.codegen.printing),
    b^(3/2) as b sqrt(b), cube roots by the helpers' cbrt, a Piecewise as nested ?: on one line."""

    # inline, with C99 fmin / fmax semantics (crosschain_helpers.h)
    FOLDS: ClassVar[dict[str, str]] = {"Min": "crosschain_fmin", "Max": "crosschain_fmax"}

    def _print_Pow(self, expr):
        b, n = expr.base, expr.exp
        base = self.parenthesize(b, 100) if not b.is_Symbol else self._print(b)

        def bind(_):
            return base, base

        product = power_as_product(expr, bind, lowest=2, one="1.0")
        if product is not None:
            return product
        if n == -sp.S.Half:
            return f"(1.0/sqrt({self._print(b)}))"
        frac = three_halves(expr, bind, "sqrt", "1.0")
        if frac is not None:
            return frac
        if n in (sp.Rational(1, 3), sp.Rational(2, 3)):
            fn = "cbrt" if b.is_number else CBRT  # gcc folds the library's cbrt of a constant
            root = f"{fn}({self._print(b)})"
            return root if n == sp.Rational(1, 3) else f"({root}*{root})"
        return super()._print_Pow(expr)

    def _print_cos_acos3(self, expr):
        return f"crosschain_cos_acos3({self._print(expr.args[0])})"

    def _print_And(self, expr):
        return "(" + super()._print_And(expr) + ")"

    def _print_Or(self, expr):
        return "(" + super()._print_Or(expr) + ")"

    def _print_Piecewise(self, expr):
        pairs = pieces(expr)
        out = self._print(pairs[-1][0])
        for val, cond in reversed(pairs[:-1]):
            out = f"(({self._print(cond)}) ? ({self._print(val)}) : ({out}))"
        return out


def helpers_source() -> str:
    """The text of crosschain_helpers.h (without the provenance header): cbrt, cos(acos(a)/3), fmin, fmax."""
    return template(HELPERS)


def emit(out: Path, specs: Sequence[Spec] = ()) -> list[Path]:
    """generated/c/crosschain_helpers.h, once for every C file that includes it (specs: unused)."""
    return [write_text(out / "c" / HELPERS, header(EMITTER, "/*") + helpers_source())]


__all__ = ["CBRT", "EMITTER", "HELPERS", "CPrinter", "cos_acos3", "emit", "helpers_source"]
