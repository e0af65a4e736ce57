"""Derived against printed: one row per checkable equation (generated/paper_check.json)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import sympy as sp
from sympy.simplify.fu import TR8


@dataclass(frozen=True)
class Row:
    """One line of the paper check."""

    eq: str
    status: str  # "holds" or "erratum"
    printed: str
    derived: str
    note: str

    def as_dict(self) -> dict:
        return asdict(self)


def pretty(expr) -> str:
    """Deterministic one-line text of an expression, in multiple angles where shorter."""
    if isinstance(expr, str):
        return expr
    if isinstance(expr, (tuple, list)):
        return "(" + ", ".join(pretty(e) for e in expr) + ")"
    if isinstance(expr, sp.MatrixBase):
        return "(" + ", ".join(pretty(e) for e in expr) + ")"
    e = sp.sympify(expr)
    if e.has(sp.sin, sp.cos):
        alt = sp.expand(TR8(sp.expand(e)))
        if sp.count_ops(alt) < sp.count_ops(e):
            e = sp.factor_terms(alt)
    return sp.sstr(e, order="lex")


def is_zero(expr) -> bool:
    """True when expr simplifies to zero (trigonometric polynomials in phi included)."""
    e = sp.expand(sp.expand_trig(sp.expand(sp.sympify(expr))))
    if e == 0:
        return True
    return sp.simplify(e) == 0


def equal(a, b) -> bool:
    """Component-wise symbolic equality of scalars, tuples or matrices."""
    if isinstance(a, (tuple, list, sp.MatrixBase)):
        a_, b_ = list(a), list(b)
        return len(a_) == len(b_) and all(equal(x, y) for x, y in zip(a_, b_, strict=True))
    return is_zero(sp.sympify(a) - sp.sympify(b))


def compare(eq: str, printed, derived, holds_note: str, erratum_note: str) -> Row:
    """A row whose status is decided by symbolic comparison of printed and derived."""
    ok = equal(printed, derived)
    return Row(eq, "holds" if ok else "erratum", pretty(printed), pretty(derived),
               holds_note if ok else erratum_note)


def statement(eq: str, holds: bool, printed: str, derived: str, note: str) -> Row:
    """A row for a statement whose truth the derivation established directly."""
    return Row(eq, "holds" if holds else "erratum", printed, derived, note)
