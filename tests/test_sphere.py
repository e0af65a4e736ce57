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
from crosschain._law.feedback import homogeneous_size
from crosschain.systems import RollingSphere
from crosschain.systems._normal_form import normal_form_inputs
from crosschain.systems._sphere import normal_form_state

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


NEAR_TARGET = np.array([0.3, -0.2, 1, 0, 0, 0.0])


def _near_starts(seed: int, angle: float) -> list[np.ndarray]:
    """Three starts within 0.03 of NEAR_TARGET's contact point, turned by ``angle`` about random axes."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(3):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        turn = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
        out.append(np.concatenate([NEAR_TARGET[:2] + rng.uniform(-0.03, 0.03, 2), turn]))
    return out


def test_near_target_one_local_iteration_lands():
    # small errors: no global phase; the normal form's shortest plan, re-aimed on the sphere, ends on
    # the target in one iteration (the replay within tol), and no longer than the unaimed plan by much
    ball, qt = RollingSphere(), NEAR_TARGET
    for q0 in _near_starts(SEED + 2, 0.1):
        res = crosschain.steer(ball, q0, qt)
        _check(res, ball, q0, qt, 1e-8)
        assert res.phases == ["local"]
        h, _ = normal_form_inputs(normal_form_state(ball, q0, qt), 1e-2)
        # the aimed plan is a shortest plan of the sphere, the unaimed one of its nilpotent approximation:
        # equal to first order in the size of the error (here ~0.3): within 10 %
        assert abs(res.rolled_distance - h.sum()) <= 0.1 * h.sum()


def test_the_unaimed_normal_form_plan_contracts_superlinearly():
    # the plan of (1) applied to the sphere as it is: the new error is of higher homogeneous order
    # (approximation error of order >= 0), so repeated plans contract, faster at the end
    ball, qt = RollingSphere(), NEAR_TARGET
    for q in _near_starts(SEED + 2, 0.1):
        sizes = [homogeneous_size(normal_form_state(ball, q, qt))]
        for _ in range(3):
            h, v = normal_form_inputs(normal_form_state(ball, q, qt), 1e-2)
            q = ball.rollout(q, np.concatenate([[0.0], np.cumsum(h)]), v)[-1]
            sizes.append(homogeneous_size(normal_form_state(ball, q, qt)))
        ratios = np.array(sizes[1:]) / np.array(sizes[:-1])
        assert np.all(ratios < 1.0) and ratios[-1] < ratios[0]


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
