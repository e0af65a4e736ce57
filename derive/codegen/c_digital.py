"""The C of the digital controller's step (generated/c/crosschain_digital.{h,c}): the step printed by
the C printer with its lazy block (Spec.lazy), inside the state struct of templates/crosschain_digital.{h,c}.

The step program itself is derive/digital.py; here only how it is printed. CasADi's C of the same Spec
(crosschain.c) evaluates every branch; this one only the path the state takes, which is what a
robot's sample costs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from derive.codegen.c_printer import HELPERS, CPrinter
from derive.codegen.printing import emitter_path, header, lazy_blocks, straight_line, template, write_text
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)


def c_step_source(spec: Spec) -> str:
    """The step as a C function (only the selected branch of a ?: runs, the lazy steps in one ``if``).

    ``int <name>_c(const double *x, const double *m, const double *par, double *out)``: x and m the
    two vector arguments, par the scalar arguments in the order of spec.args, out the outputs.
    """
    printer = CPrinter()
    prog = straight_line(spec)
    vec = [a for a in spec.args if a.vector]
    sca = [a for a in spec.args if not a.vector]
    body = []
    for a, ptr in zip(vec, ("x", "m"), strict=True):
        body += [f"const double {s} = {ptr}[{k}];" for k, s in enumerate(a.symbols)]
    body += [f"const double {a.symbols[0]} = par[{k}];" for k, a in enumerate(sca)]
    blocks = lazy_blocks(prog, spec.lazy)
    body += [f"double {step.symbol} = 0.0;" for b in blocks if b.lazy for step in b.steps]
    for block in blocks:
        lines = []
        for step in block.steps:
            lines += [f"const double {s} = {printer.doprint(e)};" for s, e in step.temps]
            lines.append(f"{'' if block.lazy else 'const double '}{step.symbol} = {printer.doprint(step.value)};")
        body += [f"if ({spec.lazy.flag} > 0.5) {{", *("    " + line for line in lines), "}"] if block.lazy else lines
    body += [f"const double {s} = {printer.doprint(e)};" for s, e in prog.temps]
    body += [f"out[{k}] = {printer.doprint(e)};" for k, e in enumerate(prog.outputs)]
    body.append("return 0;")
    sig = f"int {spec.name}_c(const double *x, const double *m, const double *par, double *out)"
    doc = (f"/* {spec.summary}\n * x: {vec[0].doc}; m: memory ({len(vec[1].symbols)} floats); par: "
           + ", ".join(a.name for a in sca) + f";\n * out: {spec.out_doc}. */\n")
    return doc + sig + " {\n" + "\n".join("    " + line for b in body for line in b.split("\n")) + "\n}\n"


# the C init / set_machine arguments that fill each scalar argument of the step (par), by name; the
# time stamp t is written by crosschain_digital_step_at
INIT_PAR = {"alpha": "alpha", "dt": "dt", "tol": "tol", "u_max": "u_max", "theta": "theta_fixed ? theta : 0.0",
            "theta_fixed": "theta_fixed ? 1.0 : 0.0", "direction": "direction", "d2_point": "d2_point"}
MACHINE_PAR = {"u_min": "u_min", "delay": "delay", "lag": "lag"}
LAW_PAR = {"unit_input": "unit_input ? 1.0 : 0.0"}  # crosschain_digital_set_unit_input


def emit(out: Path, specs: Sequence[Spec], *, memory: Sequence[str], status: Sequence[tuple],
         dt_max: float) -> list[Path]:
    """generated/c/crosschain_digital.{h,c}: the struct, init / set_machine / reset / step, and the steps of
    specs (crosschain_digital_step_g0, then _gpi); memory names the fields of the memory vector, status
    the rows (value, name, meaning) of the status table, dt_max the largest sample time served."""
    enum = "enum {\n" + "".join(f"    CROSSCHAIN_MEM_{name.upper()} = {i},\n" for i, name in enumerate(memory)) + "};\n"
    senum = ("enum {\n" + "".join(f"    CROSSCHAIN_STATUS_{name} = {v},  /* {text} */\n" for v, name, text in status)
             + "};\n")
    names = [a.name for a in specs[0].args if not a.vector]
    if set(names) != {"t", *INIT_PAR, *MACHINE_PAR, *LAW_PAR}:
        raise ValueError(f"the digital step's scalar arguments {names} are not the struct's (t, {', '.join(INIT_PAR)}, "
                         f"{', '.join(MACHINE_PAR)}, {', '.join(LAW_PAR)})")
    slot = {n: f"par[{k}]" for k, n in enumerate(names)}
    steps = "\n".join("static " + c_step_source(s) for s in specs)
    h = template("crosschain_digital.h", NM=str(len(memory)), NPAR=str(len(names)), ENUM=enum, STATUS=senum,
                 PARNAMES=", ".join(names) + " (t: the time stamp of the sample being stepped)")
    c = template("crosschain_digital.c", HELPERS=HELPERS, STEPS=steps, DT_MAX=repr(float(dt_max)),
                 INIT=" ".join(f"c->{slot[n]} = {v};" for n, v in INIT_PAR.items()),
                 MACHINE=" ".join(f"c->{slot[n]} = {v};" for n, v in MACHINE_PAR.items()),
                 LAW=" ".join(f"c->{slot[n]} = {v};" for n, v in LAW_PAR.items()),
                 U_MAX=slot["u_max"], T=slot["t"], DT=slot["dt"])
    return [write_text(out / "c" / "crosschain_digital.h", header(EMITTER, "/*") + h),
            write_text(out / "c" / "crosschain_digital.c", header(EMITTER, "/*") + c)]


__all__ = ["EMITTER", "c_step_source", "emit"]
