"""generated/systems/check.json: every machine derived from its constraints against its quoted form.

The rows are written by make generate (derive/systems/report.py) and kept byte-identical by
make check-generated; here they are held to what the issue and the literature note claim: every
row holds except the one recorded difference (Monge's singular set, which the issue does not name).
"""

from __future__ import annotations

import json
from pathlib import Path

ROWS = json.loads((Path(__file__).resolve().parent.parent / "generated" / "systems" / "check.json").read_text())


def test_every_row_holds_but_the_recorded_difference():
    differs = [(r["system"], r["item"]) for r in ROWS if r["status"] != "holds"]
    assert differs == [("monge", "singular set (det of the Hall frame)")]
    assert {r["status"] for r in ROWS} <= {"holds", "differs"}


def test_each_machine_is_checked_on_fields_determinant_and_growth():
    items = {}
    for r in ROWS:
        items.setdefault(r["system"], []).append(r["item"])
    for system in ("snake", "trailer", "monge"):
        assert {"field g1", "field g2"} <= set(items[system])
    for system in ("snake", "trailer", "body"):
        assert any("det of the Hall frame" in i for i in items[system])
    for system in ("snake", "trailer"):
        assert any(i.startswith("growth off") for i in items[system])
        assert any("growth" in i and ("D = 0" in i or "aligned" in i) for i in items[system])
    assert any("rolling sphere" in i for i in items["body"])
    assert set(items) == {"snake", "trailer", "body", "monge", "sphere"}


def test_the_singular_growth_is_2_3_4_5():
    singular = [r for r in ROWS if ("on D = 0" in r["item"] or "aligned configuration (" in r["item"]
                                    or r["item"] == "growth at q = -1")]
    assert len(singular) == 4 and all(r["derived"] == "(2, 3, 4, 5)" for r in singular)
