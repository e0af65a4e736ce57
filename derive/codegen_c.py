"""The C printer of derive/ and the branching C of the switched feedback (generated/c/crosschain_feedback.{h,c}).

:class:`CPrinter` prints every C that derive/ writes itself (this file's and the digital step's,
derive/codegen_digital.py); generated/c/crosschain.c is CasADi's own.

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
- sin, cos of multiple angles and cube roots as in derive/rewrite.py (cbrt, never pow(., 1/3)); the cube
  root and cos(acos(a)/3) of Lemma 1's trigonometric root by inline C (C_HELPERS), not glibc's calls.

Like every generator here it refuses undeclared free symbols (Spec.check_free_symbols).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp
from sympy.printing.c import C99CodePrinter

from derive.codegen import Spec, header, write_text
from derive.rewrite import cheaper

SUFFIX = "_fast"  # crosschain_<name>_fast: the branching C of the catalogue's crosschain_<name>
BRANCHING = tuple(f"crosschain_{f}_{g}" for f in ("law", "feedback") for g in ("g0", "gpi"))  # what it prints
MAX_PRODUCT_POWER = 6
CBRT = "crosschain_cbrt"  # the cube root of C_HELPERS
# |h|^2 of an atan2 outside [TINY, HUGE] (denormal or overflowing squares): sin and cos by the library
TINY, HUGE = 1e-290, 1e290


class CPrinter(C99CodePrinter):
    """C99 printer: small integer powers as products (as the NumPy and scalar kernels), b^(3/2) as
    b sqrt(b), cube roots by cbrt, a Piecewise as nested ?: on one line."""

    def _print_Pow(self, expr):
        b, n = expr.base, expr.exp
        base = self.parenthesize(b, 100) if not b.is_Symbol else self._print(b)
        if n.is_Integer and 2 <= abs(int(n)) <= MAX_PRODUCT_POWER:
            prod = "(" + "*".join([base] * abs(int(n))) + ")"
            return prod if n > 0 else f"(1.0/{prod})"
        if n == -sp.S.Half:
            return f"(1.0/sqrt({self._print(b)}))"
        if n.is_Rational and abs(n) == sp.Rational(3, 2):
            pos = f"({base}*sqrt({base}))"
            return pos if n > 0 else f"(1.0/{pos})"
        if n in (sp.Rational(1, 3), sp.Rational(2, 3)):
            fn = "cbrt" if b.is_number else CBRT  # gcc folds the library's cbrt of a constant
            root = f"{fn}({self._print(b)})"
            return root if n == sp.Rational(1, 3) else f"({root}*{root})"
        return super()._print_Pow(expr)

    def _chain(self, expr, fn: str) -> str:
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"{fn}({out}, {self._print(a)})"
        return out

    def _print_Min(self, expr):
        return self._chain(expr, "crosschain_fmin")

    def _print_Max(self, expr):
        return self._chain(expr, "crosschain_fmax")

    def _print_cos_acos3(self, expr):
        return f"crosschain_cos_acos3({self._print(expr.args[0])})"

    def _print_And(self, expr):
        return "(" + super()._print_And(expr) + ")"

    def _print_Or(self, expr):
        return "(" + super()._print_Or(expr) + ")"

    def _print_Piecewise(self, expr):
        pieces = _with_default(expr)
        out = self._print(pieces[-1][0])
        for val, cond in reversed(pieces[:-1]):
            out = f"(({self._print(cond)}) ? ({self._print(val)}) : ({out}))"
        return out


def _with_default(expr: sp.Piecewise) -> list:
    """The (value, condition) pairs of expr, ending in (nan, True) when it has no default (NumPy's select)."""
    pieces = [tuple(p) for p in expr.args]
    return pieces if pieces[-1][1] in (sp.true, True) else [*pieces, (sp.nan, sp.true)]


# --- rewrites (identities) ------------------------------------------------------------------


class cos_acos3(sp.Function):  # printed as the C helper crosschain_cos_acos3
    """cos(acos(a) / 3): the root of 4 c^3 - 3 c = a in [1/2, 1] (the trigonometric root of Lemma 1's cubic)."""

    nargs = 1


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
        pieces = [(v, sp.Eq(s, k)) for v, k in zip(vals[:-1], finite[s][:-1], strict=True)]
        return sp.Piecewise(*pieces, (vals[-1], True))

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


def _cse(exprs, names):
    return sp.cse(list(exprs), symbols=names, order="canonical")


def _branches(e):
    """The (value, condition) pairs of a step printed as an if / else chain, or None."""
    e = sp.sympify(e)
    return _with_default(e) if isinstance(e, sp.Piecewise) and len(e.args) > 1 else None


def _placement(steps, outputs) -> dict:
    """step -> (t, i) when every use of the step lies in branch i of step t's if / else chain (or in
    steps placed there): its code then runs inside that branch only."""
    syms = {s for s, _ in steps}
    use_locs: dict = {s: set() for s in syms}
    for e in outputs:
        for s in sp.sympify(e).free_symbols & syms:
            use_locs[s].add(None)
    placed: dict = {}
    for t, e in reversed(steps):
        locs = use_locs[t]
        loc_t = next(iter(locs)) if len(locs) == 1 else None  # None: top level
        if loc_t is not None:
            placed[t] = loc_t
        pieces = _branches(e)
        if pieces is None:
            for s in sp.sympify(e).free_symbols & syms:
                use_locs[s].add(loc_t)
            continue
        for _, c in pieces[:-1]:  # the conditions run where t runs
            for s in sp.sympify(c).free_symbols & syms:
                use_locs[s].add(loc_t)
        for i, (v, _) in enumerate(pieces):
            for s in sp.sympify(v).free_symbols & syms:
                use_locs[s].add((t, i))
    return placed


def _assign(printer, target: str, expr, names, decl: bool, sunk=None) -> list[str]:
    """`target = expr;` with CSE (declared when decl); a top-level Piecewise as an if / else chain with
    CSE inside each branch. sunk(i) -> the lines to run first in branch i (the steps only it uses)."""
    pieces = _branches(expr)
    if pieces is not None:
        reps, conds = _cse([c for _, c in pieces[:-1]], names)
        lines = [f"const double {s} = {printer.doprint(v)};" for s, v in reps]
        if decl:
            lines.append(f"double {target};")
        for i, ((val, _), cond) in enumerate(zip(pieces, [*conds, None], strict=True)):
            head = "if" if i == 0 else "} else if"
            lines.append(f"{head} ({printer.doprint(cond)}) {{" if cond is not None else "} else {")
            inner = (sunk(i) if sunk else []) + _assign(printer, target, val, names, False)
            lines += ["    " + line for line in inner]
        lines.append("}")
        return lines
    reps, (reduced,) = _cse([sp.sympify(expr)], names)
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
    reps, outs = _cse(prog.outputs, names)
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
    reps, consts = _cse([e for _, e in prog.constants], names)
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
           f" * Branching C of {spec.name} (derive/codegen_c.py): the same outputs, only the state's own branch run.\n"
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


# glibc's cbrt costs ~15 ns (frexp, scalbn) and errs by up to 3 ulp; this one ~8 ns, < 0.67 ulp
C_HELPERS = """#include <math.h>
#include <stdint.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#ifndef M_PI_2
#define M_PI_2 1.57079632679489661923
#endif

/* C99 fmin / fmax (a NaN operand yields the other), inline: gcc calls the library for fmin, fmax */
static inline double crosschain_fmin(double a, double b) { return (a < b || b != b) ? a : b; }
static inline double crosschain_fmax(double a, double b) { return (a > b || b != b) ? a : b; }

/* cos(acos(a) / 3) for a in [-1/2, 1] (Lemma 1's cubic keeps a in [-0.45, 1]) as the root of
 * T3(c) = 4 c^3 - 3 c = a: a cubic first guess (error < 6e-4) and two Halley steps (cubic
 * convergence): < 0.9 ulp, where acos then cos cost ~19 ns and err by 1.1 ulp; other a: the library. */
static inline double crosschain_cos_acos3(double a) {
    double c, f, d;
    int k;
    if (!(a >= -0.5 && a <= 1.0)) return cos(acos(a) / 3);
    c = 0.8662 + a * (0.1687 + a * (-0.0523 + a * 0.0177));
    for (k = 0; k < 2; ++k) {
        f = (4 * c * c - 3) * c - a;
        d = 12 * c * c - 3;
        c -= 2 * f * d / (2 * d * d - 24 * c * f);
    }
    return c;
}

/* The real cube root: a first guess from the exponent bits (5 bits), two Halley steps (45 bits), t
 * rounded to 23 bits so that t*t is exact, and one Newton step in the form of Kahan's cbrt (FreeBSD
 * msun s_cbrt.c): error < 0.67 ulp. 0, subnormals, inf and nan go to the library. */
static inline double crosschain_cbrt(double x) {
    const double a = fabs(x);
    uint64_t i;
    double t, t3, s, r;
    if (!(a >= 0x1p-1000 && a <= 0x1p1000)) return cbrt(x);
    memcpy(&i, &a, sizeof i);
    i = i / 3 + 0x2a9f789300000000ULL;
    memcpy(&t, &i, sizeof t);
    t3 = t * t * t;
    t = t * ((t3 + 2 * a) / (2 * t3 + a));
    t3 = t * t * t;
    t = t * ((t3 + 2 * a) / (2 * t3 + a));
    memcpy(&i, &t, sizeof i);
    i = (i + 0x80000000ULL) & 0xffffffffc0000000ULL;
    memcpy(&t, &i, sizeof t);
    s = t * t;
    r = a / s;
    r = (r - t) / (t + t + r);
    t = t + t * r;
    return copysign(t, x);
}

"""

# the branching feedback's C: the helpers, then its own header
C_PRELUDE = C_HELPERS.replace("#ifndef M_PI", '#include "crosschain_feedback.h"\n\n#ifndef M_PI', 1)


C_BATCH = """
int crosschain_fast_batch(int (*fn)(const double *, const double *, double *), long n, const double *x,
                          long x_stride, const double *k, double *out, long out_stride) {
    long i;
    for (i = 0; i < n; ++i)
        if (fn(x + i * x_stride, k, out + i * out_stride)) return 1;
    return 0;
}
"""

H_BATCH = """/* fn on n states: state i at x + i * x_stride, its outputs at out + i * out_stride; returns 0. */
int crosschain_fast_batch(int (*fn)(const double *, const double *, double *), long n, const double *x,
                          long x_stride, const double *k, double *out, long out_stride);
"""


def emit_feedback_c(out, specs: Sequence[Spec], script: str) -> None:
    """generated/c/crosschain_feedback.{h,c}: the branching C of the law and u = K(x), both gamma."""
    mine = [s for s in specs if s.name in BRANCHING]
    decls, srcs = zip(*(c_source(s) for s in mine), strict=True)
    h = (header(script, "/*") + "/* The switched feedback of Section III-D in branching C (derive/codegen_c.py);\n"
         " * needs only the C99 library. Call <name>_prepare once per parameter set, then <name> per state. */\n"
         "#ifndef CROSSCHAIN_FEEDBACK_H\n#define CROSSCHAIN_FEEDBACK_H\n\n" + "\n".join(decls) + "\n" + H_BATCH
         + "\n#endif\n")
    c = header(script, "/*") + C_PRELUDE + "\n".join(srcs) + C_BATCH
    write_text(out / "c" / "crosschain_feedback.h", h)
    write_text(out / "c" / "crosschain_feedback.c", c)
