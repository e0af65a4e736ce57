"""Emitters of the digital controller's step (derive/digital.py): the lazy scalar Python kernel
(generated/digital_scalar.py) and the C state struct around the CasADi-generated step
(generated/c/crosschain_digital.{h,c}).

The step program itself is derive/digital.py; here only how it is printed. The laziness (the
law evaluated only at phase ends, derive.digital.LAZY) is what makes a Python step ~13 us.
"""

from __future__ import annotations

import sympy as sp

from derive.codegen_c import C_HELPERS, CPrinter
from derive.digital import DIGITAL_OUTPUTS, LAZY, MEMORY, NM, _inv


def _guard_division(expr: sp.Expr) -> sp.Expr:
    """Every b**(-n) as _inv(b**n): Python raises on 1/0 where NumPy and C give inf."""
    def rep(e):
        if e.is_Pow and e.exp.is_number and e.exp.is_negative:
            return _inv(e.base ** (-e.exp))
        return None
    return expr.replace(lambda e: e.is_Pow and e.exp.is_number and e.exp.is_negative,
                        lambda e: rep(e))


def scalar_source(spec, lazy=None) -> str:
    """One plain-Python function (floats in, a tuple of floats out) for spec, math module only.

    Piecewise prints as Python conditional expressions, so only the selected branch is
    evaluated: one state costs what its own path through the program costs. lazy =
    (flag, symbols): consecutive steps assigning those symbols run only when flag > 0.5
    (0.0 otherwise; every use of them sits in a branch that flag selects).
    """
    from sympy.printing.pycode import PythonCodePrinter

    from derive.codegen import _cse

    spec.check_free_symbols()
    printer = PythonCodePrinter({"standard": "python3", "allow_unknown_functions": True,
                                 "fully_qualified_modules": True})
    names = sp.numbered_symbols("_c")
    argnames = ", ".join(a.name for a in spec.args)
    lines = [f"def {spec.name}({argnames}):", f'    """{spec.summary}', "", "    Parameters",
             "    ----------"]
    for a in spec.args:
        lines.append(f"    {a.name} : {'sequence of ' + str(len(a.symbols)) + ' floats' if a.vector else 'float'}")
        lines.append(f"        {a.doc}")
    lines += ["", "    Returns", "    -------", f"    tuple of {spec.out_shape[0]} floats",
              f"        {spec.out_doc}", '    """']
    body = []
    for a in spec.args:
        if a.vector:
            body.append(", ".join(str(s) for s in a.symbols) + f", = {a.name}")
        elif a.symbols[0].name != a.name:
            body.append(f"{a.symbols[0]} = {a.name}")
    flag, lazy = lazy or (None, set())
    in_block: list[str] = []
    for step_sym, step_expr in spec.steps:
        if step_sym not in lazy and in_block:  # close the guarded block
            body.append(f"if {flag} > 0.5:")
            body += ["    " + b for b in in_block]
            body.append("else:")
            body += [f"    {s} = 0.0" for s in sorted(str(v) for v, _ in spec.steps if v in lazy)]
            in_block = []
        reps, (reduced,) = _cse([_guard_division(sp.sympify(step_expr))], names)
        block = in_block if step_sym in lazy else body
        block += [f"{s} = {printer.doprint(e)}" for s, e in reps]
        block.append(f"{step_sym} = {printer.doprint(reduced)}")
    reps, outs = _cse([_guard_division(sp.sympify(e)) for e in spec.outputs], names)
    body += [f"{s} = {printer.doprint(e)}" for s, e in reps]
    body.append("return (" + ", ".join(f"float({printer.doprint(e)})" for e in outs) + ",)")
    return "\n".join(lines + ["    " + b for b in body]) + "\n"


def c_step_source(spec, lazy) -> str:
    """The same program as a C function (derive.codegen_c.CPrinter, lazy ?: and the guarded decision block).

    ``int <name>(const double *x, const double *m, const double *par, double *out)``: par holds
    the scalar arguments in the order of spec.args[2:], out the outputs (DIGITAL_OUTPUTS).
    CasADi's C of the same Spec (crosschain.c) evaluates every branch; this one only the path
    the state takes, which is what a robot's sample costs.
    """
    from derive.codegen import _cse

    spec.check_free_symbols()
    printer = CPrinter()
    names = sp.numbered_symbols("_c")
    flag, lazy_syms = lazy
    vec = [a for a in spec.args if a.vector]
    sca = [a for a in spec.args if not a.vector]
    body = []
    for a, ptr in zip(vec, ("x", "m"), strict=True):
        body += [f"const double {s} = {ptr}[{k}];" for k, s in enumerate(a.symbols)]
    body += [f"const double {a.symbols[0]} = par[{k}];" for k, a in enumerate(sca)]
    declared = [str(v) for v, _ in spec.steps if v in lazy_syms]
    body += [f"double {n} = 0.0;" for n in declared]
    in_block: list[str] = []
    for step_sym, step_expr in spec.steps:
        if step_sym not in lazy_syms and in_block:
            body.append(f"if ({flag} > 0.5) {{")
            body += ["    " + b for b in in_block]
            body.append("}")
            in_block = []
        reps, (reduced,) = _cse([sp.sympify(step_expr)], names)
        target = in_block if step_sym in lazy_syms else body
        target += [f"const double {s} = {printer.doprint(e)};" for s, e in reps]
        if step_sym in lazy_syms:
            target.append(f"{step_sym} = {printer.doprint(reduced)};")
        else:
            target.append(f"const double {step_sym} = {printer.doprint(reduced)};")
    reps, outs = _cse([sp.sympify(e) for e in spec.outputs], names)
    body += [f"const double {s} = {printer.doprint(e)};" for s, e in reps]
    body += [f"out[{k}] = {printer.doprint(e)};" for k, e in enumerate(outs)]
    body.append("return 0;")
    sig = f"int {spec.name}_c(const double *x, const double *m, const double *par, double *out)"
    doc = (f"/* {spec.summary}\n * x: {spec.args[0].doc}; m: memory ({NM} floats); par: "
           + ", ".join(a.name for a in sca) + f";\n * out: {spec.out_doc}. */\n")
    return doc + sig + " {\n" + "\n".join("    " + line for b in body for line in b.split("\n")) + "\n}\n"


SCALAR_PRELUDE = '''import math


def _inv(b):
    """1/b, inf at b = 0 (as NumPy and C): Python would raise ZeroDivisionError."""
    return 1.0 / b if b != 0.0 else math.inf
'''


def write_digital(out, specs, script: str) -> None:
    """generated/digital_scalar.py (the kernel DigitalController calls) and the C controller
    (generated/c/crosschain_digital.{h,c}: a state struct with init / step around the
    CasADi-generated step in crosschain.c)."""
    from derive.codegen import header, write_text

    mine = [s for s in specs if s.name.startswith("crosschain_digital_step_")]
    parts = [header(script), '"""Generated scalar kernels of the digital controller (plain Python, math '
             'module)."""', "", SCALAR_PRELUDE, "",
             f"MEMORY = {MEMORY!r}", f"OUTPUTS = {DIGITAL_OUTPUTS!r}", "",
             "__all__ = [" + ", ".join(f'"{s.name}"' for s in mine) + ', "MEMORY", "OUTPUTS"]', ""]
    for s in mine:
        parts += ["", scalar_source(s, LAZY["0" if s.name.endswith("_g0") else "pi"])]
    write_text(out / "digital_scalar.py", "\n".join(parts))
    h, c = c_wrapper(mine)
    write_text(out / "c" / "crosschain_digital.h", header(script, "/*") + h)
    write_text(out / "c" / "crosschain_digital.c", header(script, "/*") + c)


C_HEADER = """/* The digital controller of crosschain in C: a state struct, init / reset / step.
 *
 * The step is crosschain_digital_step_<g0|gpi>_c of crosschain_digital.c, printed from the
 * same SymPy program as the Python DigitalController (derive/digital.py) and as the CasADi
 * function crosschain_digital_step_<g0|gpi> of crosschain.c; the struct holds its memory and
 * parameters. Needs only <math.h>. Protocol: call crosschain_digital_step exactly once per
 * sample with the measured state and hold u for dt. All-zero memory = not started.
 */
#ifndef CROSSCHAIN_DIGITAL_H
#define CROSSCHAIN_DIGITAL_H

#define CROSSCHAIN_DIGITAL_NM @NM@
@ENUM@
typedef struct {
    int gamma_pi;                     /* 0: gamma = 0, 1: gamma = pi (43) */
    double par[8];                    /* alpha, dt, tol, u_max (0: none), theta, theta_fixed, direction, d2_point */
    double m[CROSSCHAIN_DIGITAL_NM];  /* memory, fields CROSSCHAIN_MEM_* */
} crosschain_digital;

/* Returns 0, or 1 for an invalid argument (dt, alpha, tol <= 0, u_max < 0, gamma_pi not 0/1,
 * direction or d2_point not in {-1, 0, 1}). theta_fixed = 0: theta by (34) at the first sample. */
int crosschain_digital_init(crosschain_digital *c, double dt, double alpha, int gamma_pi, double tol,
                            double u_max, double theta, int theta_fixed, int direction, int d2_point);
void crosschain_digital_reset(crosschain_digital *c);
/* u for the measured state x; returns 0 on success. */
int crosschain_digital_step(crosschain_digital *c, const double x[5], double u[2]);
int crosschain_digital_mode(const crosschain_digital *c);  /* index into the mode table */
int crosschain_digital_done(const crosschain_digital *c);  /* 1 once max|x_i| <= tol */

#endif
"""

C_SOURCE = """/* The digital controller's state struct around the generated step (see crosschain_digital.h). */
@HELPERS@
#include "crosschain_digital.h"

@STEPS@

int crosschain_digital_init(crosschain_digital *c, double dt, double alpha, int gamma_pi, double tol,
                            double u_max, double theta, int theta_fixed, int direction, int d2_point) {
    if (!(dt > 0) || !(alpha > 0) || !(tol > 0) || !(u_max >= 0) || (gamma_pi != 0 && gamma_pi != 1)
        || direction < -1 || direction > 1 || d2_point < -1 || d2_point > 1) return 1;
    c->gamma_pi = gamma_pi;
    c->par[0] = alpha; c->par[1] = dt; c->par[2] = tol; c->par[3] = u_max;
    c->par[4] = theta_fixed ? theta : 0.0; c->par[5] = theta_fixed ? 1.0 : 0.0;
    c->par[6] = direction; c->par[7] = d2_point;
    crosschain_digital_reset(c);
    return 0;
}

void crosschain_digital_reset(crosschain_digital *c) { memset(c->m, 0, sizeof c->m); }

int crosschain_digital_step(crosschain_digital *c, const double x[5], double u[2]) {
    double out[2 + CROSSCHAIN_DIGITAL_NM];
    int status = c->gamma_pi ? crosschain_digital_step_gpi_c(x, c->m, c->par, out)
                             : crosschain_digital_step_g0_c(x, c->m, c->par, out);
    if (status) return status;
    u[0] = out[0];
    u[1] = out[1];
    memcpy(c->m, out + 2, sizeof c->m);
    return 0;
}

int crosschain_digital_mode(const crosschain_digital *c) { return (int)(c->m[CROSSCHAIN_MEM_MODE] + 0.5); }

int crosschain_digital_done(const crosschain_digital *c) { return c->m[CROSSCHAIN_MEM_DONE] > 0.5; }
"""


def c_wrapper(specs) -> tuple[str, str]:
    """(header, source) of the C controller: struct, init / reset / step, and the steps themselves."""
    enum = "enum {\n" + "".join(f"    CROSSCHAIN_MEM_{name.upper()} = {i},\n" for i, name in enumerate(MEMORY)) + "};\n"
    steps = "\n".join("static " + c_step_source(s, LAZY["0" if s.name.endswith("_g0") else "pi"]) for s in specs)
    source = C_SOURCE.replace("@HELPERS@", C_HELPERS).replace("@STEPS@", steps)
    return C_HEADER.replace("@NM@", str(NM)).replace("@ENUM@", enum), source
