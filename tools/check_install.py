"""Check that crosschain installs and runs as a user gets it: built, installed from the wheel, in a fresh venv.

``make check-install`` (part of ``make test``) runs this script. It

1. copies the source tree (without .git, .venv, build products and caches) into a temporary
   folder, so that the build neither writes into the work tree nor picks up a stale build/;
2. builds the sdist and, from the sdist, the wheel (``python -m build``: so the sdist must hold
   everything the wheel needs), and checks that both carry LICENSE and the wheel py.typed;
3. creates a fresh virtual environment (``python -m venv``, no system site packages) and
   installs the wheel with its ``plot`` extra (pip uses its cache and PyPI for numpy, casadi
   and matplotlib, pinned by constraints.txt when it exists);
4. from another folder (not the source tree), imports crosschain, checks that it comes from
   the venv's site-packages, simulates the paper's initial state (51) and checks that the
   origin is reached without SymPy being imported;
5. checks that the generated files ship inside the installed package crosschain._generated
   (numpy_kernels.py, casadi/*.casadi, MANIFEST.json, c/crosschain.c and .h, ERRATA.md,
   paper_check.json), byte-identical to generated/, and that a shipped CasADi function loads;
6. runs the installed command ``crosschain paper --json`` in that folder and checks that it
   reaches the origin and writes every figure it lists.

It prints one line per step and exits non-zero, saying what failed, on any failure.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"
IGNORE = shutil.ignore_patterns(".git", ".venv", "venv", "build", "dist", "*.egg-info", "__pycache__", "*.pyc",
                                ".pytest_cache", ".ruff_cache", ".hypothesis", "out", "tmp", "*.so")

# what setuptools prints for a deprecated or incomplete configuration (its InformationOnly notes excepted)
PACKAGING_WARNING = re.compile(r"SetuptoolsDeprecationWarning|SetuptoolsWarning|is absent from the `packages`|"
                               r"deprecated|will be ignored|would be ignored", re.IGNORECASE)

CHECK_RUN = """
import json, sys
import crosschain
t = crosschain.simulate(crosschain.PAPER_X0, dense=False)
assert t.reached, "the paper's initial state did not reach the origin"
assert "sympy" not in sys.modules, "importing/simulating crosschain imported sympy"
import crosschain._generated as g
print(json.dumps({"crosschain": crosschain.__file__, "generated": g.__file__, "t_final": t.t_final,
                  "n_switches": t.n_switches}))
"""

CHECK_CASADI = """
import sys, casadi, numpy
from crosschain._generated import numpy_kernels as K
f = casadi.Function.load(sys.argv[1])
x, u = [0.3, -1.2, 0.5, 2.0, -0.7], [0.4, -0.9]
got = numpy.array(f(x, u)).ravel()
want = K.crosschain_f(x, u)
assert numpy.allclose(got, want, rtol=1e-14, atol=1e-14), (got, want)
print(casadi.__version__)
"""


class CheckFailed(RuntimeError):
    """A step of the install check failed; the message says which and why."""


def run(cmd: list[str], cwd: Path, what: str, env: dict[str, str] | None = None, stderr: bool = False) -> str:
    """Run cmd in cwd; return its stdout (and stderr), or raise CheckFailed with its output.

    Parameters
    ----------
    cmd : list of str
        The command and its arguments.
    cwd : pathlib.Path
        Working directory.
    what : str
        What the command does, for the failure message.
    env : dict, optional
        Environment (default: this process's, without PYTHONPATH and PYTHONHOME).
    stderr : bool
        Return the standard error too, after the standard output.

    Returns
    -------
    str
        The command's standard output (and error).

    Raises
    ------
    CheckFailed
        If the command exits non-zero.
    """
    if env is None:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-25:])
        raise CheckFailed(f"{what} failed (exit {proc.returncode}): {' '.join(cmd)}\n{tail}")
    return proc.stdout + proc.stderr if stderr else proc.stdout


def venv_python(venv: Path) -> Path:
    """The interpreter of a virtual environment (POSIX or Windows layout)."""
    for rel in ("bin/python", "Scripts/python.exe"):
        if (venv / rel).exists():
            return venv / rel
    raise CheckFailed(f"no python in the new venv {venv}")


def expected_files() -> list[str]:
    """Files of generated/ that must ship, relative to the package crosschain._generated."""
    names = ["__init__.py", "numpy_kernels.py", "ERRATA.md", "paper_check.json", "MANIFEST.json",
             "c/crosschain.c", "c/crosschain.h"]
    casadi_files = sorted(f"casadi/{p.name}" for p in (GENERATED / "casadi").glob("*.casadi"))
    if not casadi_files:
        raise CheckFailed("generated/casadi has no .casadi files: run `make generate`")
    return names + casadi_files


def check_archives(sdist: Path, wheel: Path) -> None:
    """The sdist carries LICENSE and generated/; the wheel LICENSE, py.typed and crosschain._generated.

    Parameters
    ----------
    sdist, wheel : pathlib.Path
        The built archives.

    Raises
    ------
    CheckFailed
        Naming the missing members.
    """
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    missing = [n for n in ("LICENSE", "pyproject.toml", "generated/c/crosschain.c", "crosschain/py.typed")
               if n not in names]
    if missing:
        raise CheckFailed(f"the sdist {sdist.name} lacks {', '.join(missing)}")
    with zipfile.ZipFile(wheel) as whl:
        names = set(whl.namelist())
    want = ["crosschain/py.typed", "crosschain/_generated/c/crosschain.c",
            "crosschain/_generated/MANIFEST.json", "crosschain/_generated/ERRATA.md"]
    missing = [n for n in want if n not in names]
    if not any(n.endswith(".dist-info/licenses/LICENSE") for n in names):
        missing.append("*.dist-info/licenses/LICENSE")
    if missing:
        raise CheckFailed(f"the wheel {wheel.name} lacks {', '.join(missing)}")


def check_paper_command(venv: Path, cwd: Path) -> None:
    """Run the installed ``crosschain paper --json`` in cwd; check its result and its figures.

    Parameters
    ----------
    venv : pathlib.Path
        The fresh virtual environment holding the installed wheel.
    cwd : pathlib.Path
        A folder outside the source tree; the figures go to cwd/figures.

    Raises
    ------
    CheckFailed
        If the command fails, does not reach the origin, or a listed figure is missing or empty.
    """
    exe = next((venv / rel for rel in ("bin/crosschain", "Scripts/crosschain.exe") if (venv / rel).exists()), None)
    if exe is None:
        raise CheckFailed(f"the wheel installed no `crosschain` command in {venv}")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["MPLBACKEND"] = "Agg"
    out = json.loads(run([str(exe), "paper", "--json", "--out", "figures"], cwd, "crosschain paper --json", env=env))
    if not out.get("reached"):
        raise CheckFailed(f"crosschain paper --json: the origin was not reached (final error {out.get('final_error')})")
    figures = [cwd / p for p in out.get("figures", [])]
    if not figures:
        raise CheckFailed("crosschain paper --json listed no figures")
    bad = [str(p) for p in figures if not p.is_file() or p.stat().st_size == 0]
    if bad:
        raise CheckFailed(f"crosschain paper --json listed figures it did not write: {', '.join(bad)}")


def check_install(keep: bool = False) -> float:
    """Run the whole check; return its wall time in seconds.

    Parameters
    ----------
    keep : bool
        Keep the temporary folder (its path is printed) instead of deleting it.

    Returns
    -------
    float
        Wall time of the check.

    Raises
    ------
    CheckFailed
        On the first failing step.
    """
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="crosschain-install-"))
    try:
        src, venv, elsewhere = tmp / "src", tmp / "venv", tmp / "run"
        shutil.copytree(ROOT, src, ignore=IGNORE)
        elsewhere.mkdir()
        print(f"check-install: source copied to {src}")

        t = time.perf_counter()
        dist = tmp / "dist"
        build_log = run([sys.executable, "-m", "build", "--outdir", str(dist), str(src)], tmp,
                        "building the sdist and wheel", stderr=True)
        warned = [line.strip() for line in build_log.splitlines() if PACKAGING_WARNING.search(line)]
        if warned:  # packaging warnings (deprecated pyproject forms, undeclared packages)
            raise CheckFailed("python -m build warned about the packaging:\n" + "\n".join(warned[:10]))
        sdists, wheels = sorted(dist.glob("*.tar.gz")), sorted(dist.glob("*.whl"))
        if len(sdists) != 1 or len(wheels) != 1:
            raise CheckFailed(f"python -m build made {[p.name for p in dist.iterdir()]}, not one sdist and one wheel")
        check_archives(sdists[0], wheels[0])
        print(f"check-install: built {sdists[0].name} and, from it, {wheels[0].name} "
              f"({time.perf_counter() - t:.1f} s)")

        t = time.perf_counter()
        run([sys.executable, "-m", "venv", str(venv)], tmp, "creating the venv")
        py = venv_python(venv)
        no_site = run([str(py), "-c", "import sys; print(sys.prefix != sys.base_prefix)"], elsewhere,
                      "inspecting the venv")
        cfg = (venv / "pyvenv.cfg").read_text()
        if no_site.strip() != "True" or "include-system-site-packages = true" in cfg:
            raise CheckFailed("the new venv sees the system site packages")
        print(f"check-install: fresh venv {venv} ({time.perf_counter() - t:.1f} s)")

        t = time.perf_counter()
        cmd = [str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
        constraints = ROOT / "constraints.txt"
        if constraints.exists():
            cmd += ["-c", str(constraints)]
        run([*cmd, f"{wheels[0]}[plot]"], elsewhere, "pip install of the wheel")
        print(f"check-install: pip install {wheels[0].name}[plot] ({time.perf_counter() - t:.1f} s)")

        t = time.perf_counter()
        out = run([str(py), "-c", CHECK_RUN], elsewhere, "import crosschain + simulate the paper's case")
        info = json.loads(out.strip().splitlines()[-1])
        site = Path(run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                        elsewhere, "locating site-packages").strip()).resolve()
        pkg = Path(info["crosschain"]).resolve().parent
        if site not in pkg.parents:
            raise CheckFailed(f"crosschain was imported from {pkg}, not from the venv's {site}: "
                              "the install is not a regular (non-editable) one")
        print(f"check-install: import crosschain from {pkg}; paper case reached the origin at "
              f"t = {info['t_final']:.3f} after {info['n_switches']} switches, sympy not imported "
              f"({time.perf_counter() - t:.1f} s)")

        gen = Path(info["generated"]).resolve().parent
        missing = [n for n in expected_files() if not (gen / n).is_file()]
        if missing:
            raise CheckFailed(f"not in the installed package {gen}: {', '.join(missing)} "
                              "(see [tool.setuptools.package-data] in pyproject.toml)")
        differ = [n for n in expected_files() if (gen / n).read_bytes() != (GENERATED / n).read_bytes()]
        if differ:
            raise CheckFailed(f"installed files differ from generated/: {', '.join(differ)}")
        version = run([str(py), "-c", CHECK_CASADI, str(gen / "casadi" / "crosschain_f.casadi")], elsewhere,
                      "loading a shipped CasADi function").strip()
        print(f"check-install: {len(expected_files())} generated files ship in {gen}, identical to "
              f"generated/; crosschain_f.casadi loads in CasADi {version} and matches NumPy")

        t = time.perf_counter()
        check_paper_command(venv, elsewhere)
        print(f"check-install: `crosschain paper --json` from {elsewhere} reached the origin and wrote its figures "
              f"({time.perf_counter() - t:.1f} s)")
        return time.perf_counter() - t0
    finally:
        if keep:
            print(f"check-install: kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    """Command line entry point; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: sys.argv[1:]).

    Returns
    -------
    int
        0 when the install works, 1 otherwise.
    """
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--keep", action="store_true", help="keep the temporary folder for inspection")
    args = p.parse_args(argv)
    try:
        total = check_install(keep=args.keep)
    except CheckFailed as exc:
        print(f"check-install: FAILED: {exc}", file=sys.stderr)
        return 1
    print(f"check-install: OK ({total:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
