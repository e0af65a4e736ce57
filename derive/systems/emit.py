"""A Model -> a folder of generated functions: NumPy, CasADi, C and a manifest (crosschain.systems.load).

Folder layout (the same for the built-in machines in generated/systems/<name>/ and for a user's
system written by ``python -m derive system``):

- ``kernels.py``: NumPy functions, vectorised over a leading batch axis;
- ``scalar.py`` (where a closed-form flow exists): the flow on one state in plain floats;
- ``casadi/<function>.casadi``: the same as serialised casadi.Functions;
- ``c/<name>.c``, ``c/<name>.h``: the same in C (CasADi's code generator);
- ``manifest.json``: the system (name, state and input names, parameters with defaults and
  meaning, angles, chart, reference, singular set) and the function table.

Every function takes the state (or chart) first and the parameter vector p last (absent when the
system has no parameters). Functions: ``<name>_fields(q, p)`` (n, 2), ``<name>_rhs(q, u, p)`` (n,),
``<name>_hall_frame(q, p)`` (5, 5) in the chart at q, ``<name>_chart_fields(s, q_ref, p)`` (5, 2),
``<name>_to_chart(q, q_ref, p)`` (5,), ``<name>_from_chart(s, q_ref, p)`` (n,) and
``<name>_singular(q, p)`` (zero exactly on the singular set), and where a closed form exists
``<name>_flow(q, u, h, p)`` (n,), the exact state after holding u for h.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from pathlib import Path

import casadi as ca
import sympy as sp

from derive.codegen.casadi_functions import casadi_function
from derive.codegen.numpy_batch import numpy_source
from derive.codegen.printing import emitter_path, header, write_text
from derive.codegen.spec import Arg, Spec
from derive.systems.model import HOLD, Model, U, hall_frame

FORMAT = 1  # the folder format crosschain.systems.load reads
EMITTER = emitter_path(__name__)  # what the header of every file written here names


def specs(m: Model) -> list[Spec]:
    """The generated functions of one system, in emission order."""
    n = len(m.state)
    u = U
    check_names(m)
    A_Q = Arg("state", m.state, f"state ({', '.join(map(str, m.state))})")
    A_U = Arg("inputs", u, f"inputs ({', '.join(m.inputs)})")
    A_S = Arg("chart", m.chart_symbols, "chart coordinates (s1, ..., s5) around the reference")
    A_R = Arg("reference", m.ref_symbols, "the chart's reference state")
    A_P = [Arg("params", m.param_symbols, "parameters (" + ", ".join(str(p.symbol) for p in m.params) + ")")] \
        if m.params else []
    G = sp.Matrix.hstack(m.g1, m.g2)
    fields, coords = m.hall_fields()
    H = hall_frame(*fields, coords)
    if m.chart != "translation":  # invariant fields: the frame in the chart at q is the one at s = 0
        H = H.subs(dict.fromkeys(m.chart_symbols, 0), simultaneous=True)
        # the chart at q is centred at q: the reference symbols do not appear
    CF = sp.Matrix.hstack(*m.chart_g)
    name = m.name
    return [
        Spec(f"{name}_fields", [A_Q, *A_P], list(G), (n, 2), f"The fields g1, g2 of the {name} as columns.",
             "[g1 g2]", singular=True),
        Spec(f"{name}_rhs", [A_Q, A_U, *A_P], list(G * sp.Matrix(u)), (n,), f"q_dot = g1 u1 + g2 u2 ({name}).",
             "q_dot", singular=True),
        Spec(f"{name}_hall_frame", [A_Q, *A_P], list(H), (5, 5),
             "g1, g2, [g1,g2], [g1,[g1,g2]], [g2,[g1,g2]] in the chart at q ([f,g] = Dg f - Df g).",
             "Hall frame, columns", singular=True),
        Spec(f"{name}_chart_fields", [A_S, A_R, *A_P], list(CF), (5, 2),
             "The fields in the chart at q_ref.", "[X1 X2]", singular=True),
        Spec(f"{name}_to_chart", [A_Q, A_R, *A_P], list(m.to_chart), (5,),
             "Chart coordinates of q around q_ref (angles not wrapped).", "s", singular=True),
        Spec(f"{name}_from_chart", [A_S, A_R, *A_P], list(m.from_chart), (n,),
             "The state with chart coordinates s around q_ref.", "q", singular=True),
        Spec(f"{name}_singular", [A_Q, *A_P], [m.singular_function], (),
             f"Zero exactly on the singular set: {m.singular_set}.", "value"),
    ] + ([Spec(f"{name}_flow", [A_Q, A_U, Arg("hold", (HOLD,), "hold time", vector=False), *A_P], list(m.flow), (n,),
               "The exact state after holding u for h (closed form, derived).", "q(h)", singular=True)]
         if m.flow is not None else [])


RESERVED = {"state", "inputs", "chart", "reference", "params", "hold", "numpy"}  # the generated functions' names


def check_names(m: Model) -> None:
    """Every symbol a valid, unreserved Python name (they become local variables of the NumPy code)."""
    import keyword

    syms = [*m.state, *m.param_symbols]
    for s in syms:
        name = str(s)
        if not name.isidentifier() or keyword.iskeyword(name) or name in RESERVED or name.startswith("_"):
            raise ValueError(f"{name}: a symbol of {m.name} must be a Python name, not reserved "
                             f"({', '.join(sorted(RESERVED))}) and not starting with _")
    every = [*syms, *m.chart_symbols, *m.ref_symbols]
    if len({str(s) for s in every}) != len(every):
        raise ValueError(f"{m.name}: two symbols share a name")


def manifest_entry(m: Model) -> dict:
    return {"format": FORMAT, "name": m.name, "state_names": [str(s) for s in m.state],
            "input_names": list(m.inputs),
            "params": [{"name": str(p.symbol), "default": float(p.default), "meaning": p.meaning} for p in m.params],
            "angles": list(m.angles), "chart": m.chart, "reference": m.reference,
            "singular_set": m.singular_set, "singular_function": str(m.singular_function),
            "flow": "exact" if m.flow is not None else "integrator"}


def scalar_source(spec: Spec) -> str:
    """One state in plain floats (the math module): the flow of a held input, called once per segment."""
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True})
    lines = [f"def {spec.name}({', '.join(a.name for a in spec.args)}):", f'    """{spec.summary} (one state)."""']
    for a in spec.args:
        if a.vector:
            lines.append(f"    {', '.join(str(s) for s in a.symbols)}{',' if len(a.symbols) == 1 else ''} = {a.name}")
        elif str(a.symbols[0]) != a.name:
            lines.append(f"    {a.symbols[0]} = {a.name}")
    reps, outs = sp.cse(list(spec.outputs), symbols=sp.numbered_symbols("_c"), order="canonical")
    lines += [f"    {sym} = {printer.doprint(e)}" for sym, e in reps]
    lines.append("    return [" + ", ".join(printer.doprint(e) for e in outs) + "]")
    return "\n".join(lines) + "\n"


def emit(m: Model, out: Path, script: str = EMITTER) -> list[Path]:
    """Write the folder of one system (headers naming ``script``, the program that ran it); returns the files."""
    out = Path(out)
    sp_list = specs(m)
    parts = [header(script), f'"""Generated NumPy kernels of the {m.name} system (derive/systems)."""', "",
             "import numpy", "", "__all__ = [" + ", ".join(f'"{s.name}"' for s in sp_list) + "]", ""]
    parts += ["\n" + numpy_source(s) for s in sp_list]
    write_text(out / "kernels.py", "\n".join(parts))
    written = [out / "kernels.py"]
    flows = [s for s in sp_list if s.name.endswith("_flow")]
    if flows:
        scalar = [header(script), f'"""Generated one-state kernels of the {m.name} system (plain floats)."""', "",
                  "import math", "", f'__all__ = ["{flows[0].name}"]', "", "", scalar_source(flows[0])]
        write_text(out / "scalar.py", "\n".join(scalar))
        written.append(out / "scalar.py")
    funcs = [casadi_function(s) for s in sp_list]
    table = {}
    for fn, s in zip(funcs, sp_list, strict=True):
        path = out / "casadi" / f"{fn.name()}.casadi"
        path.parent.mkdir(parents=True, exist_ok=True)
        fn.save(str(path))
        written.append(path)
        table[fn.name()] = {"file": f"casadi/{path.name}", "inputs": [a.name for a in s.args],
                            "input_sizes": [len(a.symbols) for a in s.args], "out_shape": list(s.out_shape),
                            "summary": s.summary}
    gen = ca.CodeGenerator(f"{m.name}.c", {"with_header": True})
    for fn in funcs:
        gen.add(fn)
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(str(Path(tmp)) + "/")
        for suffix in (".c", ".h"):
            src = (Path(tmp) / f"{m.name}{suffix}").read_text(encoding="utf-8")
            write_text(out / "c" / f"{m.name}{suffix}", header(script, "/*") + src)
            written.append(out / "c" / f"{m.name}{suffix}")
    entry = manifest_entry(m)
    entry["generated_by"] = script
    entry["functions"] = table
    entry["files"] = {p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
                      for p in sorted(written) if p.suffix == ".casadi"}
    write_text(out / "manifest.json", json.dumps(entry, indent=2, sort_keys=True) + "\n")
    return [*written, out / "manifest.json"]


__all__ = ["EMITTER", "FORMAT", "RESERVED", "check_names", "emit", "manifest_entry", "scalar_source", "specs"]
