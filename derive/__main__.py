"""``python -m derive [--out DIR] [--check]``: rebuild generated/ stage by stage.

--out DIR   write into DIR instead of generated/ (used by --check)
--check     regenerate into a temporary folder and fail, naming the files, when
            anything differs from generated/ (``make check-generated``)
"""

from __future__ import annotations

import argparse
import filecmp
import json
import sys
import tempfile
import time
from pathlib import Path

import sympy as sp

from derive import check, verify
from derive.codegen import REGENERATE, emit_casadi, emit_numpy_module, header, write_text
from derive.codegen_c import emit_feedback_c
from derive.codegen_digital import write_digital
from derive.codegen_scalar import emit_scalar_module
from derive.dynamics import mu_dynamics
from derive.specs import build_constants, build_specs
from derive.transform import figure8, inverse

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = "derive/__main__.py"


class Stages:
    """Runs named stages and prints the wall time of each."""

    def __init__(self) -> None:
        self.times: dict[str, float] = {}

    def run(self, name, fn, *args):
        t0 = time.perf_counter()
        out = fn(*args)
        self.times[name] = time.perf_counter() - t0
        print(f"  {name:<28s} {self.times[name]:6.2f} s", flush=True)
        return out


def write_reports(out: Path, rows: list[check.Row]) -> None:
    """paper_check.json for machines, ERRATA.md for people."""
    data = [r.as_dict() for r in rows]
    write_text(out / "paper_check.json", json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    n_err = sum(r.status == "erratum" for r in rows)
    lines = [header(SCRIPT, "<!--"), "# Errata: the paper as printed versus as derived", "",
             f"{len(rows)} checks, {len(rows) - n_err} hold, {n_err} errata. "
             "Each erratum gives the printed formula, the derived (corrected) one that the runtime "
             "uses, and the reason. The machine-readable table is `paper_check.json`.", ""]
    for r in rows:
        if r.status == "erratum":
            lines += [f"## {r.eq}", "", f"- printed: `{r.printed}`", f"- derived: `{r.derived}`",
                      f"- why: {r.note}", ""]
    lines += ["## Rows that hold", "", "| eq | derived | note |", "|---|---|---|"]
    for r in rows:
        if r.status == "holds":
            lines.append(f"| {r.eq} | `{r.derived}` | {r.note} |")
    write_text(out / "ERRATA.md", "\n".join(lines) + "\n")


def write_manifest(out: Path, functions: dict) -> None:
    """generated/MANIFEST.json: the table of the generated functions (read by crosschain._backends.casadi) and the
    provenance and sha256 of the files that cannot start with a comment (JSON, CasADi serialisations)."""
    import hashlib

    import casadi

    files = sorted([out / "paper_check.json", *(out / "casadi").glob("*.casadi")])
    manifest = {"generated_by": SCRIPT, "regenerate": REGENERATE,
                "sympy": sp.__version__, "casadi": casadi.__version__,
                "note": "the generated functions (inputs, sizes, output shape, file), and the files that cannot "
                        "carry a text header, with their sha256",
                "functions": functions,
                "files": {p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
                          for p in files}}
    write_text(out / "MANIFEST.json", json.dumps(manifest, indent=2, sort_keys=True) + "\n")


def write_systems(out: Path) -> None:
    """generated/systems/<name>/ for every built-in machine (derive/systems), and their checks."""
    from derive.systems import builtin_models, report
    from derive.systems.emit import emit

    models = builtin_models()
    for name, model in models.items():
        emit(model, out / "systems" / name, SCRIPT)
    report.write(out, report.all_rows(models), SCRIPT)


def generate(out: Path) -> dict[str, float]:
    """All stages into out; returns the stage times."""
    st = Stages()
    t0 = time.perf_counter()
    figs = {g: st.run(f"transform gamma={g}", figure8, g) for g in ("0", "pi")}
    invs = {g: st.run(f"inverse gamma={g}", inverse, figs[g]) for g in ("0", "pi")}
    dyns = {g: st.run(f"dynamics gamma={g}", mu_dynamics, figs[g]) for g in ("0", "pi")}
    rows = []
    rows += st.run("check lie (2)-(5)", verify.lie_rows)
    rows += st.run("check (6)-(10)", verify.virtual_form_rows)
    rows += st.run("check (15)-(17),(44)", verify.transform_rows, figs["0"], figs["pi"])
    rows += st.run("check lemma 1", verify.inverse_rows, figs["0"], invs["0"])
    rows += st.run("check lemmas 2-3", verify.dynamics_rows, figs["0"], dyns["0"], figs["pi"],
                   dyns["pi"])
    rows += st.run("check (34)-(39)", verify.rotation_rows)
    rows += st.run("check law III-D", verify.law_rows, dyns["0"])
    rows += st.run("check law III-D, gamma=pi", verify.law_rows_gamma_pi, dyns["pi"])
    specs = st.run("build specs", build_specs, figs, invs, dyns)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "__init__.py", header(SCRIPT) + '"""Code generated by derive/ (see '
               'ERRATA.md); imported as crosschain._generated."""\n')
    constants = build_constants(figs, dyns)
    st.run("emit numpy", emit_numpy_module, out / "numpy_kernels.py", specs, SCRIPT, constants)
    st.run("emit scalar (one state)", emit_scalar_module, out / "scalar_kernels.py", specs, SCRIPT, constants)
    functions = st.run("emit casadi + C", emit_casadi, out, specs, SCRIPT)
    st.run("emit digital (scalar, C)", write_digital, out, specs, SCRIPT)
    st.run("emit branching C feedback", emit_feedback_c, out, specs, SCRIPT)
    st.run("reports", write_reports, out, rows)
    write_manifest(out, functions)
    st.run("systems of Fig. 1", write_systems, out)
    total = time.perf_counter() - t0
    print(f"  {'total':<28s} {total:6.2f} s")
    st.times["total"] = total
    return st.times


def _compare_dirs(a: Path, b: Path) -> list[str]:
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    bad = sorted(str(p) + " (missing)" for p in files_a - files_b)
    bad += sorted(str(p) + " (not generated)" for p in files_b - files_a)
    bad += sorted(str(p) for p in files_a & files_b if not filecmp.cmp(a / p, b / p, shallow=False))
    return bad


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["system"]:  # python -m derive system FILE --out DIR: a user's own system
        from derive.systems.user import main as system_main

        return system_main(argv[1:])
    p = argparse.ArgumentParser(prog="python -m derive", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "generated")
    p.add_argument("--check", action="store_true")
    args = p.parse_args(argv)
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            generate(Path(tmp))
            bad = _compare_dirs(Path(tmp), ROOT / "generated")
        if bad:
            print("generated/ is stale; these files differ from a fresh `make generate`:",
                  file=sys.stderr)
            for b in bad:
                print(f"  generated/{b}", file=sys.stderr)
            return 1
        print("generated/ is up to date")
        return 0
    generate(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
