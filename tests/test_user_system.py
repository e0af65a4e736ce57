"""A user's own system: the tutorial runs verbatim, the folder loads without SymPy, bad files exit 2.

The tutorial (docs/tutorial_own_system.md) builds Cartan's Monge system from its two fields; the
loaded system must have the built-in MongeSystem's fields (derived independently from its
Pfaffian in derive/systems/monge.py).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crosschain.systems import MongeSystem, load

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "tutorial_own_system.md"
ENV = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}  # derive/ from the source tree, as `make` runs it


def _blocks():
    return re.findall(r"```(python|text)\n(.*?)```", PAGE.read_text(), flags=re.S)


@pytest.fixture(scope="module")
def tutorial(tmp_path_factory):
    """The tutorial's file written, its command run, in a fresh folder: (folder, the command's output)."""
    tmp = tmp_path_factory.mktemp("tutorial")
    outputs = []
    for kind, body in _blocks():
        if kind == "python" and body.startswith("# monge.py"):
            (tmp / "monge.py").write_text(body)
        elif kind == "text" and body.startswith("$ "):
            cmd = body.splitlines()[0]
            assert cmd.startswith("$ python -m derive system")
            args = cmd[len("$ python "):].split()
            out = subprocess.run([sys.executable, *args], cwd=tmp, capture_output=True, text=True, timeout=600,
                                 env=ENV)
            assert out.returncode == 0, out.stderr
            outputs.append((body, out.stdout))
    return tmp, outputs


def test_the_command_prints_what_the_page_shows(tutorial):
    _, outputs = tutorial
    ((page, printed),) = outputs
    assert printed.splitlines() == page.splitlines()[1:]


def test_the_page_runs_verbatim(tutorial, monkeypatch):
    tmp, _ = tutorial
    monkeypatch.chdir(tmp)
    ns: dict = {}
    for kind, body in _blocks():
        if kind != "python" or body.startswith("# monge.py"):
            continue
        exec(compile(body, str(PAGE), "exec"), ns)
    monge = ns["monge"]
    assert monge.regularity([0, 0, 0, -1, 0]) == 0.0
    assert ns["plan"].reached  # the page's own plan reaches its target to tol on the loaded system


def test_the_loaded_system_is_the_derived_monge_system(tutorial):
    tmp, _ = tutorial
    loaded, builtin = load(tmp / "monge"), MongeSystem()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(-1, 1, 5)
        np.testing.assert_allclose(loaded.fields(q), builtin.fields(q), atol=1e-15)
        np.testing.assert_allclose(loaded.hall_frame(q), builtin.hall_frame(q), atol=1e-14)
        u, h = rng.uniform(-1, 1, 2), rng.uniform(0, 1)
        # the integrator (stated error 1e-11) against the built-in's derived closed form
        np.testing.assert_allclose(loaded.flow(q, u, h), builtin.flow(q, u, h), atol=loaded.flow_tolerance)


def test_the_runtime_imports_no_sympy(tutorial):
    tmp, _ = tutorial
    code = ("import sys; from crosschain.systems import load; s = load(sys.argv[1]); "
            "s.flow([0, 0, 0, 0.5, 0], [1, 0], 0.3); s.casadi_fields(); s.regularity([0, 0, 0, 0.5, 0]); "
            "assert 'sympy' not in sys.modules, 'sympy imported'")
    out = subprocess.run([sys.executable, "-c", code, str(tmp / "monge")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize(("text", "match"), [
    ("import sympy as sp\nSTATE = sp.symbols('a b c d e')\n", "defines no FIELDS"),
    ("import sympy as sp\nSTATE = sp.symbols('a b c d')\nFIELDS = ([1, 0, 0, 0], [0, 1, 0, 0])\n", "five SymPy"),
    ("import sympy as sp\na, b, c, d, e = STATE = sp.symbols('a b c d e')\n"
     "FIELDS = ([1, k, 0, 0, 0], [0, 1, 0, 0, 0])\nk = 1\n", "NameError"),
    ("import sympy as sp\na, b, c, d, e = STATE = sp.symbols('a b c d e')\nk = sp.Symbol('k')\n"
     "FIELDS = ([1, k, 0, 0, 0], [0, 1, 0, 0, 0])\n", "neither in STATE nor in PARAMS"),
])
def test_a_bad_file_is_one_line_and_exit_2(tmp_path, text, match):
    (tmp_path / "bad.py").write_text(text)
    out = subprocess.run([sys.executable, "-m", "derive", "system", "bad.py", "--out", "o"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300, env=ENV)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and match in out.stderr and "Traceback" not in out.stderr


def test_load_names_a_bad_path(tmp_path):
    with pytest.raises(ValueError, match="path"):
        load(tmp_path / "missing")
    with pytest.raises(ValueError, match="path"):
        load(tmp_path)
