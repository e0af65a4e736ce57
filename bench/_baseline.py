"""The benchmark baseline: ``sympy.lambdify`` of the law's unsimplified, un-CSE'd expressions.

derive/law.py writes the law as a program: assignments (steps) followed by outputs. The
generated code evaluates the steps in order with common subexpressions eliminated
(derive/codegen/). The baseline is what one gets without that work: each output is
the *substituted* expression -- every step inlined where it is used -- lambdified by
SymPy with ``cse=False``.

Inlining everything is impossible: the loop size r (two Newton steps on the cubic of
Lemma 1) is used ~10^5 times in the fully substituted feedback, whose expression tree
has ~2e9 nodes. The baseline therefore keeps the figure-8 coordinates of Lemma 1 as the
only intermediate values -- the way one would write it by hand: r(x), then phi, d, z1,
z2 (each a lambdified, fully substituted function of x and the coordinates before it),
then u(x, xi) (fully substituted). Every other step is inlined, textually, by the
printer: ``sympy.Expr.xreplace`` cannot rebuild the law's Piecewise conditions (SymPy's
``piecewise_fold`` rejects relational operators inside them), so the printer expands each
inlined symbol into its printed expression -- the code lambdify would print for the
substituted expression.
"""

from __future__ import annotations

import functools
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # derive/ is run from the repository, not installed
    sys.path.insert(0, str(ROOT))

KEPT = ("r_", "phi_", "d_", "z1_", "z2_")  # the coordinates of Lemma 1, (13)-(17) and (44)


class Baseline:
    """u = K(x) by lambdified, unsimplified expressions (see the module docstring).

    Parameters
    ----------
    gamma : {"0", "pi"}
        Final reference of phi (43).

    Attributes
    ----------
    build_s : float
        Time to derive the law with SymPy (not part of any evaluation timing).
    lambdify_s : float
        Time to print and lambdify the expressions.
    code_chars : int
        Size of the printed code of all lambdified functions.
    """

    def __init__(self, gamma: str = "pi") -> None:
        import sympy as sp
        from sympy.printing.numpy import NumPyPrinter

        from derive.dynamics import mu_dynamics
        from derive.law import d2_point, direction, eps_phi, eps_r, eps_z, law_program, theta
        from derive.model import X, alpha
        from derive.transform import figure8, inverse

        t0 = time.perf_counter()
        fig = figure8(gamma)
        steps, outs = law_program(fig, inverse(fig), mu_dynamics(fig))
        self.build_s = time.perf_counter() - t0

        inline: dict = {}

        class Inline(NumPyPrinter):
            def _print_Symbol(self, expr):
                code = inline.get(expr)
                return f"({code})" if code is not None else super()._print_Symbol(expr)

        t0 = time.perf_counter()
        printer = Inline({"fully_qualified_modules": True, "allow_unknown_functions": False})
        modules = [{"numpy": np, "functools": functools}, "numpy"]
        args = [list(X), alpha, theta, eps_phi, eps_r, eps_z, direction, d2_point]
        kept: list = []
        self._stages = []
        self.code_chars = 0
        for sym, expr in steps:
            expr = sp.sympify(expr)
            if str(sym) in KEPT:
                self._stages.append(sp.lambdify(args + kept, expr, modules=modules, printer=printer, cse=False))
                kept.append(sym)
            else:
                inline[sym] = printer.doprint(expr)
        out = [sp.sympify(e) for e in outs[4:6]]  # (u1, u2), see derive.law.LAW_OUTPUTS
        self.code_chars = sum(len(printer.doprint(e)) for e in out)
        self._u = sp.lambdify(args + kept, out, modules=modules, printer=printer, cse=False)
        self.n_kept = len(kept)
        self.lambdify_s = time.perf_counter() - t0

    def __call__(self, x, alpha: float, theta: float, eps, plan=(0, 0)) -> np.ndarray:
        """u for one state (5,) -> (2,) or a batch (n, 5) -> (n, 2); plan = (direction, d2_point)."""
        xs = np.asarray(x, dtype=float)
        xt = xs.T  # lambdify unpacks x1..x5 from the leading axis
        # the plan inputs enter logical_and.reduce beside batch arrays, which needs equal shapes
        par = (alpha, theta, *eps, *(np.full(xt.shape[1:], float(p)) for p in plan))
        vals: list = []
        with np.errstate(all="ignore"):  # discarded Piecewise branches divide by zero, as generated code
            for stage in self._stages:
                vals.append(stage(xt, *par, *vals))
            u = self._u(xt, *par, *vals)
        return np.stack([np.broadcast_to(np.asarray(c, dtype=float), xs.shape[:-1]) for c in u], axis=-1)


__all__ = ["KEPT", "Baseline"]

if __name__ == "__main__":  # a quick self-check against the generated law
    import crosschain

    b = Baseline("pi")
    K = crosschain.SwitchedFeedback(alpha=1.0, gamma=math.pi, theta=0.3)
    X = np.random.default_rng(0).uniform(-2, 2, (1000, 5))
    print("build", b.build_s, "lambdify", b.lambdify_s, "chars", b.code_chars,
          "max |diff|", float(np.max(np.abs(b(X, 1.0, 0.3, K.eps) - K(X)))))
