"""The paper check as files: generated/paper_check.json (for machines) and generated/ERRATA.md (for people).

The rows come from derive/paper/verify.py (one per checked equation: eq, status "holds" or "erratum",
printed, derived, note); this module only writes them.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from derive.codegen.printing import emitter_path, header, write_text
from derive.codegen.spec import Spec

EMITTER = emitter_path(__name__)


def errata_markdown(rows: Sequence[Mapping[str, str]]) -> str:
    """ERRATA.md: every erratum (printed, derived, why), then the table of the rows that hold."""
    n_err = sum(r["status"] == "erratum" for r in rows)
    lines = [header(EMITTER, "<!--"), "# Errata: the paper as printed versus as derived", "",
             f"{len(rows)} checks, {len(rows) - n_err} hold, {n_err} errata. "
             "Each erratum gives the printed formula, the derived (corrected) one that the runtime "
             "uses, and the reason. The machine-readable table is `paper_check.json`.", ""]
    for r in rows:
        if r["status"] == "erratum":
            lines += [f"## {r['eq']}", "", f"- printed: `{r['printed']}`", f"- derived: `{r['derived']}`",
                      f"- why: {r['note']}", ""]
    lines += ["## Rows that hold", "", "| eq | derived | note |", "|---|---|---|"]
    lines += [f"| {r['eq']} | `{r['derived']}` | {r['note']} |" for r in rows if r["status"] == "holds"]
    return "\n".join(lines) + "\n"


def emit(out: Path, specs: Sequence[Spec] = (), *, rows: Sequence[Mapping[str, str]]) -> list[Path]:
    """generated/paper_check.json (a bare list of rows: its provenance is in MANIFEST.json) and ERRATA.md."""
    data = json.dumps(list(rows), indent=2, ensure_ascii=False) + "\n"
    return [write_text(out / "paper_check.json", data), write_text(out / "ERRATA.md", errata_markdown(rows))]


__all__ = ["EMITTER", "emit", "errata_markdown"]
