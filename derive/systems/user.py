"""``python -m derive system FILE --out DIR``: a user's own (2, 3, 5) system, from its two fields.

FILE is a Python file that defines, with SymPy:

- ``STATE``: the five state symbols, in order;
- ``FIELDS``: the two vector fields g1, g2 (sequences or column matrices of five expressions);
- optionally ``NAME`` (a Python name; default the file's stem), ``INPUTS`` (two names),
  ``PARAMS`` (symbol -> default value), ``ANGLES`` (the state symbols that are angles, wrapped
  to [-pi, pi) by the chart), ``REFERENCE`` and ``SINGULAR_SET`` (text).

The command derives the Hall frame g1, g2, [g1,g2], [g1,[g1,g2]], [g2,[g1,g2]] ([f,g] = Dg f - Df g),
its determinant (factored; its zero set is the singular set unless SINGULAR_SET says otherwise),
checks the growth vector at seeded random points of a box, and writes DIR: the NumPy, CasADi and C
functions and manifest.json that ``crosschain.systems.load(DIR)`` reads (derive/systems/emit.py).
"""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

import numpy as np
import sympy as sp

from derive.systems.emit import emit
from derive.systems.model import Model, Param, hall_frame

SCRIPT = "python -m derive system"  # the program its files name
RANK_TOL = 1e-9  # relative singular value below which a direction counts as dependent


def read_model(path: Path) -> Model:
    """The Model of a user's file; ValueError naming what is missing or wrong."""
    try:
        ns = runpy.run_path(str(path))
    except Exception as exc:  # the user's file: whatever it raises is reported in one line
        raise ValueError(f"{path}: running it raised {type(exc).__name__}: {exc}") from None
    for key in ("STATE", "FIELDS"):
        if key not in ns:
            raise ValueError(f"{path}: defines no {key}")
    state = tuple(ns["STATE"])
    if len(state) != 5 or not all(isinstance(s, sp.Symbol) for s in state):
        raise ValueError(f"{path}: STATE must be five SymPy symbols, got {ns['STATE']!r}")
    fields = ns["FIELDS"]
    if len(fields) != 2:
        raise ValueError(f"{path}: FIELDS must be two vector fields, got {len(fields)}")
    g1, g2 = (sp.Matrix(list(f)) for f in fields)
    params = tuple(Param(s, float(v), "") for s, v in dict(ns.get("PARAMS", {})).items())
    angles = tuple(state.index(a) for a in ns.get("ANGLES", ()))
    free = (g1.free_symbols | g2.free_symbols) - set(state) - {p.symbol for p in params}
    if free:
        raise ValueError(f"{path}: the fields use {', '.join(sorted(map(str, free)))}, neither in STATE nor in PARAMS")
    H = hall_frame(g1, g2, state)
    det = sp.factor(sp.simplify(H.det(method="berkowitz")))
    num = sp.numer(sp.together(det))
    name = ns.get("NAME", path.stem)
    if not str(name).isidentifier():
        raise ValueError(f"{path}: NAME must be a Python name, got {name!r}")
    return Model(name=str(name), state=state, inputs=tuple(ns.get("INPUTS", ("u1", "u2"))), params=params,
                 g1=g1, g2=g2, reference=str(ns.get("REFERENCE", f"the user's system of {path.name}")),
                 singular_set=str(ns.get("SINGULAR_SET", f"det H = {det} = 0")), singular_function=num,
                 angles=angles, notes={"det": det})


def growth(model: Model, n: int, box: float, seed: int) -> tuple[dict[tuple[int, ...], int], float]:
    """Growth vectors at n seeded random points of [-box, box]^5 (parameters at their defaults): counts, and
    the smallest regularity |det H| / (|g1| |g2|)^5 seen (crosschain.systems.System.regularity)."""
    H = hall_frame(model.g1, model.g2, model.state).subs(model.defaults)
    f = sp.lambdify(model.state, H, "numpy")
    rng = np.random.default_rng(seed)
    counts: dict[tuple[int, ...], int] = {}
    smallest = np.inf
    for _ in range(n):
        M = np.array(f(*rng.uniform(-box, box, 5)), dtype=float)
        if not np.all(np.isfinite(M)):
            key = ("undefined",)
        else:
            key = tuple(_rank(M[:, :k]) for k in (2, 3, 5))
            smallest = min(smallest, abs(np.linalg.det(M)) / (np.linalg.norm(M[:, 0]) * np.linalg.norm(M[:, 1]))**5)
        counts[key] = counts.get(key, 0) + 1
    return counts, float(smallest)


def _rank(M: np.ndarray) -> int:
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > RANK_TOL * max(s[0], 1e-300)))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=SCRIPT, description=__doc__.splitlines()[0])
    p.add_argument("file", type=Path, help="the Python file defining STATE and FIELDS")
    p.add_argument("--out", type=Path, required=True, help="the folder to write")
    p.add_argument("--points", type=int, default=200, help="random points of the growth check")
    p.add_argument("--box", type=float, default=1.0, help="half-width of the box of the growth check")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    try:
        model = read_model(args.file)
        counts, smallest = growth(model, args.points, args.box, args.seed)
        emit(model, args.out, SCRIPT)
    except (ValueError, OSError, SyntaxError, TypeError) as exc:
        print(f"{SCRIPT}: error: {exc}", file=sys.stderr)
        return 2
    print(f"system {model.name}: state ({', '.join(map(str, model.state))}), inputs ({', '.join(model.inputs)})")
    print(f"det of the Hall frame: {model.notes['det']}")
    for key, c in sorted(counts.items(), key=lambda kv: -kv[1]):
        print(f"growth {key}: {c} of {args.points} points of [-{args.box:g}, {args.box:g}]^5")
    print(f"smallest regularity |det H| / (|g1| |g2|)^5 seen: {smallest:.3g}")
    print(f"singular set: {model.singular_set}")
    print(f"wrote {args.out}/ (kernels.py, casadi/, c/, manifest.json)")
    return 0 if counts.get((2, 3, 5), 0) == args.points else 1


__all__ = ["growth", "main", "read_model"]
