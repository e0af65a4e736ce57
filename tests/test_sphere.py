"""The rolling sphere steered through (1): every plan is replayed on an independent model.

The replay model (tools/sphere_sweep.py, which make sphere-sweep runs on the same model) shares no code
with crosschain: rotation matrices (not quaternions), Rodrigues' formula for each constant-input segment
(a rotation about the horizontal axis (-u2, u1, 0) by |u| h / rho) and a straight translation h u.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import crosschain
from crosschain.systems import RollingSphere

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # tools/ is not a package
import sphere_sweep
from sphere_sweep import random_state, replay, rotation_angle, rotation_matrix

SEED = 20261216


def _check(res, ball, q0, qt, tol):
    p, R = replay(q0, res.t, res.u, ball.radius)
    assert res.reached
    # the replay must agree: position within tol * rho, angle of R R_t^T within tol
    assert np.linalg.norm(p - qt[:2]) <= tol * ball.radius
    assert rotation_angle(R @ rotation_matrix(qt[2:]).T) <= tol
    assert res.t.shape == (len(res.u) + 1,) and res.u.shape[1:] == (2,) and np.all(np.diff(res.t) > 0)
    assert res.q.shape == (len(res.t), 6)


def test_seeded_random_states_to_identity_replayed_independently():
    rng = np.random.default_rng(SEED)
    ball = RollingSphere(radius=1.0)
    qt = np.array([0, 0, 1, 0, 0, 0.0])
    for _ in range(6):
        q0 = random_state(rng, 5.0)
        res = crosschain.steer(ball, q0, qt, tol=1e-8)
        _check(res, ball, q0, qt, 1e-8)
        assert res.errors[0, 0] > 1e-3 or res.errors[0, 1] > 1e-3  # the state did move


def test_random_pairs_with_another_radius():
    rng = np.random.default_rng(SEED + 1)
    ball = RollingSphere(radius=0.37)
    for _ in range(3):
        q0, qt = random_state(rng, 5 * 0.37), random_state(rng, 5 * 0.37)
        _check(crosschain.steer(ball, q0, qt), ball, q0, qt, 1e-8)


def test_near_target_the_local_iteration_alone_contracts_superlinearly():
    # small errors: no global phase; the homogeneous size of the error in (1) shrinks every
    # iteration and faster at the end (approximation error of order >= 0: size^(4/3) near 0)
    rng = np.random.default_rng(SEED + 2)
    ball = RollingSphere()
    qt = np.array([0.3, -0.2, 1, 0, 0, 0.0])
    for _ in range(3):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        a = 0.1
        q0 = np.concatenate([qt[:2] + rng.uniform(-0.03, 0.03, 2), [math.cos(a / 2)], math.sin(a / 2) * axis])
        res = crosschain.steer(ball, q0, qt)
        _check(res, ball, q0, qt, 1e-8)
        assert set(res.phases) == {"local"} and res.iterations >= 3
        ratios = res.contraction
        assert np.all(ratios < 1.0)
        assert ratios[-1] < ratios[0]


def test_flow_is_the_generated_kinematics():
    # central difference of the exact flow against q_dot from the generated kernel
    rng = np.random.default_rng(SEED + 3)
    ball = RollingSphere(radius=0.8)
    for _ in range(5):
        q = random_state(rng, 2.0)
        u = rng.uniform(-1, 1, 2)
        h = 1e-5
        fd = (ball.flow(q, u, h) - ball.flow(q, u, -h)) / (2 * h)
        # truncation error of the central difference: O(h^2 |u|^3 / rho^2) ~ 1e-10
        np.testing.assert_allclose(fd, ball.rhs(q, u), atol=1e-8)


def test_normal_form_coordinates_round_trip_numerically():
    from crosschain._generated.numpy_kernels import crosschain_sphere_from_x, crosschain_sphere_to_x

    rng = np.random.default_rng(SEED + 4)
    s = rng.uniform(-1, 1, (50, 5))
    # polynomials of degree <= 3 with O(10) coefficients: rounding ~1e-13
    np.testing.assert_allclose(crosschain_sphere_from_x(crosschain_sphere_to_x(s)), s, atol=1e-12)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"q0": [0, 0, 1, 0, 0, 0.1]}, "q0: the quaternion"),
    ({"q_target": [0, 0, 2, 0, 0, 0]}, "q_target: the quaternion"),
    ({"q0": [0, 0, 1, 0, 0]}, "q0: expected shape"),
    ({"q0": [[0, 0, 1, 0, 0, 0]] * 2}, "q0: expected one state"),
    ({"q0": [math.nan, 0, 1, 0, 0, 0]}, "q0: contains NaN"),
    ({"dt": 0.0}, "dt"),
    ({"tol": -1e-8}, "tol"),
])
def test_bad_input_names_the_argument(kwargs, match):
    args = {"q0": [1, 0, 1, 0, 0, 0], "q_target": [0, 0, 1, 0, 0, 0]}
    extra = {k: v for k, v in kwargs.items() if k not in args}
    args.update({k: v for k, v in kwargs.items() if k in args})
    with pytest.raises(ValueError, match=match):
        crosschain.steer(RollingSphere(), args["q0"], args["q_target"], **extra)


@pytest.mark.parametrize("rho", [0.0, -1.0, math.inf, "1"])
def test_bad_radius(rho):
    with pytest.raises(ValueError, match="radius"):
        RollingSphere(radius=rho)


def test_system_must_be_a_sphere():
    with pytest.raises(ValueError, match="system"):
        crosschain.steer("ball", [0, 0, 1, 0, 0, 0], [0, 0, 1, 0, 0, 0])


def test_cli_json_and_bad_input():
    cmd = [sys.executable, "-m", "crosschain", "sphere", "--q0", "-0.4,0.3,0.8,0,0.6,0", "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["reached"] and data["position_error"] <= 1e-8 and data["angle_error"] <= 1e-8
    bad = subprocess.run([sys.executable, "-m", "crosschain", "sphere", "--q0", "0,0,1,1,0,0"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and "q0" in bad.stderr and "Traceback" not in bad.stderr


def test_plot_and_animation(tmp_path):
    pytest.importorskip("matplotlib")
    from crosschain.plots import animate_steer

    res = crosschain.steer(RollingSphere(), [0.5, -0.5, 0.8, 0.6, 0, 0], [0, 0, 1, 0, 0, 0])
    fig = res.plot(path=tmp_path / "p.png")
    assert len(fig.axes) == 3 and (tmp_path / "p.png").stat().st_size > 10_000
    animate_steer(res, tmp_path / "a.gif", frames=6)
    assert (tmp_path / "a.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")


@pytest.mark.slow  # ~1 min: the quick sweep of make sphere-sweep (20 + 5 + 20 states, replayed)
def test_quick_sweep_reaches_every_state():
    assert sphere_sweep.main(["--quick"]) == 0


def test_already_at_target_is_an_empty_plan():
    q = [0.2, 0.1, 0.6, 0.8, 0, 0]
    res = crosschain.steer(RollingSphere(), q, q)
    assert res.reached and res.u.shape == (0, 2) and res.t.shape == (1,) and res.phases == []
