"""The branching C of the switched feedback (generated/c/crosschain_feedback.{h,c}).

CasADi's C of the law (generated/c/crosschain.c) evaluates every branch of every ``if_else``:
each state pays for all the modes and cases of Section III-D. This emitter prints the same
Spec (the catalogue's ``crosschain_law_*`` and ``crosschain_feedback_*``) as straight C:
a Piecewise assigned by a step is an if / else chain with its own CSE inside each branch, one
inside an expression a ?: (only the selected branch runs). Before printing, identities only
(each backend is held to the SymPy reference by tests/test_c_feedback.py):

- parameters: every subexpression of the scalar arguments alone (cos theta, sin theta of the
  pre-rotation (36)-(39), alpha^(-2/3), ...) is computed once by ``<name>_prepare`` into a
  constant vector k, not once a state;
- the angle of an atan2: sin and cos of phi = atan2(Y, X) (and of phi -+ 2 pi, the branch of
  gamma = pi) are Y/h and X/h, h = sqrt(X^2 + Y^2), instead of two more library calls;
- steps with finitely many values (the branch b = sgn(x4) of derive/law.py): sin and cos of an
  angle that depends on them alone are folded per value (sin(b pi) = 0, cos(b pi) = -1);
- sin, cos of multiple angles as every backend (derive/codegen/printing.py), cube roots by cbrt (never
  pow(., 1/3)); the cube root and cos(acos(a)/3) of Lemma 1's trigonometric root by the inline C of
  crosschain_helpers.h (derive/codegen/c_printer.py), not glibc's calls.

Like every generator here it refuses undeclared free symbols (Spec.check_free_symbols).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import sympy as sp

from derive.codegen.c_printer import HELPERS, CPrinter, cos_acos3
from derive.codegen.printing import cheaper, cse, emitter_path, header, pieces, template, write_text
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)
SUFFIX = "_fast"  # crosschain_<name>_fast: the branching C of the catalogue's crosschain_<name>
# |h|^2 of an atan2 outside [TINY, HUGE] (denormal or overflowing squares): sin and cos by the library
TINY, HUGE = 1e-290, 1e290


# --- rewrites (identities) ------------------------------------------------------------------


def _is_cos_acos3(e) -> bool:
    if not isinstance(e, sp.cos):
        return False
    k, rest = e.args[0].as_coeff_Mul()
    return k == sp.Rational(1, 3) and isinstance(rest, sp.acos)


def _finite_values(expr, finite: dict) -> list | None:
    """The values expr can take when it is a function of finitely-valued steps only, else None."""
    expr = sp.sympify(expr)
    if expr.is_number:
        return [expr]
    if isinstance(expr, sp.Piecewise):
        vals: list = []
        for v, _ in expr.args:
            sub = _finite_values(v, finite)
            if sub is None:
                return None
            vals += [s for s in sub if s not in vals]
        return vals
    syms = expr.free_symbols
    if not syms or not syms <= set(finite) or len(syms) != 1:
        return None
    (s,) = syms
    out = []
    for v in finite[s]:
        val = expr.subs(s, v)
        if val not in out:
            out.append(val)
    return out


def _fold_finite(expr, finite: dict):
    """sin, cos of an angle depending on one finitely-valued step s alone, as a Piecewise over s's values."""

    def fold(e):
        arg = e.args[0]
        syms = arg.free_symbols
        if len(syms) != 1 or not syms <= set(finite):
            return None
        (s,) = syms
        vals = [sp.simplify(e.func(arg.subs(s, v))) for v in finite[s]]
        if all(v == vals[0] for v in vals):
            return vals[0]
        pairs = [(v, sp.Eq(s, k)) for v, k in zip(vals[:-1], finite[s][:-1], strict=True)]
        return sp.Piecewise(*pairs, (vals[-1], True))

    def pred(e):
        return isinstance(e, (sp.sin, sp.cos)) and fold(e) is not None

    return expr.replace(pred, fold) if finite else expr


def _hoist(expr, params: set, table: dict):
    """expr with every subexpression of params alone (not a symbol or a number) replaced by a constant."""
    if expr.is_Atom:
        return expr

    def const(e):
        if e not in table:
            table[e] = sp.Symbol(f"_k{len(table)}", real=True)
        return table[e]

    if isinstance(expr, sp.Expr) and not isinstance(expr, sp.Piecewise) and expr.free_symbols \
            and expr.free_symbols <= params:
        return const(expr)
    if isinstance(expr, (sp.Mul, sp.Add)):
        mine = [a for a in expr.args if a.free_symbols <= params]
        rest = [a for a in expr.args if not a.free_symbols <= params]
        if len(mine) >= 2 and any(a.free_symbols for a in mine) and rest:
            head = const(expr.func(*mine))
            return expr.func(head, *[_hoist(a, params, table) for a in rest], evaluate=False)
    if isinstance(expr, sp.Piecewise):
        return sp.Piecewise(*[(_hoist(v, params, table), _hoist(c, params, table)) for v, c in expr.args],
                            evaluate=False)
    if isinstance(expr, sp.Expr) or isinstance(expr, sp.logic.boolalg.Boolean):
        args = [_hoist(a, params, table) for a in expr.args]
        return expr.func(*args, evaluate=False) if isinstance(expr, (sp.Mul, sp.Add, sp.Pow)) \
            else expr.func(*args)
    return expr


def _shift_of(expr, angles: dict):
    """The atan2 step a with expr = a + 2 pi k (or a Piecewise of such values), else None."""
    expr = sp.sympify(expr)
    if isinstance(expr, sp.Piecewise):
        found = {_shift_of(v, angles) for v, _ in expr.args}
        return found.pop() if len(found) == 1 and None not in found else None
    for a in sorted(expr.free_symbols & set(angles), key=str):
        k = sp.expand(expr - a) / (2 * sp.pi)
        if k.is_Integer:
            return a
    return None


class Program:
    """The steps and outputs of a Spec after the rewrites of the module docstring."""

    def __init__(self, spec: Spec) -> None:
        spec.check_free_symbols()
        self.spec = spec
        self.params = [a.symbols[0] for a in spec.args if not a.vector]
        self.vectors = [a for a in spec.args if a.vector]
        pset = set(self.params)
        angles: dict = {}  # angle step (an atan2 or that + 2 pi k) -> (its sin symbol, its cos symbol)
        finite: dict = {}  # step -> its values, for steps with at most 4 (numbers)
        steps: list = []
        for sym, e in spec.steps:
            e = cheaper(sp.sympify(e))
            e = e.replace(_is_cos_acos3, lambda c: cos_acos3(c.args[0].as_coeff_Mul()[1].args[0]))
            e = self._trig_of_angles(e, angles)
            e = _fold_finite(e, finite)
            vals = _finite_values(e, finite)
            if vals is not None and len(vals) <= 4:
                finite[sym] = vals
            if isinstance(e, sp.atan2):
                y, x = e.args
                ys, xs, hs = (sp.Symbol(f"{sym}{t}", real=True) for t in ("Y", "X", "h"))
                s_, c_ = sp.Symbol(f"{sym}S", real=True), sp.Symbol(f"{sym}C", real=True)
                inv = sp.Symbol(f"{sym}i", real=True)
                ok = (hs >= TINY) & (hs <= HUGE)
                steps += [(ys, y), (xs, x), (sym, sp.atan2(ys, xs)), (hs, xs * xs + ys * ys),
                          (inv, sp.Piecewise((1 / sp.sqrt(hs), ok), (0, True), evaluate=False)),
                          (s_, sp.Piecewise((ys * inv, ok), (sp.sin(sym), True), evaluate=False)),
                          (c_, sp.Piecewise((xs * inv, ok), (sp.cos(sym), True), evaluate=False))]
                angles[sym] = (s_, c_)
                continue
            src = _shift_of(e, angles)
            if src is not None and sym not in angles:
                angles[sym] = angles[src]
            steps.append((sym, e))
        outputs = [_fold_finite(self._trig_of_angles(cheaper(sp.sympify(e)), angles), finite)
                   for e in spec.outputs]
        table: dict = {}
        self.steps = [(s, _hoist(e, pset, table)) for s, e in steps]
        self.outputs = [_hoist(e, pset, table) for e in outputs]
        self.constants = [(k, e) for e, k in table.items()]
        self._check()

    @staticmethod
    def _trig_of_angles(e, angles: dict):
        if not angles:
            return e
        rep = {}
        for f in e.atoms(sp.sin, sp.cos):
            a = f.args[0]
            if a in angles:
                rep[f] = angles[a][0 if isinstance(f, sp.sin) else 1]
        return e.xreplace(rep) if rep else e

    def _check(self) -> None:
        """The rewritten program uses only its arguments, constants and earlier steps."""
        allowed = {s for a in self.spec.args for s in a.symbols}
        for k, e in self.constants:
            if not sp.sympify(e).free_symbols <= set(self.params):
                raise ValueError(f"{self.spec.name}: constant {k} is not a function of the parameters")
        allowed |= {k for k, _ in self.constants}
        for sym, e in [*self.steps, *((None, o) for o in self.outputs)]:
            extra = sp.sympify(e).free_symbols - allowed
            if extra:
                raise ValueError(f"{self.spec.name}: {sym or 'an output'} has undeclared symbols "
                                 + ", ".join(sorted(map(str, extra))))
            if sym is not None:
                allowed.add(sym)


# --- printing ---------------------------------------------------------------------------------


def _branches(e):
    """The (value, condition) pairs of a step printed as an if / else chain, or None."""
    e = sp.sympify(e)
    return pieces(e) if isinstance(e, sp.Piecewise) and len(e.args) > 1 else None


def _placement(steps, outputs) -> dict:
    """step -> (t, i) when every use of the step lies in branch i of step t's if / else chain (or in
    steps placed there): its code then runs inside that branch only."""
    syms = {s for s, _ in steps}
    use_locs: dict = {s: set() for s in syms}

    def used_at(expr, loc) -> None:
        for s in sp.sympify(expr).free_symbols & syms:
            use_locs[s].add(loc)

    for e in outputs:
        used_at(e, None)
    placed: dict = {}
    for t, e in reversed(steps):
        locs = use_locs[t]
        loc_t = next(iter(locs)) if len(locs) == 1 else None  # None: top level
        if loc_t is not None:
            placed[t] = loc_t
        branches = _branches(e)
        if branches is None:
            used_at(e, loc_t)
            continue
        for _, c in branches[:-1]:  # the conditions run where t runs
            used_at(c, loc_t)
        for i, (v, _) in enumerate(branches):
            used_at(v, (t, i))
    return placed


def _assign(printer, target: str, expr, names, decl: bool, sunk=None) -> list[str]:
    """`target = expr;` with CSE (declared when decl); a top-level Piecewise as an if / else chain with
    CSE inside each branch. sunk(i) -> the lines to run first in branch i (the steps only it uses)."""
    branches = _branches(expr)
    if branches is not None:
        reps, conds = cse([c for _, c in branches[:-1]], names)
        lines = [f"const double {s} = {printer.doprint(v)};" for s, v in reps]
        if decl:
            lines.append(f"double {target};")
        for i, ((val, _), cond) in enumerate(zip(branches, [*conds, None], strict=True)):
            head = "if" if i == 0 else "} else if"
            lines.append(f"{head} ({printer.doprint(cond)}) {{" if cond is not None else "} else {")
            inner = (sunk(i) if sunk else []) + _assign(printer, target, val, names, False)
            lines += ["    " + line for line in inner]
        lines.append("}")
        return lines
    reps, (reduced,) = cse([sp.sympify(expr)], names)
    lines = [f"const double {s} = {printer.doprint(v)};" for s, v in reps]
    lines.append(f"{'const double ' if decl else ''}{target} = {printer.doprint(reduced)};")
    return lines


def _body(printer, prog: Program, names) -> list[str]:
    """The steps and outputs of prog as C statements, each step where _placement puts it."""
    placed = _placement(prog.steps, prog.outputs)
    exprs = dict(prog.steps)
    inside: dict = {}
    for s, _ in prog.steps:  # program order
        if s in placed:
            inside.setdefault(placed[s], []).append(s)

    def emit(sym) -> list[str]:
        def sunk(i):
            return [line for s in inside.get((sym, i), []) for line in emit(s)]

        return _assign(printer, str(sym), exprs[sym], names, True, sunk)

    body = [line for s, _ in prog.steps if s not in placed for line in emit(s)]
    reps, outs = cse(prog.outputs, names)
    body += [f"const double {s} = {printer.doprint(v)};" for s, v in reps]
    body += [f"out[{i}] = {printer.doprint(e)};" for i, e in enumerate(outs)]
    return body


def c_name(spec: Spec) -> str:
    return spec.name + SUFFIX


def n_constants(prog: Program) -> int:
    return len(prog.params) + len(prog.constants)


def c_source(spec: Spec) -> tuple[str, str]:
    """(declarations for the header, definitions) of ``<name>_fast`` and ``<name>_fast_prepare``."""
    prog = Program(spec)
    printer = CPrinter()
    name, nk = c_name(spec), n_constants(prog)
    vec = prog.vectors
    names = sp.numbered_symbols("_c")
    # prepare: k = (the scalar arguments in order, then the constants)
    in_consts = set().union(*(sp.sympify(e).free_symbols for _, e in prog.constants))
    prep = [f"const double {p} = par[{i}];" for i, p in enumerate(prog.params) if p in in_consts]
    prep += [f"k[{i}] = par[{i}];" for i in range(len(prog.params))]
    reps, consts = cse([e for _, e in prog.constants], names)
    prep += [f"const double {s} = {printer.doprint(v)};" for s, v in reps]
    prep += [f"k[{len(prog.params) + i}] = {printer.doprint(e)};" for i, e in enumerate(consts)]
    used = set().union(*(sp.sympify(e).free_symbols for _, e in prog.steps),
                       *(sp.sympify(e).free_symbols for e in prog.outputs))
    body = [f"const double {s} = x[{i}];" for i, s in enumerate(vec[0].symbols) if s in used]
    body += [f"const double {p} = k[{i}];" for i, p in enumerate(prog.params) if p in used]
    body += [f"const double {s} = k[{len(prog.params) + i}];" for i, (s, _) in enumerate(prog.constants)]
    body += _body(printer, prog, sp.numbered_symbols("_c"))
    body.append("return 0;")
    pars = ", ".join(str(p) for p in prog.params)
    n_out = len(spec.outputs)
    doc = (f"/* {spec.summary}\n"
           f" * Branching C of {spec.name} ({EMITTER}): the same outputs, only the state's own branch run.\n"
           f" * {name}_prepare(par, k): par = ({pars}) ({len(prog.params)} doubles), k: {nk} doubles\n"
           f" *   ({name.upper()}_NK), the parameters and what depends on them alone; returns 0.\n"
           f" * {name}(x, k, out): x = {vec[0].doc} ({len(vec[0].symbols)} doubles), k from _prepare,\n"
           f" *   out = {spec.out_doc} ({n_out} doubles); returns 0. */\n")
    decl = (doc + f"#define {name.upper()}_NK {nk}\n"
            f"int {name}_prepare(const double *par, double *k);\n"
            f"int {name}(const double *x, const double *k, double *out);\n"
            f"int {name}_nk(void);  /* {name.upper()}_NK, for callers without the header */\n")
    src = (f"int {name}_nk(void) {{ return {name.upper()}_NK; }}\n\n"
           f"int {name}_prepare(const double *par, double *k) {{\n"
           + "".join(f"    {line}\n" for line in prep) + "    return 0;\n}\n\n"
           f"int {name}(const double *x, const double *k, double *out) {{\n"
           + "".join(f"    {line}\n" for b in body for line in b.split("\n")) + "}\n")
    return decl, src


def emit(out: Path, specs: Sequence[Spec]) -> list[Path]:
    """generated/c/crosschain_feedback.{h,c}: the branching C of every spec (the law and u = K(x), both gamma)."""
    decls, srcs = zip(*(c_source(s) for s in specs), strict=True)
    h = template("crosschain_feedback.h", EMITTER=EMITTER, DECLARATIONS="\n".join(decls))
    c = template("crosschain_feedback.c", HELPERS=HELPERS, FUNCTIONS="\n".join(srcs))
    return [write_text(out / "c" / "crosschain_feedback.h", header(EMITTER, "/*") + h),
            write_text(out / "c" / "crosschain_feedback.c", header(EMITTER, "/*") + c)]


__all__ = ["EMITTER", "SUFFIX", "Program", "c_name", "c_source", "emit", "n_constants"]
