"""The C batch driver of CasADi's C (generated/c/crosschain_batch.c, from templates/crosschain_batch.c):
any function of crosschain.c on n states in one call, for the compiled backend (crosschain._backends.build)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from derive.codegen.printing import emitter_path, header, template, write_text
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)
FILE = "crosschain_batch.c"


def emit(out: Path, specs: Sequence[Spec] = ()) -> list[Path]:
    """generated/c/crosschain_batch.c (specs: unused; the driver takes any function by pointer)."""
    return [write_text(out / "c" / FILE, header(EMITTER, "/*") + template(FILE))]


__all__ = ["EMITTER", "FILE", "emit"]
