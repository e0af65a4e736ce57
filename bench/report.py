"""The bench report: bench/results.json, the README table between the bench markers, target checks."""

from __future__ import annotations

import json
import math
import os
import platform
from pathlib import Path

import numpy as np

MARK_START, MARK_END = "<!-- bench:start -->", "<!-- bench:end -->"
HEADER = ("quantity", "result", "target", "vs baseline (same run)")


def machine() -> dict:
    import casadi

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info = {"nproc": os.cpu_count(), "cpu": cpu, "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__, "casadi": casadi.__version__,
            # other work on the machine inflates every absolute time; the ratios are what to compare
            "loadavg_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}
    try:
        import sympy

        info["sympy"] = sympy.__version__
    except ImportError:
        pass
    return info


def clean(v):
    """JSON-ready: nan/inf -> None, numpy scalars -> Python, tuples -> lists."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {str(k): clean(w) for k, w in v.items()}
    if isinstance(v, (list, tuple)):
        return [clean(w) for w in v]
    if isinstance(v, (np.floating, np.integer)):
        return clean(v.item())
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.ndarray):
        return clean(v.tolist())
    return v


def check_targets(res: dict, targets: dict) -> dict:
    """key -> {value, target, met} for every target whose key is in res."""
    out = {}
    for k, (op, target, unit, _what) in targets.items():
        v = res.get(k)
        if v is None:
            continue
        ok = v <= target if op == "<=" else v >= target
        out[k] = {"value": v, "target": f"{op} {target:g} {unit}", "met": bool(ok)}
    return out


def table(res: dict, sections) -> str:
    """The Markdown table: the rows of every section module, in registry order."""
    lines = ["| " + " | ".join(HEADER) + " |", "|---|---|---|---|"]
    for mod in sections:
        for row in mod.rows(res):
            lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def write_results(res: dict, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(clean(res), indent=1) + "\n", encoding="utf-8")


LAWS = (("paper_default", "(a) paper's law, default design (T max‖u‖)"),
        ("paper_fine", "(b) paper's law, `tune(objective=\"normalized\", search=\"fine\")` (T max‖u‖)"),
        ("unit_default", "(c) unit-input law, default design (T)"),
        ("unit_fine", "(d) unit-input law, `tune(..., search=\"fine\", unit_input=True)` (T)"))
LAWS_START, LAWS_END = "<!-- bench-laws:start -->", "<!-- bench-laws:end -->"


def laws_table(res: dict) -> str:
    """The distributions of T / T_opt at ‖u‖ <= 1 of the four laws (docs/performance.md), from results.json."""
    laws = res.get("t_ratio_opt_norm_laws")
    if not laws:
        return ""
    n = next(iter(laws.values()))["n"]
    lines = [f"| law (T ‖u‖-bound time / T_opt, ‖u‖ <= 1, {n} states) | min | median | p90 | max |",
             "|---|---|---|---|---|"]
    for key, name in LAWS:
        if key in laws:
            d = laws[key]
            lines.append(f"| {name} | {d['min']:.2f} | {d['median']:.2f} | {d['p90']:.2f} | {d['max']:.2f} |")
    return "\n".join(lines)


def update_readme(text: str, readme: Path, start: str | None = None, end: str | None = None) -> bool:
    """Replace the table between the bench markers (or start / end); False when the markers are missing."""
    start, end = start or MARK_START, end or MARK_END
    src = readme.read_text(encoding="utf-8") if readme.is_file() else ""
    i, j = src.find(start), src.find(end)
    if i < 0 or j < i:
        return False
    new = src[: i + len(start)] + "\n" + text + "\n" + src[j:]
    if new != src:
        readme.write_text(new, encoding="utf-8")
    return True
