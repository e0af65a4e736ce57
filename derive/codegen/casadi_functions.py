"""The CasADi backend: every Spec as a casadi.Function of SX (generated/casadi/<name>.casadi) and
CasADi's C of all of them (generated/c/crosschain.{c,h}).

The translation SymPy -> SX follows the power rule of derive.codegen.printing: b**(+-3/2) as
b sqrt(b), cube roots as pow(., 1/3) in the SX and cbrt in the printed C (CasADi has no cube
root op, :func:`_cbrt_in_c`).
"""

from __future__ import annotations

import operator
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path

import casadi as ca
import sympy as sp

from derive.codegen.printing import FRACTIONAL_POWERS, emitter_path, fold, header, pieces, straight_line, write_text
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)
C_FILE = "crosschain"  # generated/c/crosschain.c and .h


def casadi_file(name: str) -> str:
    """Where the Function ``name`` is saved, relative to generated/."""
    return f"casadi/{name}.casadi"


_UNARY = {sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.acos: ca.acos, sp.asin: ca.asin, sp.atan: ca.atan,
          sp.Abs: ca.fabs, sp.sign: ca.sign, sp.exp: ca.exp, sp.log: ca.log, sp.floor: ca.floor,
          sp.ceiling: ca.ceil, sp.Not: ca.logic_not}
_BINARY = {sp.atan2: ca.atan2, sp.StrictLessThan: operator.lt, sp.LessThan: operator.le,
           sp.StrictGreaterThan: operator.gt, sp.GreaterThan: operator.ge, sp.Equality: operator.eq,
           sp.Unequality: operator.ne}
_FOLDS = ((sp.Add, operator.add), (sp.Mul, operator.mul), (sp.Min, ca.fmin), (sp.Max, ca.fmax),
          (sp.And, ca.logic_and), (sp.Or, ca.logic_or))


def _sx_atom(expr):
    """The SX of a number or a boolean constant, None for anything else; an undeclared symbol is an error."""
    if isinstance(expr, sp.Symbol):
        raise ValueError(f"undeclared symbol {expr}")
    if expr is sp.true or expr == sp.true:
        return ca.SX(1)
    if expr is sp.false:
        return ca.SX(0)
    if expr.is_Number or isinstance(expr, sp.NumberSymbol):
        return ca.SX(float(expr))
    return None


def _sx_pow(base, ex: sp.Expr, ex_sx):
    """base ** ex for a translated base; ex the SymPy exponent, ex_sx its SX."""
    if ex == sp.Rational(1, 2):
        return ca.sqrt(base)
    if ex == -sp.Rational(1, 2):
        return 1 / ca.sqrt(base)
    if ex.is_Integer:
        n = int(ex)
        if n == -1:
            return 1 / base
        return base ** n if n > 0 else 1 / base ** (-n)
    if ex.is_Rational and abs(ex) in FRACTIONAL_POWERS:
        if abs(ex) == sp.Rational(3, 2):
            pos = base * ca.sqrt(base)
        else:
            c = base ** (1.0 / 3.0)  # cbrt in the C source (_cbrt_in_c)
            pos = c if abs(ex) == sp.Rational(1, 3) else c * c
        return pos if ex > 0 else 1 / pos
    return base ** ex_sx


def _sx_piecewise(expr: sp.Piecewise, env: dict):
    """Nested if_else from the last piece up; nan where no piece holds (NumPy's select)."""
    pairs = pieces(expr)
    out = _to_sx(pairs[-1][0], env)
    for val, cond in reversed(pairs[:-1]):
        out = ca.if_else(_to_sx(cond, env), _to_sx(val, env), out)
    return out


def _to_sx(expr: sp.Expr, env: dict):
    """Translate a SymPy expression into CasADi SX, given symbol -> SX in env."""
    if expr in env:
        return env[expr]
    atom = _sx_atom(expr)
    if atom is not None:
        return atom
    if isinstance(expr, sp.Piecewise):
        return _sx_piecewise(expr, env)
    a = [_to_sx(x, env) for x in expr.args]
    if isinstance(expr, sp.Pow):
        return _sx_pow(a[0], expr.args[1], a[1])
    for cls, op in _FOLDS:
        if isinstance(expr, cls):
            return fold(op, a)
    if expr.func in _UNARY:
        return _UNARY[expr.func](a[0])
    if expr.func in _BINARY:
        return _BINARY[expr.func](a[0], a[1])
    raise ValueError(f"no CasADi translation for {expr.func}")


def casadi_function(spec: Spec) -> ca.Function:
    """casadi.Function of SX built from the CSE'd SymPy expressions of spec."""
    spec.check_free_symbols()
    env: dict = {}
    inputs = []
    for a in spec.args:
        sx = ca.SX.sym(a.name, len(a.symbols)) if a.vector else ca.SX.sym(a.name)
        inputs.append(sx)
        for k, s in enumerate(a.symbols):
            env[s] = sx[k]
    prog = straight_line(spec)
    for step in prog.steps:
        for sym, e in step.temps:
            env[sym] = _to_sx(e, env)
        env[step.symbol] = _to_sx(step.value, env)
    for sym, e in prog.temps:
        env[sym] = _to_sx(e, env)
    # structurally equal subexpressions once (the same cos(theta) of several steps, ...)
    out = ca.cse(ca.vertcat(*[_to_sx(e, env) for e in prog.outputs]))
    return ca.Function(spec.name, inputs, [out], [a.name for a in spec.args], ["out"])


_ASSIGN = re.compile(r"^\s*(a\d+)=(.*);$")
_POW = re.compile(r"\bpow\((a\d+),(a\d+)\)")
_THIRD = "3.3333333333333331e-01"  # 1/3 as CasADi prints constants (%.16e)


def _cbrt_in_c(src: str) -> str:
    """pow(x, 1/3) -> cbrt(x) in CasADi's C (CasADi has no cube root op; the NumPy kernels use cbrt).

    CasADi keeps constants in its work variables a00, a01, ..., reused along the function, so
    the exponent is recognised by following, line by line, which variable last held 1/3.
    """
    out, third = [], set()
    for line in src.splitlines(keepends=True):
        m = _ASSIGN.match(line.rstrip("\n"))
        if m:
            line = _POW.sub(lambda p: f"cbrt({p.group(1)})" if p.group(2) in third else p.group(0), line)
            var, rhs = m.groups()
            if rhs == _THIRD:
                third.add(var)
            else:
                third.discard(var)
        elif line.startswith(("static", "}")):
            third.clear()
        out.append(line)
    return "".join(out)


def emit(out: Path, specs: Sequence[Spec]) -> list[Path]:
    """Each Function as generated/casadi/<name>.casadi, and one C source for all of them (generated/c/)."""
    funcs = [casadi_function(s) for s in specs]
    written = []
    for fn in funcs:
        path = out / casadi_file(fn.name())
        path.parent.mkdir(parents=True, exist_ok=True)
        fn.save(str(path))
        written.append(path)
    gen = ca.CodeGenerator(f"{C_FILE}.c", {"with_header": True})
    for fn in funcs:
        gen.add(fn)
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(str(Path(tmp)) + "/")  # the prefix is the folder the .c and .h are written into
        for name in (f"{C_FILE}.c", f"{C_FILE}.h"):
            src = (Path(tmp) / name).read_text(encoding="utf-8")
            src = _cbrt_in_c(src) if name.endswith(".c") else src
            written.append(write_text(out / "c" / name, header(EMITTER, "/*") + src))
    return written


__all__ = ["EMITTER", "casadi_file", "casadi_function", "emit"]
