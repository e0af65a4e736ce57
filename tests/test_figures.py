"""Figures explain themselves: every saved figure names its axes with units and no code identifiers.

The labels are read back from the saved PNG files (crosschain's ``save`` records them in the PNG):
the figures the library writes, and the figures committed under docs/figures/ (written by the
make targets that measure them). The gallery's figures are checked by the documentation build
(docs/conf.py's image scraper, the same rule).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import crosschain
from crosschain import plots
from crosschain._plotting.style import label_problems, saved_labels
from crosschain.systems import RollingSphere

from conftest import ROOT

COMMITTED = sorted((ROOT / "docs" / "figures").glob("*.png"))


def test_the_rule_catches_what_it_is_for():
    """A label the rule must reject, and one it must accept, so the checks below can fail."""
    bad = [{"title": "", "xlabel": "noise sigma", "ylabel": "ultimate bound over the last T_TAIL", "legend": ["u_max"],
            "x_ticklabels": True, "y_ticklabels": True},
           {"title": "", "xlabel": "", "ylabel": r"$x_1$ [-]", "legend": [], "x_ticklabels": True,
            "y_ticklabels": True}]
    problems = label_problems(bad)
    assert any("T_TAIL" in p for p in problems) and any("'u_max'" in p for p in problems)
    assert any("'noise sigma' has no unit" in p for p in problems) and any("axes 1: no xlabel" in p for p in problems)
    good = [{"title": r"$u_{max} = 1$", "xlabel": r"noise $\sigma$ [-]", "ylabel": "mode changes", "legend": [],
             "x_ticklabels": True, "y_ticklabels": True},
            {"title": "", "xlabel": "", "ylabel": "t [s]", "legend": [], "x_ticklabels": False,
             "y_ticklabels": True}]
    assert label_problems(good) == []


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> list[Path]:
    """Every figure the library writes: a hybrid and a sampled run, the paper's figures, the sphere's plan."""
    out = tmp_path_factory.mktemp("figures")
    hybrid = crosschain.simulate(crosschain.PAPER_X0, alpha=1.0, gamma=math.pi)
    sampled = crosschain.simulate([0.3, -0.2, 0.1, 0.05, -0.4], method="sampled", dt=1e-2)
    paths = plots.paper_figures(hybrid, out / "paper", animation=False)
    plots.plot_trajectory(sampled, out / "sampled.png")
    paths.append(out / "sampled.png")
    paths.append(plots.summary_figure(hybrid, out / "summary.png"))
    ctrl, x, xs, us = crosschain.DigitalController(1e-2), np.array(crosschain.PAPER_X0), [], []
    while not ctrl.done:
        xs.append(x)
        us.append(ctrl(x))
        x = crosschain.flow_constant_input(x, us[-1], 1e-2)
    t = np.arange(len(xs) + 1) * 1e-2
    plots.plot_sampled_run(t, [*xs, x], us, reference=hybrid, tol=ctrl.tol, u_max=5.0, noise=1e-8,
                           path=out / "loop.png")
    paths.append(out / "loop.png")
    plan = crosschain.steer(RollingSphere(radius=1.0), [0.05, -0.04, 0.9950, 0.0998, 0, 0], [0, 0, 1, 0, 0, 0])
    plots.plot_steer(plan, path=out / "sphere.png")
    paths.append(out / "sphere.png")
    return paths


def test_library_figures_have_units_and_no_code_names(written):
    assert len(written) == 10  # Figs. 6-9, trajectory, loop, the sampled run, the summary, a user's loop, the sphere
    for path in written:
        labels = saved_labels(path)
        assert labels, f"{path.name}: no axes recorded"
        assert label_problems(labels) == [], f"{path.name}: {label_problems(labels)}"


def test_the_input_panel_says_how_the_input_was_held(written):
    """A hybrid run's input is not 'held from each sample'; a sampled run's is."""
    by_name = {p.name: saved_labels(p) for p in written}
    hybrid = [a["title"] for a in by_name["trajectory.png"] if "inputs" in a["title"]]
    sampled = [a["title"] for a in by_name["sampled.png"] if "inputs" in a["title"]]
    assert hybrid and "sample" not in hybrid[0]
    assert sampled and "held for each sample" in sampled[0]


@pytest.mark.parametrize("path", COMMITTED, ids=[p.name for p in COMMITTED])
def test_committed_figures_have_units_and_no_code_names(path):
    labels = saved_labels(path)  # KeyError: written without crosschain's save, so not checked
    assert label_problems(labels) == [], f"{path.name}: {label_problems(labels)}"


def test_a_sampled_run_of_the_wrong_shape_is_refused_by_name():
    t = np.arange(4) * 0.1
    with pytest.raises(ValueError, match=r"^x: expected shape"):
        plots.plot_sampled_run(t, np.zeros((3, 5)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"^u: expected shape"):
        plots.plot_sampled_run(t, np.zeros((4, 5)), np.zeros((2, 2)))
