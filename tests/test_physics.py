"""The MuJoCo ball-plate (crosschain.physics): the model MuJoCo builds, and crosschain.Steering against it.

MuJoCo is a plant no one here wrote: soft contacts that compress (the ball rolls on a shorter radius
than its own), a plate driven through velocity servos, friction that resists spin. The feedback
must reach the target in MuJoCo's own state within a stated number of segments.
"""

from __future__ import annotations

import numpy as np
import pytest

import crosschain
from crosschain.physics import BallPlate, BallPlateModel, run_closed_loop
from crosschain.systems import RollingSphere, quat_conj, quat_mul, rotation_angle

RADIUS = 0.05
TARGET = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def plant():
    return BallPlate()


def test_the_mjcf_is_what_the_parameters_say(plant):
    m = plant.mj_model
    assert m.opt.timestep == pytest.approx(1e-3)
    ball = m.geom("ball")
    assert ball.size[0] == pytest.approx(RADIUS) and ball.condim[0] == 6
    assert m.body("ball").mass[0] == pytest.approx(0.1) and m.body("plate").mass[0] == pytest.approx(0.5)
    assert tuple(ball.friction) == pytest.approx((1.0, 0.005, 1e-5))
    assert tuple(ball.solref) == pytest.approx((0.005, 1.0))
    assert m.nu == 2 and tuple(m.actuator_gainprm[:, 0]) == pytest.approx((200.0, 200.0))
    # the plate rests on the ball under its weight: the contacts compress by ~1e-4 of a radius-scale
    assert 1e-5 < plant.penetration < 1e-3


def test_a_straight_roll_is_rolling_not_slipping_nor_spinning(plant):
    plant.reset(TARGET)
    plant.apply([0.0, 2.0], [[0.05, 0.0]])  # 0.1 m along x: 2 rad of rolling about y
    q = plant.state()
    assert q[0] == pytest.approx(0.1, rel=1e-5)  # the centre at half the plate: the servo and no slip
    assert abs(q[1]) < 1e-9
    axis = q[3:] / np.linalg.norm(q[3:])
    assert abs(axis[1]) == pytest.approx(1.0, abs=1e-9)  # about y only: no spin about the vertical
    rate = rotation_angle(q[2:]) / (q[0] / RADIUS)
    # faster than the kinematic rate (the compressed contacts: a shorter effective radius), by less than 1 %
    assert 1.0005 < rate < 1.01


def test_the_open_loop_plan_misses_in_mujoco(plant):
    # what makes a feedback necessary: the exact-model plan ends far from its 1e-8 in MuJoCo
    q0 = [0.1, -0.15, 0.5, 0.5, 0.5, 0.5]
    res = crosschain.steer(RollingSphere(radius=RADIUS), q0, TARGET)
    assert res.reached
    plant.reset(q0)
    plant.apply(res.t, res.u)
    assert max(RollingSphere(radius=RADIUS).errors(plant.state(), TARGET)) > 1e-3


@pytest.mark.parametrize("factor", [1.05, 0.95])
def test_the_feedback_reaches_1e_4_in_mujoco_with_the_radius_off_by_5_percent(plant, factor):
    q0 = [0.12, 0.08, 0.6, -0.4, 0.6, 0.34]
    q0 = np.concatenate([q0[:2], np.array(q0[2:]) / np.linalg.norm(q0[2:])])
    ctl = crosschain.Steering(RollingSphere(radius=RADIUS * factor), TARGET, tol=1e-6, max_segments=12)
    run = run_closed_loop(ctl, plant, q0, segments=14)
    # within 1e-4 (position / radius, rad) of MuJoCo's state by segment 10 and staying there to the end
    # (the sweep: 6-8 segments on +-5 %); the feedback's own tol 1e-6 reached too
    k = run.settled_within(1e-4)
    assert k is not None and k <= 10
    assert run.errors[-1] <= 1e-6
    # the effective radius: the ball's own, shortened by the contacts (the straight roll's rate, ~1.0016)
    assert RADIUS / 1.01 < ctl.estimate["radius"] < RADIUS / 1.0005


def test_retiming_keeps_the_path(plant):
    # the same path run at two speeds ends at the same place (a driftless path run slower is the same path)
    t, u = [0.0, 0.01, 0.02], [[1.0, 0.0], [0.0, -1.0]]  # 1 cm each way at 1 m/s: re-timed to 50 mm/s
    assert plant.duration(t, u) == pytest.approx(max(plant.min_duration, 0.02 * 1.0 / plant.max_speed))
    plant.reset(TARGET)
    plant.apply(t, u)
    fast = plant.state()
    slow = BallPlate(max_speed=0.01, min_duration=4.0)
    slow.reset(TARGET)
    slow.apply(t, u)
    assert np.allclose(fast[:2], [0.01, -0.01], atol=1e-7)
    assert np.allclose(fast[:2], slow.state()[:2], atol=1e-7)
    assert rotation_angle(quat_mul(fast[2:], quat_conj(slow.state()[2:]))) < 1e-5


@pytest.mark.parametrize(("kwargs", "name"), [({"radius": -1.0}, "radius"), ({"solref": (0.001, 1.0)}, "solref"),
                                              ({"friction": (1.0, 0.005)}, "friction")])
def test_bad_model_parameters_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BallPlateModel(**kwargs)


def test_bad_plant_input_names_itself(plant):
    with pytest.raises(ValueError, match="q"):
        plant.reset([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="t"):
        plant.apply([0.0, 1.0, 0.5], [[0.0, 0.0], [0.0, 0.0]])


def test_cli_steers_the_mujoco_ball(capsys):
    import json

    from crosschain import cli

    status = cli.main(["sphere", "--plant", "mujoco", "--radius", "0.05", "--q0", "0.1,-0.05,0.8,0,0.6,0",
                       "--tol", "1e-4", "--json"])
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert status == 0 and err == ""
    # MuJoCo's own state within tol, in at most 8 segments (4 measured from this start)
    assert summary["reached"] and summary["errors"][-1] <= 1e-4 and summary["segments"] <= 8
    assert summary["errors"][0] > 1.0  # it started far: a state that did not move never passes


def test_cli_bad_noise_is_one_line_exit_2(capsys):
    from crosschain import cli

    status = cli.main(["sphere", "--plant", "mujoco", "--q0", "0.1,0,1,0,0,0", "--noise", "-1"])
    _, err = capsys.readouterr()
    assert status == 2 and len(err.strip().splitlines()) == 1 and "noise" in err
