"""The generated NumPy module (crosschain._generated.numpy_kernels) as a piece of code.

Docstrings (numpydoc, argument order and shapes) are checked against the functions'
signatures and against the shapes the functions really return; batched calls must agree
with one-state calls; the module and the runtime package must not import SymPy, which is
also checked by importing crosschain with SymPy blocked and running the paper's case.
"""

from __future__ import annotations

import ast
import inspect
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from crosschain._generated import numpy_kernels as K

from conftest import c_example_runs

ROOT = Path(__file__).resolve().parent.parent
KERNELS_PY = ROOT / "generated" / "numpy_kernels.py"
SEED = 20240614
FUNCTIONS = list(K.__all__)


def parse_docstring(doc: str) -> tuple[list[tuple[str, str]], str]:
    """(name, type) of each entry under Parameters, and the type line under Returns."""
    lines = inspect.cleandoc(doc).splitlines()
    assert "Parameters" in lines and "Returns" in lines, "numpydoc sections missing"
    i_par, i_ret = lines.index("Parameters"), lines.index("Returns")
    assert lines[i_par + 1] == "-" * len("Parameters") and lines[i_ret + 1] == "-" * len("Returns")
    assert lines[0].strip() and not lines[0].startswith(" "), "no one-line summary"
    params = []
    block = lines[i_par + 2:i_ret]
    for k, line in enumerate(block):
        m = re.match(r"^(\w+) : (.+)$", line)
        if m:
            params.append((m.group(1), m.group(2)))
            assert k + 1 < len(block) and block[k + 1].startswith("    ") and block[k + 1].strip(), (
                f"parameter {m.group(1)} has no description")
    returns = [ln for ln in lines[i_ret + 2:] if ln.strip()]
    assert returns and returns[0].startswith("numpy.ndarray, shape ("), returns
    assert len(returns) >= 2 and returns[1].startswith("    "), "return value has no description"
    return params, returns[0]


def documented_shapes(name: str):
    """Per argument: trailing length n (vector, "shape (..., n)") or None (scalar); and the
    output's trailing shape."""
    fn = getattr(K, name)
    params, ret = parse_docstring(fn.__doc__)
    args = []
    for pname, ptype in params:
        m = re.match(r"^array_like, shape \(\.\.\., (\d+)\)$", ptype)
        if m:
            args.append((pname, int(m.group(1))))
        else:
            assert ptype == "float or array_like, broadcast against the batch", ptype
            args.append((pname, None))
    m = re.match(r"^numpy\.ndarray, shape \(\.\.\.((?:, \d+)*)\)$", ret)
    assert m, ret
    out = tuple(int(v) for v in re.findall(r"\d+", m.group(1)))
    return args, out


@pytest.mark.parametrize("name", FUNCTIONS)
def test_docstring_is_numpydoc_with_argument_order(name):
    fn = getattr(K, name)
    assert fn.__doc__, f"{name} has no docstring"
    params, _ = parse_docstring(fn.__doc__)
    assert [p for p, _ in params] == list(inspect.signature(fn).parameters), (
        f"{name}: documented parameters are not the signature's, in order")


def test_every_public_function_is_in_all():
    tree = ast.parse(KERNELS_PY.read_text(encoding="utf-8"))
    defs = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert defs == FUNCTIONS and len(defs) > 10


def _arguments(name: str, rng: np.random.Generator, batch: int):
    """Realistic arguments for kernel `name`, batched over `batch` states."""
    args, _ = documented_shapes(name)
    values = {}
    for pname, n in args:
        if n is not None:
            v = rng.uniform(-2, 2, (batch, n))
            if pname == "xi":
                v[:, 0] = np.abs(v[:, 0]) + 0.05  # r >= 0
            if pname == "m":
                v = np.zeros((batch, n))  # the digital controller's memory: all zeros = not started
            values[pname] = v
        elif pname == "alpha":
            values[pname] = 1.3
        elif pname == "theta":
            values[pname] = 0.4
        elif pname == "rho":
            values[pname] = 0.7  # the sphere's radius
        elif pname == "r" and "x" in values:
            values[pname] = K.crosschain_inverse_r(values["x"], 1.3)  # batch-shaped
        elif pname == "r":  # a loop's size without a state (crosschain_loop_*): batch-shaped, r > 0
            values[pname] = rng.uniform(0.05, 2.0, batch)
        elif pname in ("phi", "d", "z1", "z2"):  # a loop's other coordinates: batch-shaped
            values[pname] = rng.uniform(-2, 2, batch)
        elif pname in ("t", "dt", "tol", "u_max", "u_min", "theta_fixed", "delay", "lag", "unit_input"):
            # the digital step's: delay, lag and the unit-input law's branches run
            values[pname] = {"t": 0.0, "dt": 1e-2, "tol": 1e-6, "u_max": 0.0, "u_min": 0.0, "theta_fixed": 1.0,
                             "delay": 1.0, "lag": 2e-3, "unit_input": 1.0}[pname]
        elif pname == "mu2":
            values[pname] = -1.0  # a travel's direction (+-1)
        elif pname.startswith("eps_"):
            values[pname] = 1e-6
        elif pname in ("direction", "d2_point"):
            values[pname] = -1.0  # a forced plan: the branches that 0 (the law's cost) skips
        else:
            raise AssertionError(f"{name}: no test value for argument {pname}")
    return values


@pytest.mark.parametrize("name", FUNCTIONS)
def test_documented_shapes_and_batch_agree_with_single_calls(name):
    fn = getattr(K, name)
    _, out_shape = documented_shapes(name)
    rng = np.random.default_rng(SEED)
    n = 7
    values = _arguments(name, rng, n)
    if not any(isinstance(v, np.ndarray) for v in values.values()):  # scalar arguments only (crosschain_rates_*)
        out = fn(**values)
        assert out.shape == out_shape and out.dtype == np.float64 and np.all(np.isfinite(out))
        return
    batch = fn(**values)
    assert batch.shape == (n, *out_shape), f"{name}: documented (..., {out_shape}), got {batch.shape}"
    assert batch.dtype == np.float64
    for i in range(n):
        one = {k: (v[i] if isinstance(v, np.ndarray) else v) for k, v in values.items()}
        single = fn(**one)
        assert single.shape == out_shape
        # the same scalar formula per element; only SIMD vs scalar libm may differ in the last ulp
        assert_allclose(batch[i], single, rtol=1e-14, atol=1e-14 * _size(single))
    # a 2-D batch (3, 7) reshapes consistently
    grid = {k: (np.stack([v] * 3) if isinstance(v, np.ndarray) else v) for k, v in values.items()}
    assert_allclose(fn(**grid), np.stack([batch] * 3), rtol=1e-14, atol=1e-14 * _size(batch))


def _size(values: np.ndarray) -> float:
    """max(1, the largest finite |value|): the scale of the rounding; an infinite output (a plan cost of a
    plan that cannot run) must equal inf exactly and must not make the tolerance infinite."""
    finite = np.abs(values[np.isfinite(values)])
    return max(1.0, float(finite.max())) if finite.size else 1.0


# ---------------------------------------------------------------------------- no SymPy


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    mods = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mods.add((node.module or "").split(".")[0] if node.level == 0 else ".")
        elif isinstance(node, ast.Call) and getattr(node.func, "id", "") in ("__import__", "import_module"):
            mods.add("<dynamic>")
    return mods


def test_generated_numpy_never_imports_sympy():
    assert _imports(KERNELS_PY) == {"numpy"}
    assert _imports(ROOT / "generated" / "__init__.py") <= {"numpy"}
    tree = ast.parse(KERNELS_PY.read_text(encoding="utf-8"))
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert "sympy" not in names and "sp" not in names


def test_runtime_package_never_imports_sympy():
    for path in sorted((ROOT / "crosschain").glob("*.py")):
        mods = _imports(path)
        assert "sympy" not in mods and "derive" not in mods and "mpmath" not in mods, path.name


BLOCKED_RUN = """
import importlib.abc, sys

class BlockSympy(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "sympy" or name.startswith("sympy."):
            raise ImportError(f"sympy is blocked in this test: {name}")
        return None

sys.meta_path.insert(0, BlockSympy())
import crosschain
t = crosschain.simulate(crosschain.PAPER_X0, dense=False)
assert t.reached, "the paper's case did not reach the origin"
assert "sympy" not in sys.modules
try:
    import sympy  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit("the sympy blocker was not active")
print("reached", t.t_final, t.n_switches)
"""


def test_import_and_simulate_with_sympy_blocked(tmp_path):
    proc = subprocess.run([sys.executable, "-c", BLOCKED_RUN], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    m = re.match(r"^reached (\S+) (\d+)$", proc.stdout.strip())
    assert m, proc.stdout
    assert 0 < float(m.group(1)) < 100 and int(m.group(2)) > 0


# --------------------------------------------------------------------------- the C alone

C_EXAMPLE = ROOT / "docs" / "examples" / "feedback_main.c"


@pytest.fixture(scope="module")
def c_program(tmp_path_factory):
    """docs/examples/feedback_main.c built against generated/c only, as the README says."""
    import shutil

    from crosschain._backends.build import GCC

    gcc = shutil.which(GCC)
    assert gcc is not None, f"{GCC} is needed to build the generated C (as for compile_library)"
    exe = tmp_path_factory.mktemp("cprog") / "feedback"
    cmd = [gcc, "-O2", "-Wall", "-Wextra", "-Werror=implicit-function-declaration", f"-I{ROOT / 'generated' / 'c'}",
           str(C_EXAMPLE), str(ROOT / "generated" / "c" / "crosschain.c"), "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return exe


def test_standalone_c_controller_matches_the_numpy_kernel(c_program):
    """A C program that includes only crosschain.h computes the same u = K(x) (gamma = pi)."""
    rng = np.random.default_rng(20241212)
    for x, par in c_example_runs(rng):
        args = [repr(float(v)) for v in x] + ([] if par is None else [repr(v) for v in par])
        proc = subprocess.run([str(c_program), *args], capture_output=True, text=True, timeout=30)
        assert proc.returncode == 0, proc.stderr
        u_c = np.array([float(v) for v in proc.stdout.split()])
        a, th, tol, dr, d2 = (1.0, 0.0, 1e-9, 0, 0) if par is None else par
        u_np = K.crosschain_feedback_gpi(np.array(x), a, th, tol, tol, tol, dr, d2)
        # printed with 17 significant digits: the same number; 1e-12 as for every backend
        assert_allclose(u_c, u_np, rtol=1e-12, atol=1e-12)


def test_standalone_c_controller_rejects_a_wrong_call(c_program):
    proc = subprocess.run([str(c_program), "1", "2"], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and "usage" in proc.stderr
