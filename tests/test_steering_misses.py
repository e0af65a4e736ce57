"""Seeded pairs of ``make steer-sweep`` (seed 18) that missed, one test per mechanism, each replayed.

Every pair is drawn by tools/steer_sweep.py itself (``run_pair``: pair k of a set from
``default_rng([seed, set, k])``), steered, and replayed by DOP853 on the fields written in
tools/steer_regions.py; a row counts as reached only when the replay ends within tol.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from crosschain.systems import TwoTrailer
from crosschain.systems._landing import LAND_MARGIN, land_plan
from crosschain.systems._normal_form import normal_form_inputs

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # tools/ is not a package
import steer_regions
import steer_sweep

SWEEP_SEED, TOL = 18, 1e-8


def _row(set_name: str, k: int) -> dict:
    return steer_sweep.run_pair(steer_sweep.SweepConfig(set_name, k + 1, SWEEP_SEED, TOL, 1e-2, 10), k)


def _pair(set_name: str, k: int):
    spec = steer_regions.SETS[set_name]
    system = spec.system()
    return system, *spec.draw(np.random.default_rng([SWEEP_SEED, steer_regions.SET_INDEX[set_name], k]), system)


# Near a weak direction of the Hall frame (the trailers' regularity 2e-3-5e-3: a condition number ~1e3
# of the map onto (1)) the landed plan ends ~2e-11 from the goal in the chart, yet its error reads as a
# homogeneous size of ~4e-3 through the map, above the size before: the iteration was refused as not
# contracting and 200 waypoints crept by ~1e-8 each. The landing itself stalled at that rounding, above
# LAND_MARGIN tol = 1e-11, and was dropped although within tol.
@pytest.mark.parametrize(("set_name", "k"), [("trailer", 244), ("trailer", 996), ("trailer-small", 17),
                                             ("trailer-small", 167)])
def test_a_plan_that_lands_within_tol_is_taken_where_its_size_in_the_map_does_not_shrink(set_name, k):
    row = _row(set_name, k)
    assert row["reached"] and row["replay"] <= TOL  # DOP853 on independent fields
    assert row["moved"] > 1e-4  # the pair's start is not already at its goal
    assert row["kinds"] == {"local": 1}  # one landed iteration, not waypoints


def test_the_landing_keeps_its_nearest_rollout_within_tol_when_it_stalls_above_the_margin():
    system, q0, qt = _pair("trailer", 996)
    assert isinstance(system, TwoTrailer)
    from crosschain.systems._iteration import error_state, map_at

    h, v = normal_form_inputs(error_state(system, map_at(system, qt), q0, qt, TOL), 1e-2)
    landing = land_plan(system, q0, qt, h, v, tol=TOL)
    assert landing is not None
    dist = system.distance(landing.states[-1], qt)
    # the stall: Gauss-Newton on the model's Jacobian stops improving at its rounding, between the margin and tol
    assert LAND_MARGIN * TOL < dist <= TOL


# The landed plan of a non-contracting iteration was refused for its length (1.26 x the seed, above
# LONGER_MAX): near Sigma the least-change steps lengthen the plan; it ends within tol and keeps the
# path's regularity floor, and a longer plan that lands beats waypoints that barely move.
def test_a_non_contracting_plan_may_land_longer_than_its_seed():
    row = _row("trailer-small", 977)
    assert row["reached"] and row["replay"] <= TOL and row["moved"] > 1e-4
    assert row["kinds"] == {"local": 1}


# Gauss-Newton steps of the landing overshot where the model's Jacobian has a singular value ~1e-9
# (the end error rose 6e-7 -> 2e-5) and the landing gave up; halving the step lands the seed's plan.
@pytest.mark.parametrize("k", [12, 67, 558])
def test_a_landing_step_that_overshoots_is_halved(k):
    row = _row("trailer-small", k)
    assert row["reached"] and row["replay"] <= TOL and row["moved"] > 1e-4
    assert row["kinds"] == {"local": 1}


# Far Monge pairs: waypoints along the straight chart path, whose error is mostly of weight 3, cover a
# chart distance ~(reach / 2)^3 each; from q ~ -0.4 a plan of size > 0.55 loops into Monge's singular set
# q = -1 and was refused, so the reach stayed ~0.4 and 200 waypoints did not arrive. Under the input
# scaling (1/2, 2) the loop along q shrinks: 3 waypoints.
def test_a_plan_refused_for_leaving_the_regular_set_is_tried_under_an_input_scaling():
    row = _row("monge", 932)
    assert row["reached"] and row["replay"] <= TOL and row["moved"] > 0.5
    assert row["kinds"]["waypoint"] <= 10


# A waypoint iteration whose plan lands within tol of the waypoint reads, through the waypoint's
# ill-conditioned map, as contracting by less than 0.8 and was refused: near Sigma every waypoint was,
# and the plan stopped ("no waypoint ... does") or crept; a landed waypoint has arrived.
@pytest.mark.parametrize("k", [435, 973])
def test_a_waypoint_reached_within_tol_is_taken_whatever_its_size_reads(k):
    row = _row("trailer-small", k)
    assert row["reached"] and row["replay"] <= TOL and row["moved"] > 1e-4
    assert 1 <= row["kinds"].get("waypoint", 0) <= 10 and row["kinds"]["local"] == 1


def test_the_sweep_tool_reproduces_single_pairs(tmp_path, capsys):
    out = tmp_path / "pairs.json"
    assert steer_sweep.main(["--sets", "trailer-small", "--pairs", "17", "973", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("trailer-small 17: reached") and lines[1].startswith("trailer-small 973: reached")
    rows = json.loads(out.read_text())["sets"]["trailer-small"]["rows"]
    # the pairs are the sweep's own: pair k from default_rng([seed, set, k])
    assert [r["k"] for r in rows] == [17, 973] and rows[1]["q0"] == _pair("trailer-small", 973)[1].tolist()
    with pytest.raises(SystemExit):  # a subset writes no table
        steer_sweep.main(["--sets", "monge", "--pairs", "1", "--doc", str(tmp_path / "page.md")])
