"""The scalar Python backend: the same Spec objects as plain-float Python on the ``math`` module, one
state per call (generated/scalar_kernels.py, generated/digital_scalar.py and their helpers,
generated/scalar_helpers.py, from templates/scalar_helpers.py).

The NumPy kernels (derive/codegen/numpy_batch.py) pay ~1 ms of array overhead for a single state; these
functions take floats and return a tuple of floats, for the loops users write (one state at
a time: the one-state path of ``SwitchedFeedback``, ``to_xi``, ``to_x``, ``xi_dot``, the
digital controller's step).

They compute what the NumPy kernels compute, operation for operation: the same CSE (same
temporaries, same order of operations), the same printed arithmetic, and NumPy's semantics
where plain Python floats differ:

- a Piecewise is a conditional expression, so a discarded branch is never evaluated (NumPy
  evaluates it and discards it in ``numpy.select``); the conditions are the same, in order;
- division by an expression that is not provably nonzero, ``sqrt`` and ``acos`` outside their
  domain, and fractional powers of a base not provably positive are guarded and return
  NumPy's IEEE values (+-inf, nan) instead of raising or going complex;
- ``Min``/``Max`` propagate nan and return the second argument on ties (``numpy.minimum``,
  ``numpy.maximum``); ``sign`` is ``numpy.sign`` (nan stays nan, sign(+-0) = 0).

Overflow to inf raises OverflowError (Python float semantics) where NumPy returns inf;
callers that must accept such states catch it and use the NumPy kernel.

The values are those of the NumPy kernels to the last bit for +, -, *, /, sqrt, sin, cos
and abs; NumPy's array loops evaluate pow, arccos and arctan2 with their own SIMD
routines, which can differ from the C library's by an ulp (tests/test_scalar_kernels.py).

A Spec with lazy steps (Spec.lazy, the digital controller's step) runs them in one guarded block
``if flag > 0.5: ... else: <those steps> = 0.0``: a sample that ends no phase skips the law.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar

import sympy as sp
from sympy.printing.precedence import PRECEDENCE, precedence
from sympy.printing.pycode import PythonCodePrinter

from derive.codegen.printing import (
    Folds,
    emitter_path,
    fold,
    header,
    lazy_blocks,
    pieces,
    power_as_product,
    python_all,
    python_constants,
    python_parameters,
    straight_line,
    template,
    three_halves,
    walrus,
    write_text,
)
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)
HELPERS = "scalar_helpers"  # generated/scalar_helpers.py, imported by every scalar module
_HELPER_CALL = re.compile(r"\b(_[a-z]+)\(")
_HELPER_NAMES = ("_cbrt", "_ceil", "_div", "_floor", "_fmax", "_fmin", "_pow", "_sign", "_sqrt")


# functions with a translation whose semantics match NumPy's (acos, asin, sqrt guarded below);
# anything else is refused rather than printed with Python semantics of its own
ALLOWED = (sp.sin, sp.cos, sp.tan, sp.atan, sp.atan2, sp.acos, sp.asin, sp.exp, sp.Abs, sp.sign, sp.Min, sp.Max,
           sp.Piecewise, sp.floor, sp.ceiling)


def _check_functions(spec: Spec) -> None:
    exprs = [sp.sympify(e) for _, e in spec.steps] + [sp.sympify(e) for e in spec.outputs]
    for e in exprs:
        for fn in e.atoms(sp.Function):
            if fn.func not in ALLOWED:
                raise ValueError(f"{spec.name}: no scalar translation for {fn.func}")


def _nonzero(e: sp.Expr) -> bool:
    return bool(e.is_positive or e.is_negative)


class ScalarPrinter(Folds, PythonCodePrinter):
    """Python printer on plain floats with the NumPy kernels' semantics (module docstring)."""

    FOLDS: ClassVar[dict[str, str]] = {"Min": "_fmin", "Max": "_fmax"}  # numpy.minimum, numpy.maximum (the helpers)

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False, "allow_unknown_functions": False,
                          "strict": True})
        self._n_tmp = 0

    def _tmp(self) -> str:
        self._n_tmp += 1
        return f"_t{self._n_tmp}"

    # numbers: floats, so that every output is a float whatever branch produced it
    def _print_Integer(self, expr):
        return f"{int(expr)}.0" if int(expr) >= 0 else f"({int(expr)}.0)"

    def _print_Zero(self, expr):
        return "0.0"

    def _print_One(self, expr):
        return "1.0"

    def _print_NegativeOne(self, expr):
        return "(-1.0)"

    def _print_Infinity(self, expr):
        return self._module_format("math.inf")

    def _print_NegativeInfinity(self, expr):
        return "(-" + self._module_format("math.inf") + ")"

    def _print_NaN(self, expr):
        return self._module_format("math.nan")

    def _print_BooleanTrue(self, expr):
        return "True"

    def _print_BooleanFalse(self, expr):
        return "False"

    # guarded arithmetic ------------------------------------------------------------------
    # (inline where the operands allow: a call of a Python helper costs ~60 ns, which in the digital
    # step's ~100 divisions and bounds of a sample is most of its time; the helpers keep the cases
    # that differ from plain floats)
    def _div(self, num: str, den_expr: sp.Expr, den: str) -> str:
        if _nonzero(den_expr):
            return f"{num}/{den}"
        t = self._tmp()  # a non-zero (or nan) denominator divides as NumPy does; 0 goes to _div
        return f"({num}/{t} if ({t} := {den}) else _div({num}, {t}))"

    def fold_call(self, expr) -> str:
        # numpy.minimum / maximum inline: nan if either is nan, the second argument on ties (as _fmin, _fmax)
        op = {"Min": "<", "Max": ">"}[type(expr).__name__]

        def pair(a: str, b: str) -> str:
            ta, tb = self._tmp(), self._tmp()
            return f"({ta} if (({ta} := {a}) {op} ({tb} := {b}) or {ta} != {ta}) else {tb})"

        return fold(pair, [self._print(a) for a in expr.args])

    def _print_Mul(self, expr):
        # sympy.printing.codeprinter.CodePrinter._print_Mul (what the NumPy printer uses), with
        # the division by a possibly-zero denominator routed through _div
        from sympy.core.mul import Mul, _keep_coeff
        from sympy.core.power import Pow

        prec = precedence(expr)
        c, e = expr.as_coeff_Mul()
        if c < 0:
            expr = _keep_coeff(-c, e)
            sign = "-"
        else:
            sign = ""
        a, b, pow_paren = [], [], []
        args = expr.as_ordered_factors() if self.order not in ("old", "none") else Mul.make_args(expr)
        for item in args:
            if item.is_commutative and item.is_Pow and item.exp.is_Rational and item.exp.is_negative:
                if item.exp != -1:
                    b.append(Pow(item.base, -item.exp, evaluate=False))
                else:
                    if len(item.args[0].args) != 1 and isinstance(item.base, Mul):
                        pow_paren.append(item)
                    b.append(Pow(item.base, -item.exp))
            else:
                a.append(item)
        a = a or [sp.S.One]
        if len(a) == 1 and sign == "-":
            a_str = [self.parenthesize(a[0], 0.5 * (PRECEDENCE["Pow"] + PRECEDENCE["Mul"]))]
        else:
            a_str = [self.parenthesize(x, prec) for x in a]
        b_str = [self.parenthesize(x, prec) for x in b]
        for item in pow_paren:
            if item.base in b:
                b_str[b.index(item.base)] = f"({b_str[b.index(item.base)]})"
        num = sign + "*".join(a_str)
        if not b:
            return num
        den_expr = Mul(*b, evaluate=False) if len(b) > 1 else b[0]
        den = b_str[0] if len(b) == 1 else "({})".format("*".join(b_str))
        return self._div(num, den_expr, den)

    def _print_sqrt_or_reciprocal(self, expr) -> str | None:
        """b**(1/2) (guarded below 0), b**(-1/2) and b**(-1) (guarded division), else None."""
        base, ex = expr.base, expr.exp
        if ex == sp.S.Half:
            arg = self._print(base)
            if base.is_nonnegative:
                return f"{self._module_format('math.sqrt')}({arg})"
            t = self._tmp()
            return (f"({self._module_format('math.sqrt')}({t}) if ({t} := {arg}) >= 0 "
                    f"else {self._module_format('math.nan')})")
        if ex == -sp.S.Half:
            return self._div("1.0", sp.sqrt(base), self._print(sp.sqrt(base)))
        if ex is sp.S.NegativeOne:
            return self._div("1.0", base, self.parenthesize(base, precedence(expr), strict=False))
        return None

    def _print_Pow(self, expr, rational=False):
        base, ex = expr.base, expr.exp
        PREC = precedence(expr)
        special = self._print_sqrt_or_reciprocal(expr)
        if special is not None:
            return special
        b_str = self.parenthesize(base, PREC, strict=False)
        if not ex.is_Integer:  # as the NumPy kernels: b*sqrt(b) (derive.codegen.printing)
            frac = three_halves(expr, walrus(self, symbols_inline=False), "_sqrt", "1")
            if frac is not None:
                return frac
        if ex.is_Integer and ex > 0:
            # the NumPy kernels' products, to the bit (numpy squares by x*x, not pow(x, 2)); a symbol
            # base parenthesised: a*x**2 is a*(x*x), not (a*x)*x
            product = power_as_product(expr, walrus(self))
            return product if product is not None else f"{b_str}**{int(ex)}"
        if ex.is_Integer:  # a negative integer power outside a product
            return self._div("1.0", base**-ex, self._print(base**-ex))
        e_str = self.parenthesize(ex, PREC, strict=False)
        if ex.is_Number and (base.is_positive or (ex > 0 and base.is_nonnegative)):
            return f"{b_str}**{e_str}"
        t = self._tmp()
        return f"({t}**{e_str} if ({t} := {self._print(base)}) > 0 else _pow({t}, {e_str}))"

    def _print_acos(self, expr):
        t = self._tmp()
        return (f"({self._module_format('math.acos')}({t}) if -1.0 <= ({t} := {self._print(expr.args[0])}) <= 1.0 "
                f"else {self._module_format('math.nan')})")

    def _print_asin(self, expr):
        t = self._tmp()
        return (f"({self._module_format('math.asin')}({t}) if -1.0 <= ({t} := {self._print(expr.args[0])}) <= 1.0 "
                f"else {self._module_format('math.nan')})")

    def _print_exp(self, expr):
        # numpy.exp: inf beyond the float range, where math.exp raises OverflowError
        t = self._tmp()
        return (f"({self._module_format('math.exp')}({t}) if ({t} := {self._print(expr.args[0])}) <= 709.0 "
                f"else {self._module_format('math.inf')})")

    def _print_ceiling(self, expr):
        return f"_ceil({self._print(expr.args[0])})"

    def _print_floor(self, expr):
        return f"_floor({self._print(expr.args[0])})"

    def _print_sign(self, expr):
        return f"_sign({self._print(expr.args[0])})"

    # control flow and logic --------------------------------------------------------------
    def _print_Piecewise(self, expr):
        pairs = pieces(expr)  # nan where no piece holds: numpy.select's default
        out = self._print(pairs[-1][0])
        for val, cond in reversed(pairs[:-1]):
            out = f"({self._print(val)} if {self._print(cond)} else {out})"
        return out

    def _print_Relational(self, expr):
        op = {"==": "==", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}[expr.rel_op]
        return f"({self._print(expr.lhs)} {op} {self._print(expr.rhs)})"

    def _print_And(self, expr):
        return "(" + " and ".join(self._print(a) for a in expr.args) + ")"

    def _print_Or(self, expr):
        return "(" + " or ".join(self._print(a) for a in expr.args) + ")"

    def _print_Not(self, expr):
        return f"(not {self._print(expr.args[0])})"


def _docstring(spec: Spec) -> list[str]:
    n_out = len(spec.outputs)
    doc = [f'    """{spec.summary}', "", "    One state, plain floats (the NumPy kernel of the same name on a batch).",
           "", *python_parameters(spec, lambda n: f"sequence of {n} floats, shape ({n},)", "float")]
    if spec.out_shape:
        shape = "(" + ", ".join(str(n) for n in spec.out_shape) + ("," if len(spec.out_shape) == 1 else "") + ")"
        ret = f"    tuple of {n_out} floats, shape {shape}" + (" flattened row by row" if len(spec.out_shape) > 1
                                                              else "")
    else:
        ret = "    float"
    return [*doc, "", "    Returns", "    -------", ret, f"        {spec.out_doc}", '    """']


def _read_after(prog, blocks) -> list[set]:
    """For each block, the symbols that the blocks after it, the output temporaries and the outputs read."""
    tail = set().union(*(sp.sympify(e).free_symbols for _, e in prog.temps),
                       *(sp.sympify(e).free_symbols for e in prog.outputs))
    out = []
    for block in reversed(blocks):
        out.append(set(tail))
        for step in block.steps:
            tail |= sp.sympify(step.value).free_symbols
            tail |= set().union(*(sp.sympify(e).free_symbols for _, e in step.temps))
    return out[::-1]


def _branch_temps(step) -> dict:
    """The temporaries of a Piecewise step that one branch alone reads (directly or through other
    temporaries) and no condition does: temp -> index of that branch in pieces(step.value)."""
    temps = [sym for sym, _ in step.temps]
    closure: dict = {}
    for sym, expr in step.temps:  # CSE order: a temporary reads only earlier ones
        direct = sp.sympify(expr).free_symbols & closure.keys()
        closure[sym] = direct.union(*(closure[d] for d in direct))

    def reads(expr) -> set:
        direct = sp.sympify(expr).free_symbols & closure.keys()
        return direct.union(*(closure[d] for d in direct))

    pairs = pieces(step.value)
    in_conditions = set().union(*(reads(cond) for _, cond in pairs))
    branch_reads = [reads(val) for val, _ in pairs]
    local = {}
    for sym in temps:
        users = [i for i, r in enumerate(branch_reads) if sym in r]
        if len(users) == 1 and sym not in in_conditions:
            local[sym] = users[0]
    return local


def _step_lines(step, printer: ScalarPrinter) -> list[str]:
    """One step as statements: its temporaries, then its value. A Piecewise whose branches read
    temporaries of their own is an if/elif chain with each branch's temporaries inside it, so a
    sample computes only the branch it takes (the same printed arithmetic, so the same values;
    the conditions in the same order as the conditional expression's)."""
    local = _branch_temps(step) if isinstance(step.value, sp.Piecewise) and step.temps else {}
    lines = [f"{sym} = {printer.doprint(expr)}" for sym, expr in step.temps if sym not in local]
    if not local:
        return [*lines, f"{step.symbol} = {printer.doprint(step.value)}"]
    pairs = pieces(step.value)
    for i, (val, cond) in enumerate(pairs):
        if i == len(pairs) - 1:  # pieces() ends with the default (True)
            lines.append("else:")
        else:
            lines.append(f"{'if' if i == 0 else 'elif'} {printer.doprint(cond)}:")
        lines += [f"    {sym} = {printer.doprint(expr)}" for sym, expr in step.temps if local.get(sym) == i]
        lines.append(f"    {step.symbol} = {printer.doprint(val)}")
    return lines


def _body(spec: Spec, printer: ScalarPrinter) -> list[str]:
    body = []
    for a in spec.args:
        if a.vector:
            body.append(", ".join(str(s) for s in a.symbols) + f" = {a.name}")
        elif a.symbols[0].name != a.name:
            body.append(f"{a.symbols[0]} = {a.name}")
    prog = straight_line(spec)
    blocks = lazy_blocks(prog, spec.lazy)
    later = _read_after(prog, blocks)
    for k, block in enumerate(blocks):
        lines = []
        for step in block.steps:
            lines += _step_lines(step, printer)
        if not block.lazy:
            body += lines
            continue
        body.append(f"if {spec.lazy.flag} > 0.5:")
        body += ["    " + line for line in lines]
        # only what the rest of the function reads needs a value where the block does not run
        unset = [str(step.symbol) for step in block.steps if step.symbol in later[k]]
        if unset:
            body += ["else:", "    " + " = ".join(unset) + " = 0.0"]
    body += [f"{sym} = {printer.doprint(expr)}" for sym, expr in prog.temps]
    outs_src = [printer.doprint(e) for e in prog.outputs]
    if spec.out_shape:
        body.append("return (" + ", ".join(outs_src) + ("," if len(outs_src) == 1 else "") + ")")
    else:
        body.append(f"return {outs_src[0]}")
    return body


def scalar_source(spec: Spec) -> tuple[str, list[str]]:
    """Source of one plain-float function (vector arguments as sequences, a tuple of floats out)
    and the names it imports from math."""
    spec.check_free_symbols()
    _check_functions(spec)
    argnames = ", ".join(a.name for a in spec.args)
    lines = [f"def {spec.name}({argnames}):", *_docstring(spec)]
    if spec.numpy_slice_of is not None:
        name, start, stop = spec.numpy_slice_of
        lines.append(f"    return {name}({argnames})[{start}:{stop}]")
        return "\n".join(lines) + "\n", []
    printer = ScalarPrinter()
    lines += ["    " + b for b in _body(spec, printer)]
    imports = sorted({name for mod, names_ in printer.module_imports.items() if mod == "math" for name in names_})
    if any(mod != "math" for mod in printer.module_imports):
        raise ValueError(f"{spec.name}: needs modules other than math: {sorted(printer.module_imports)}")
    return "\n".join(lines) + "\n", imports


def _sources(specs: Sequence[Spec]) -> tuple[list[str], list[str]]:
    """(import lines, function sources) of specs printed as plain-float Python."""
    sources, imports = [], set()
    for s in specs:
        src, imp = scalar_source(s)
        sources.append(src)
        imports.update(imp)
    used = sorted({name for src in sources for name in _HELPER_CALL.findall(src)} & set(_HELPER_NAMES))
    lines = [*([f"from math import {', '.join(sorted(imports))}"] if imports else []),
             *([f"from .{HELPERS} import {', '.join(used)}"] if used else [])]
    return lines, sources


def emit(out: Path, specs: Sequence[Spec], *, module: str = "scalar_kernels", doc: str = "",
         constants: dict | None = None, printed_in: str | None = None, own: Sequence[Spec] = ()) -> list[Path]:
    """generated/<module>.py: every function of specs as plain-float Python, and generated/scalar_helpers.py.

    doc: the module's docstring; constants: name -> (value, comment), module-level tuples;
    printed_in: another module this emitter wrote with these functions in it, which this module
    imports them from (one printed copy of each function); own: functions printed in this module
    besides them.
    """
    if printed_in is not None:
        names = ", ".join(s.name for s in specs)
        imports, sources = _sources(own)
        parts = [header(EMITTER), f'"""{doc}"""', "", *imports, f"from .{printed_in} import {names}", "",
                 python_all([*specs, *own]), "", *python_constants(constants or {})]
        for src in sources:
            parts += ["", src]
        return [write_text(out / f"{module}.py", "\n".join(parts))]
    imports, sources = _sources(specs)
    parts = [header(EMITTER), f'"""{doc}"""', "", *imports, "", python_all(specs), "",
             *python_constants(constants or {})]
    for src in sources:
        parts += ["", src]
    helpers = write_text(out / f"{HELPERS}.py", header(EMITTER) + "\n" + template(f"{HELPERS}.py"))
    return [write_text(out / f"{module}.py", "\n".join(parts)), helpers]


__all__ = ["ALLOWED", "EMITTER", "ScalarPrinter", "emit", "scalar_source"]
