"""``make generate`` stage by stage: derive, check against the paper, build the catalogue, emit.

Each stage prints its wall time. The emitters (derive/codegen/) receive the Specs of the
catalogue (derive/specs.py) and return the files they wrote; MANIFEST.json records, for every
generated file, the emitter module that wrote it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from derive.codegen import (
    c_batch,
    c_branching,
    c_digital,
    c_printer,
    casadi_functions,
    manifest,
    numpy_batch,
    reports,
    scalar_python,
)
from derive.codegen.spec import Spec
from derive.digital import DIGITAL_CONSTANTS, DT_MAX, MEMORY, STATUS_TABLE, plain_spec
from derive.dynamics import mu_dynamics
from derive.paper import verify
from derive.specs import GKEY, build_constants, build_specs
from derive.transform import figure8, inverse

# the functions printed as branching C (CFeedback) and as the digital controller's scalar and C step
BRANCHING = tuple(f"crosschain_{f}_{k}" for f in ("law", "feedback") for k in GKEY.values())
DIGITAL = tuple(f"crosschain_digital_step_{k}" for k in GKEY.values())
SCALAR_DOC = ("Generated one-state kernels of the cross-chained system: plain floats on the math module\n"
              "(derive/codegen/scalar_python.py says how they match the NumPy kernels).")
DIGITAL_DOC = ("Generated scalar kernels of the digital controller (plain Python, math module): the step\n"
               "functions of scalar_kernels.py, with the names of its memory and outputs, and their plain\n"
               "variants (delay = lag = u_min = 0, one law: what a controller told none of them runs).")


class Stages:
    """Runs named stages and prints the wall time of each."""

    def __init__(self) -> None:
        self.times: dict[str, float] = {}

    def run(self, name: str, fn: Callable, *args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        self.times[name] = time.perf_counter() - t0
        print(f"  {name:<28s} {self.times[name]:6.2f} s", flush=True)
        return out


def paper_rows(st: Stages, figs: dict, invs: dict, dyns: dict) -> list:
    """The rows of the paper check (derive/paper/verify.py), one stage per group of equations."""
    rows = []
    rows += st.run("check lie (2)-(5)", verify.lie_rows)
    rows += st.run("check (6)-(10)", verify.virtual_form_rows)
    rows += st.run("check (15)-(17),(44)", verify.transform_rows, figs["0"], figs["pi"])
    rows += st.run("check lemma 1", verify.inverse_rows, figs["0"], invs["0"])
    rows += st.run("check lemmas 2-3", verify.dynamics_rows, figs["0"], dyns["0"], figs["pi"], dyns["pi"])
    rows += st.run("check (34)-(39)", verify.rotation_rows)
    rows += st.run("check law III-D", verify.law_rows, dyns["0"])
    rows += st.run("check law III-D, gamma=pi", verify.law_rows_gamma_pi, dyns["pi"])
    return rows


def emit_all(st: Stages, out: Path, specs: list[Spec], constants: dict, rows: list) -> dict[Path, str]:
    """Every emitter of derive/codegen/ into out; returns each written file -> the emitter module that wrote it."""
    branching = [s for s in specs if s.name in BRANCHING]  # in the catalogue's order
    digital = [s for s in specs if s.name in DIGITAL]
    targets = [  # (stage, emitter module, its specs, its options)
        ("emit numpy", numpy_batch, specs, {"constants": constants}),
        ("emit scalar (one state)", scalar_python, specs, {"doc": SCALAR_DOC, "constants": constants}),
        ("emit casadi + C", casadi_functions, specs, {}),
        ("emit C batch driver", c_batch, [], {}),
        ("emit C helpers", c_printer, [], {}),
        ("emit digital (scalar)", scalar_python, digital,
         {"module": "digital_scalar", "doc": DIGITAL_DOC, "constants": DIGITAL_CONSTANTS,
          "printed_in": "scalar_kernels", "own": [plain_spec(s, unit) for unit in (0, 1) for s in digital]}),
        ("emit digital (C struct)", c_digital, digital, {"memory": MEMORY, "status": STATUS_TABLE, "dt_max": DT_MAX}),
        ("emit branching C feedback", c_branching, branching, {}),
        ("reports", reports, [], {"rows": [r.as_dict() for r in rows]}),
    ]
    written: dict[Path, str] = {}
    for stage, module, mine, options in targets:
        written.update((p, module.EMITTER) for p in st.run(stage, module.emit, out, mine, **options))
    st.run("manifest", manifest.emit, out, specs, written=written)
    return written


def write_systems(out: Path) -> list[Path]:
    """generated/systems/<name>/ for every built-in machine (derive/systems), SYSTEMS.md and check.json."""
    from derive.systems import builtin_models, report
    from derive.systems.emit import emit

    models = builtin_models()
    written = [p for name, model in models.items() for p in emit(model, out / "systems" / name)]
    return written + report.write(out, report.all_rows(models))


def generate(out: Path) -> dict[str, float]:
    """All stages into out; returns the stage times."""
    st = Stages()
    t0 = time.perf_counter()
    figs = {g: st.run(f"transform gamma={g}", figure8, g) for g in ("0", "pi")}
    invs = {g: st.run(f"inverse gamma={g}", inverse, figs[g]) for g in ("0", "pi")}
    dyns = {g: st.run(f"dynamics gamma={g}", mu_dynamics, figs[g]) for g in ("0", "pi")}
    rows = paper_rows(st, figs, invs, dyns)
    specs = st.run("build specs", build_specs, figs, invs, dyns)
    out.mkdir(parents=True, exist_ok=True)
    emit_all(st, out, specs, build_constants(figs, dyns), rows)
    st.run("systems of Fig. 1", write_systems, out)
    total = time.perf_counter() - t0
    print(f"  {'total':<28s} {total:6.2f} s")
    st.times["total"] = total
    return st.times


__all__ = ["BRANCHING", "DIGITAL", "Stages", "emit_all", "generate", "paper_rows", "write_systems"]
