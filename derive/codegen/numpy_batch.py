"""The NumPy backend: every Spec as a function vectorised over a leading batch axis (generated/numpy_kernels.py).

One naming scheme for every backend: ``crosschain_<quantity>[_g0|_gpi]``, the suffix naming
gamma (43) where the quantity depends on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar

from sympy.printing.numpy import NumPyPrinter

from derive.codegen.printing import (
    Folds,
    emitter_path,
    header,
    power_as_product,
    python_all,
    python_constants,
    python_parameters,
    straight_line,
    three_halves,
    walrus,
    write_text,
)
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)
FILE = "numpy_kernels.py"


class NumPyBatchPrinter(Folds, NumPyPrinter):
    """NumPy printer whose Min/Max/And/Or broadcast scalars against batches (binary ufuncs:
    ``logical_and.reduce`` stacks its operands and fails on a scalar beside an array)."""

    FOLDS: ClassVar[dict[str, str]] = {"Min": "numpy.minimum", "Max": "numpy.maximum", "And": "numpy.logical_and",
                                       "Or": "numpy.logical_or"}
    _print_And = _print_Or = Folds.fold_call
    _n_tmp = 0

    def _tmp(self) -> str:
        self._n_tmp += 1
        return f"_p{self._n_tmp}"

    def _print_Pow(self, expr, rational=False):
        # x**2 stays numpy's square (x*x already); 3 <= n as products (derive.codegen.printing)
        product = power_as_product(expr, walrus(self), lowest=3)
        if product is not None:
            return product
        frac = three_halves(expr, walrus(self, symbols_inline=False), "numpy.sqrt", "1")
        return frac if frac is not None else super()._print_Pow(expr, rational)


def _docstring(spec: Spec) -> list[str]:
    doc = [f'    """{spec.summary}', "", *python_parameters(spec, lambda n: f"array_like, shape (..., {n})",
                                                          "float or array_like, broadcast against the batch")]
    shape = ", ".join(str(n) for n in spec.out_shape)
    return [*doc, "", "    Returns", "    -------", f"    numpy.ndarray, shape (...{', ' if shape else ''}{shape})",
            f"        {spec.out_doc}", '    """']


def _body(spec: Spec, printer: NumPyBatchPrinter) -> list[str]:
    body = []
    for a in spec.args:
        body.append(f"{a.name} = numpy.asarray({a.name}, dtype=float)")
        if a.vector:
            body += [f"{s} = {a.name}[..., {k}]" for k, s in enumerate(a.symbols)]
        elif a.symbols[0].name != a.name:
            body.append(f"{a.symbols[0]} = {a.name}")
    prog = straight_line(spec)
    for step in prog.steps:
        body += [f"{sym} = {printer.doprint(expr)}" for sym, expr in step.temps]
        body.append(f"{step.symbol} = {printer.doprint(step.value)}")
    body += [f"{sym} = {printer.doprint(expr)}" for sym, expr in prog.temps]
    ref = " + ".join(f"0.0 * {a.symbols[0]}" for a in spec.args)
    outs_src = ", ".join(printer.doprint(e) for e in prog.outputs)
    body.append(f"_out = numpy.broadcast_arrays({outs_src}, {ref})[:-1]")
    if spec.out_shape:
        body.append(f"return numpy.stack(_out, axis=-1).reshape(_out[0].shape + {spec.out_shape!r})")
    else:
        body.append("return numpy.asarray(_out[0], dtype=float)")
    return body


def numpy_source(spec: Spec) -> str:
    """Source of one NumPy function, vectorised over a leading batch axis."""
    spec.check_free_symbols()
    argnames = ", ".join(a.name for a in spec.args)
    lines = [f"def {spec.name}({argnames}):", *_docstring(spec)]
    if spec.numpy_slice_of is not None:
        name, start, stop = spec.numpy_slice_of
        lines.append(f"    return numpy.array({name}({argnames})[..., {start}:{stop}])")
        return "\n".join(lines) + "\n"
    printer = NumPyBatchPrinter({"fully_qualified_modules": True, "allow_unknown_functions": False})
    body = _body(spec, printer)
    indent = "    "
    if spec.singular:
        lines.append(f"{indent}# singular branches are evaluated and discarded by numpy.select")
        lines.append(f'{indent}with numpy.errstate(divide="ignore", invalid="ignore"):')
        indent = "        "
    lines += [indent + b for b in body]
    return "\n".join(lines) + "\n"


def emit(out: Path, specs: Sequence[Spec], *, constants: dict | None = None) -> list[Path]:
    """generated/numpy_kernels.py: every function of specs, in order, with a provenance header.

    constants: name -> (value, comment), module-level tuples the runtime reads instead of
    keeping its own copy (e.g. the order of the law's outputs).
    """
    parts = [header(EMITTER), '"""Generated NumPy kernels of the cross-chained system."""', "",
             "import numpy", "", python_all(specs), "", *python_constants(constants or {})]
    for s in specs:
        parts += ["", numpy_source(s)]
    return [write_text(out / FILE, "\n".join(parts))]


__all__ = ["EMITTER", "FILE", "NumPyBatchPrinter", "emit", "numpy_source"]
