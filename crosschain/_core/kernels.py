"""Access to the generated kernels, by gamma (one naming scheme for all backends)."""

from __future__ import annotations

import sys

INSTALL_HINT = ("crosschain is imported from its source tree without an install (crosschain._generated maps to "
                "generated/ only once installed): run `make venv` and use .venv/bin/crosschain or .venv/bin/python, "
                "or `pip install -e .`")


def _running_the_cli() -> bool:
    """True under ``python -m crosschain`` (the package is imported before crosschain/__main__.py runs)."""
    argv = list(getattr(sys, "orig_argv", ()))
    return any(a == "-m" and argv[i + 1:i + 2] == ["crosschain"] for i, a in enumerate(argv)) or \
        "-mcrosschain" in argv


try:
    from crosschain._generated import numpy_kernels as K
except ModuleNotFoundError as exc:
    if exc.name != "crosschain._generated":
        raise
    if _running_the_cli():  # the CLI's contract: one line on stderr, exit status 2, no traceback
        print(f"crosschain: error: {INSTALL_HINT}", file=sys.stderr)
        raise SystemExit(2) from None
    raise ModuleNotFoundError(INSTALL_HINT, name=exc.name) from None

from crosschain._core.modes import Gamma  # noqa: E402  after the install check

SUFFIX = tuple(g.suffix for g in Gamma)  # by Gamma.index: the suffix of crosschain_<quantity>_<suffix>


def by_gamma(quantity: str, gamma: Gamma | int):
    """The generated NumPy function crosschain_<quantity>_<g0|gpi> for a Gamma (or its index)."""
    g = gamma if isinstance(gamma, Gamma) else tuple(Gamma)[gamma]
    return getattr(K, f"crosschain_{quantity}_{g.suffix}")


LAW_FIELDS = K.LAW_OUTPUTS  # order of the law outputs, emitted by derive/law.py
MODE_CASE = K.MODE_CASE  # the paper's case of each mode, emitted by derive/law.py
RATE_NAMES = K.RATE_NAMES  # order of crosschain_rates_<g>, emitted by derive/law.py
PLAN_COST_NAMES = K.PLAN_COST_NAMES  # order of crosschain_plan_cost_<g>, emitted by derive/law.py


_MANIFEST: dict | None = None


def manifest() -> dict:
    """The function table of generated/MANIFEST.json: name -> file, inputs, input_sizes, out_shape, summary."""
    global _MANIFEST
    if _MANIFEST is None:
        import importlib.resources
        import json

        text = (importlib.resources.files("crosschain._generated") / "MANIFEST.json").read_text(encoding="utf-8")
        _MANIFEST = json.loads(text)["functions"]
    return _MANIFEST


def check_name(name) -> str:
    """name, when it is a generated function; a ValueError naming ``name`` and the known ones otherwise."""
    known = manifest()
    if not isinstance(name, str) or name not in known:
        raise ValueError(f"name: unknown generated function {name!r}; known: {', '.join(sorted(known))}")
    return name
