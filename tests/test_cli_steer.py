"""``crosschain steer --system ...``: the option reaches the library, the plan is written, bad input exits 2."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from crosschain.cli import main
from crosschain.systems import MACHINES, RollingSphere


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def test_sphere_through_steer_json_holds_the_plan(tmp_path, monkeypatch):
    import crosschain.plots

    drawn = []  # the GIF itself (60 frames, ~20 s) is drawn in test_the_animation_of_a_plan_is_a_gif
    monkeypatch.setattr(crosschain.plots, "animate_system", lambda system, result, path: drawn.append(
        (system.name, result.reached, path)) or open(path, "wb").write(b"GIF89a"))
    status, out, err = _run(["steer", "--system", "sphere", "--q0", "0.3,-0.2,0.8,0,0.6,0", "--target",
                             "0,0,1,0,0,0", "--json", "--out", str(tmp_path / "plan.json"),
                             "--plot", str(tmp_path / "it.png"), "--gif", str(tmp_path / "a.gif")])
    assert status == 0, err
    data = json.loads(out)
    assert data["system"] == "sphere" and data["reached"] and data["distance"] <= data["tol"] == 1e-8
    t, u = np.array(data["plan"]["t"]), np.array(data["plan"]["u"])
    assert t.shape == (len(u) + 1,) and u.shape[1:] == (2,) and np.all(np.diff(t) >= 0)
    # the plan replayed on the exact flow ends at the target (the JSON is what a user replays)
    q = RollingSphere().rollout([0.3, -0.2, 0.8, 0, 0.6, 0], t, u)[-1]
    assert RollingSphere().distance(q, [0, 0, 1, 0, 0, 0]) <= 1e-8
    saved = json.loads((tmp_path / "plan.json").read_text())
    assert len(saved["columns"]["t"] if "columns" in saved else saved["t"]) == len(t)
    assert drawn == [("sphere", True, str(tmp_path / "a.gif"))] and (tmp_path / "it.png").stat().st_size


def test_the_animation_of_a_plan_is_a_gif(tmp_path):
    import crosschain
    from crosschain.plots import animate_system

    system = MACHINES["monge"]()
    res = crosschain.steer(system, [0, 0, 0, 0.5, 0], [0.05, 0.02, 0.01, 0.45, 0.01])
    animate_system(system, res, tmp_path / "m.gif", frames=6)
    assert (tmp_path / "m.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")


@pytest.mark.parametrize(("argv", "match"), [
    (["--system", "snake", "--q0", "0,0,0,0.6", "--target", "0,0,0,0.6,-0.6"], "q0: expected shape"),
    (["--system", "snake", "--q0", "0,0,0,0.6,-0.6", "--target", "0,0,0,0.6,-0.6", "--param", "nope=1"],
     "--param"),
    (["--system", "snake", "--q0", "0,0,0,0.6,-0.6", "--target", "0,0,0,0.6,-0.6", "--param", "h0=-1"], "h0"),
    (["--system", "body", "--q0", "2,0,0,0,0,0", "--target", "1,0,0,0,0,0"], "q0: the quaternion"),
    (["--system", "kite", "--q0", "0", "--target", "0"], "--system"),
    (["--system", "monge", "--q0", "0,0,0,nan,0", "--target", "0,0,0,0,0"], "--q0"),
])
def test_bad_input_is_one_line_and_exit_2(argv, match):
    status, out, err = _run(["steer", *argv])
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and match in err and "Traceback" not in err


def test_every_machine_is_a_choice():
    assert set(MACHINES) == {"sphere", "snake", "trailer", "body", "monge"}
    for cls in MACHINES.values():
        assert cls().name in MACHINES
