"""What a generated function is: its arguments, its program (steps, outputs) and its documentation.

The derivations build :class:`Spec` objects and every emitter prints them; this module imports
no printer, so a derivation depends on the spec alone, never on a backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import sympy as sp


@dataclass(frozen=True)
class Arg:
    """A function argument: a vector of symbols (shape (..., n)) or one scalar symbol."""

    name: str
    symbols: tuple[sp.Symbol, ...]
    doc: str
    vector: bool = True


@dataclass(frozen=True)
class LazySteps:
    """Steps that only ``flag > 1/2`` needs: every use of them sits in a branch that flag selects.

    The scalar Python and the digital C emitters run them in one guarded block (what makes a
    one-sample step cheap); the batch backends (NumPy, CasADi) evaluate every step anyway.
    """

    flag: sp.Symbol
    symbols: frozenset[sp.Symbol]


@dataclass
class Spec:
    """One generated function: name, arguments, outputs (flat list) and output shape."""

    name: str
    args: Sequence[Arg]
    outputs: Sequence[sp.Expr]
    out_shape: tuple[int, ...]
    summary: str
    out_doc: str
    singular: bool = False  # evaluates discarded branches that may divide by zero
    steps: Sequence[tuple[sp.Symbol, sp.Expr]] = field(default_factory=list)
    # NumPy only: the outputs are outputs [start:stop] of the earlier function `name` with the
    # same arguments, so the NumPy body calls it instead of repeating it (C and CasADi keep a
    # standalone body: a compiled u = K(x) must not compute the law's other outputs)
    numpy_slice_of: tuple[str, int, int] | None = None
    lazy: LazySteps | None = None

    def check_free_symbols(self) -> None:
        """PyDy-style guard: every free symbol must be a declared argument (or earlier step)."""
        allowed = {s for a in self.args for s in a.symbols}
        for sym, e in self.steps:
            extra = sp.sympify(e).free_symbols - allowed
            if extra:
                names = ", ".join(sorted(str(s) for s in extra))
                raise ValueError(f"{self.name}: step {sym} has undeclared symbols {names}")
            allowed.add(sym)
        for k, e in enumerate(self.outputs):
            extra = sp.sympify(e).free_symbols - allowed
            if extra:
                names = ", ".join(sorted(str(s) for s in extra))
                raise ValueError(f"{self.name}: output {k} has undeclared symbols {names}")


__all__ = ["Arg", "LazySteps", "Spec"]
