"""A measured table written into its documentation page, between the page's markers.

The tools that measure (``make digital-sweep``, ``make montecarlo``, ``make reach-time-1e6``,
``tools/clients.py``, ``tools/montecarlo_scaling.py``) write what they measured between
``<!-- name: begin -->`` and ``<!-- name: end -->`` of the page, so that the page shows the
numbers of the last run and no other copy of them.
"""

from __future__ import annotations

from pathlib import Path


def write_between(doc: Path, name: str, text: str) -> None:
    """Replace what lies between doc's markers ``<!-- name: begin -->`` / ``<!-- name: end -->`` by text."""
    begin, end = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    src = Path(doc).read_text()
    if begin not in src or end not in src:
        raise SystemExit(f"{doc}: markers {begin} / {end} not found")
    pre, rest = src.split(begin, 1)
    Path(doc).write_text(f"{pre}{begin}\n{text}\n{end}{rest.split(end, 1)[1]}")
