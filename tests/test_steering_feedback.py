"""crosschain.Steering against kinematic plants that differ from its model (radius, input gains, noise).

The plant is the sphere's exact kinematics with its own radius and actuator gains: what the feedback
sees is what the plant did, never the plan's prediction, so a feedback that relied on its model
would stop short of the target here.
"""

from __future__ import annotations

import doctest
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import crosschain
import crosschain.systems as cs
from crosschain.physics import KinematicPlant, run_closed_loop
from crosschain.systems import RollingSphere
from crosschain.systems._estimate import end_state, with_params

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # tools/ is not a package
import steer_regions as regions  # the steering sweeps' regions: the pairs of the physics sweep

TARGET = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]


def starts(n: int, seed: int) -> np.ndarray:
    """Contact point in the disc of 5 radii, orientation uniform on SO(3) (radius 1)."""
    rng = np.random.default_rng(seed)
    r, a = 5 * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
    quat = rng.normal(size=(n, 4))
    return np.column_stack([r * np.cos(a), r * np.sin(a), quat / np.linalg.norm(quat, axis=1, keepdims=True)])


@pytest.mark.parametrize("q0", starts(2, 7), ids=["start0", "start1"])
def test_reaches_tol_on_a_plant_with_another_radius_and_gains(q0):
    # the plant rolls on a 5 % smaller radius, its actuators deliver 1.04 and 0.97 of the command
    plant = KinematicPlant(RollingSphere(radius=0.95), gains=(1.04, 0.97))
    ctl = crosschain.Steering(RollingSphere(radius=1.0), TARGET, tol=1e-8)
    run = run_closed_loop(ctl, plant, q0, segments=15, stop_when_done=True)
    # 15 segments: 8-11 measured on these starts (the global phase twice, then superlinear local ones)
    assert ctl.status == "reached"
    assert run.errors[-1] <= 1e-8  # the plant's true state, not the feedback's belief
    assert run.planned <= 15
    # the first segment (the global phase, rolls of ~10 rad) identifies radius and gains to ~1e-9;
    # 1e-6 leaves margin for the local segments' smaller information
    assert ctl.estimate["radius"] == pytest.approx(0.95, rel=1e-6)
    assert ctl.estimate["gain_u1"] == pytest.approx(1.04, rel=1e-6)
    assert ctl.estimate["gain_u2"] == pytest.approx(0.97, rel=1e-6)
    ctl.reset()  # forgets the plant: the estimate back to the model's values
    assert ctl.estimate == {"radius": 1.0, "gain_u1": 1.0, "gain_u2": 1.0} and not ctl.done


def test_without_the_estimate_a_radius_error_eps_contracts_by_about_3_eps():
    # the weight-3 coordinates of the error scale like (1 + eps)^3 under the wrong length scale: a
    # re-planned local segment leaves ~3 eps of the error (eps = 5 %: 1.05^3 - 1 = 0.158)
    plant = KinematicPlant(RollingSphere(radius=1.0 / 1.05))
    ctl = crosschain.Steering(RollingSphere(radius=1.0), TARGET, tol=1e-7, estimate=(), gains=False)
    run = run_closed_loop(ctl, plant, starts(1, 3)[0], segments=30, stop_when_done=True)
    assert ctl.status == "reached"
    local = [k for k, kind in enumerate(run.kinds) if kind == "local"]
    ratios = run.errors[1:][local] / run.errors[:-1][local]
    mid = ratios[(run.errors[:-1][local] < 1e-2) & (run.errors[:-1][local] > 1e-6)]
    # the median over the middle segments; 0.08-0.3: the approximation's own contraction adds to 3 eps
    assert len(mid) >= 3
    assert 0.08 <= np.median(mid) <= 0.3
    # and the estimate (default) needs fewer segments for the same plant and start
    est = crosschain.Steering(RollingSphere(radius=1.0), TARGET, tol=1e-7)
    run_est = run_closed_loop(est, plant, starts(1, 3)[0], segments=30, stop_when_done=True)
    assert est.status == "reached" and run_est.planned < run.planned


def test_noise_leaves_a_floor_and_the_loop_ends_stalled():
    plant = KinematicPlant(RollingSphere(radius=1.0))
    ctl = crosschain.Steering(RollingSphere(radius=1.0), TARGET, tol=1e-9, patience=4, max_segments=30)
    rng = np.random.default_rng(5)
    run = run_closed_loop(ctl, plant, starts(1, 11)[0], segments=30, noise=1e-5, rng=rng, stop_when_done=True)
    # noise 1e-5 on every measurement: tol 1e-9 is out of reach, the loop must say so and stop
    assert ctl.done and ctl.status == "stalled"
    assert "floor" in ctl.reason
    assert run.planned < 30
    # the floor is a few noise stds (the plan from a noisy state moves the true state by the noise)
    assert 1e-6 < run.floor < 1e-4


def test_a_plant_that_does_not_move_never_passes():
    class Stuck:
        def __init__(self):
            self.q = None

        def reset(self, q):
            self.q = np.asarray(q, float)

        def state(self):
            return self.q.copy()

        def apply(self, t, u):
            return 0.0

    ctl = crosschain.Steering(RollingSphere(radius=1.0), TARGET, patience=3)
    run = run_closed_loop(ctl, Stuck(), [0.5, 0.0, 1.0, 0.0, 0.0, 0.0], segments=50)
    assert ctl.status in ("stalled", "max_segments") and ctl.done
    assert run.planned <= 4  # patience 3: the 4th measurement shows no progress
    assert run.errors[-1] == pytest.approx(0.5)


def test_while_not_done_ends_and_the_segment_bound_holds():
    ctl = crosschain.Steering(RollingSphere(radius=1.0), TARGET, max_segments=2, patience=50, estimate=())
    plant = KinematicPlant(RollingSphere(radius=0.8))
    plant.reset(starts(1, 2)[0])
    calls = 0
    while not ctl.done:
        t, u = ctl.next(plant.state())
        plant.apply(t, u)
        calls += 1
        assert calls <= 3
    assert ctl.status == "max_segments" and len(ctl.segments) == 2
    t, u = ctl.next(plant.state())  # terminal: an empty segment, not a third plan
    assert t.tolist() == [0.0] and u.shape == (0, 2)
    ctl.reset()
    assert not ctl.done and ctl.errors == [] and ctl.segments == []


def test_segments_are_piecewise_constant_from_zero():
    ctl = crosschain.Steering(RollingSphere(radius=2.0), TARGET)
    t, u = ctl.next([1.0, 2.0, 0.9, 0.1, 0.3, 0.3 / 1.0])
    assert t[0] == 0.0 and np.all(np.diff(t) >= 0) and u.shape == (len(t) - 1, 2)
    assert ctl.segments[0].kind in ("global", "local") and ctl.errors[0] > 0.1


def test_sphere_end_state_is_the_rollout():
    rng = np.random.default_rng(1)
    ball = RollingSphere(radius=0.7)
    q0 = np.concatenate([[0.3, -0.1], starts(1, 4)[0, 2:]])
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0, 0.5, 301))])
    u = rng.normal(size=(301, 2))
    u[::5] = 0.0
    # 301 holds, products reduced in pairs: rounding ~1e-16 per product, ~1e-14 on the quaternion
    assert np.max(np.abs(end_state(ball, q0, t, u) - ball.rollout(q0, t, u)[-1])) < 1e-12


@pytest.mark.parametrize(("kwargs", "name"), [({"dt": -1.0}, "dt"), ({"dt": 1.0}, "dt"), ({"tol": 0.0}, "tol"),
                                              ({"strategy": "fastest"}, "strategy"), ({"patience": 0}, "patience"),
                                              ({"max_segments": 0}, "max_segments"),
                                              ({"estimate": ("length",)}, "estimate")])
def test_bad_arguments_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=name):
        crosschain.Steering(RollingSphere(radius=1.0), TARGET, **kwargs)


def test_not_a_system_is_refused():
    with pytest.raises(ValueError, match="system"):
        crosschain.Steering("sphere", TARGET)


def test_bad_measurement_names_itself():
    ctl = crosschain.Steering(RollingSphere(radius=1.0), TARGET)
    with pytest.raises(ValueError, match="q_measured"):
        ctl.next([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="q_target"):
        crosschain.Steering(RollingSphere(radius=1.0), [0.0, 0.0, 1.0])


def test_docstring_example_runs():
    import crosschain.systems._feedback as module

    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0 and result.failed == 0


def test_the_physics_page_runs_as_written():
    # every Python block of docs/physics.md, in order (they print what the page says they print)
    page = Path(__file__).resolve().parent.parent / "docs" / "physics.md"
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
    assert blocks
    ns: dict = {}
    for block in blocks:
        exec(compile(block, str(page), "exec"), ns)
    assert ns["ctl"].status == "reached"


# Every built-in against its own kinematics with each parameter off by 5 % (seeded signs) and input
# gains uniform in [0.9, 1.1]: (planner, the region's pair draw, segments allowed). The pairs are drawn
# from the steering sweeps' regions (tools/steer_regions.py); the snakes start 2e-3 from the target
# (a fifth of the sweep's box: their waypoint phase is what costs). Segments allowed: those measured on
# these seeded pairs plus a third (snake 10, unequal 10, trailer 7, body 12, Monge 28 (23 waypoints), sphere 6).
BUILT_INS = {
    "sphere": (lambda: cs.RollingSphere(radius=1.0), regions._sphere_pair, 8),
    "body": (lambda: cs.MomentumWheelBody(), regions._body_pair, 16),
    "monge": (lambda: cs.MongeSystem(), regions._monge_pair, 37),
    "snake": (lambda: cs.ThreeLinkSnake(h0=0.5, h1=0.5, h2=0.5), regions._perturbed(2e-3)(regions._snake_target), 14),
    "snake-unequal": (lambda: cs.ThreeLinkSnake(h0=0.5, h1=1.0, h2=0.8),
                      regions._perturbed(2e-3)(regions._snake_target), 14),
    "trailer": (lambda: cs.TwoTrailer(d0=0.3, l1=1.0, d1=0.3, l2=1.0),
                regions._local(0.1, 0.5)(regions._trailer_target(0.005)), 10),
}
@pytest.mark.parametrize("name", list(BUILT_INS))
def test_every_built_in_reaches_tol_on_a_perturbed_plant(name):
    make, draw, allowed = BUILT_INS[name]
    planner = make()
    rng = np.random.default_rng([1, len(name)])
    q0, qt = draw(rng, planner)
    signs = rng.choice([-1.0, 1.0], size=len(planner.params))
    off = {k: v * (1 + 0.05 * sg) for (k, v), sg in zip(planner.params.items(), signs, strict=True)}
    true = with_params(planner, off)
    gains = tuple(1.0 + rng.uniform(-0.1, 0.1, 2))
    # tol 1e-7: two decades above the grid's floor (dt = 1e-2, refined near the target: ~1e-9 here)
    ctl = crosschain.Steering(planner, qt, tol=1e-7, max_segments=allowed)
    run = run_closed_loop(ctl, KinematicPlant(true, gains), q0, segments=allowed + 1, stop_when_done=True)
    assert ctl.status == "reached", ctl.reason
    assert run.errors[-1] <= 1e-7 and run.planned <= allowed  # the plant's true state
    assert run.errors[0] > 1e3 * run.errors[-1]  # it moved: from 2e-3 (snakes) or more
