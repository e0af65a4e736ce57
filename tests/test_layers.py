"""The runtime's imports go one way down (issue 11): no cycle, no upward edge, lazy imports included.

Every ``import`` in crosschain/ is read from the source (also those inside functions, which
Python runs lazily), so a cycle hidden behind a lazy import fails here too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "crosschain"

# layers, bottom first; a module may import only from its own layer's lower neighbours
LAYERS = [
    {"_generated"},
    {"_modes"},
    {"_validate", "_kernels", "_onestate", "_argtypes"},  # _onestate: the generated scalar kernels, one state;
    # _argtypes: the argparse types of every subcommand (cli and _sphere_cli)
    {"_transform", "_dynamics", "_integrate", "_control"},  # _control: python-control adaptor (no crosschain imports)
    {"_design"},
    {"_feedback", "_compiled"},
    {"_casadi"},  # CasADi helpers; casadi_batch(compiled=True) runs on the C build chain
    {"_trajectory", "_closed"},
    {"_digital"},  # the sampled-data controller with memory
    {"_hybrid", "_sampled", "_events"},  # the closed loops; _events: the static law as solve_ivp events
    {"_simulate"},
    {"systems"},  # the rolling sphere (issue 12)
    {"_steer"},  # steered through (1): below the facade that exports steer
    {"crosschain"},  # the package facade (__init__): the core names
    {"_tuning", "_optimal", "_plots", "_paper", "_sphere_plots", "_sphere_optimal", "_digital_study"},  # studies
    {"_animation"},  # the GIF, drawn with _plots' helpers
    {"plots", "optimal"},  # studies other studies draw on
    {"tuning", "montecarlo", "paper"},  # the studies' public modules
    {"_sphere_cli"},  # the sphere subcommand's parsing and rendering, hooked into cli
    {"cli"},
    {"__main__"},
]
# upward edges by design, with the reason; they are not part of the layering
ALLOWED_UP = {
    ("_trajectory", "plots"): "Trajectory.plot() draws itself with the plotting study (python-control style)",
    ("_steer", "_sphere_plots"): "SteerResult.plot() draws itself (python-control style), like Trajectory.plot()",
}
# an edge of another branch's module still being moved (issue 11, owner r2): remove when it lands
PENDING: set[tuple[str, str]] = set()


def _top(parts: list[str]) -> str:
    """The layer key of a module crosschain.<parts>: its first component (packages as one)."""
    return parts[0] if parts else "crosschain"


def _module_key(path: Path) -> tuple[str, str]:
    rel = path.relative_to(PKG).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["crosschain", *parts]), _top(parts)


def _imports(path: Path) -> set[str]:
    """Dotted names of the crosschain modules this file imports (anywhere in its body)."""
    name, _ = _module_key(path)
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "crosschain"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "crosschain":
                continue
            subs = {f"{mod}.{a.name}" for a in node.names}
            # `from crosschain import plots` imports the submodule plots, not the facade's names
            subs = {m for m in subs if (PKG.joinpath(*m.split(".")[1:]).with_suffix(".py").exists()
                                        or PKG.joinpath(*m.split(".")[1:]).is_dir())}
            out |= subs
            if len(subs) < len(node.names):
                out.add(mod)
    return out


def _graph() -> dict[str, set[str]]:
    """Layer key -> layer keys it imports (edges inside one package are dropped)."""
    g: dict[str, set[str]] = {}
    for path in sorted(PKG.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        _, key = _module_key(path)
        for mod in _imports(path):
            parts = mod.split(".")[1:]
            if parts and parts[0] == "_generated":
                other = "_generated"
            else:
                other = _top(parts)
            if other != key:
                g.setdefault(key, set()).add(other)
        g.setdefault(key, set())
    return g


def _rank(key: str) -> int:
    for i, layer in enumerate(LAYERS):
        if key in layer:
            return i
    raise AssertionError(f"crosschain module {key!r} is in no layer: add it to tests/test_layers.py LAYERS")


def test_every_module_has_a_layer():
    for key in _graph():
        _rank(key)


def test_no_upward_import():
    bad = [f"{a} (layer {_rank(a)}) imports {b} (layer {_rank(b)})"
           for a, deps in _graph().items() for b in deps
           if _rank(b) >= _rank(a) and (a, b) not in ALLOWED_UP and (a, b) not in PENDING]
    assert not bad, "imports must go down the layers:\n" + "\n".join(bad)


def test_no_import_cycle():
    g = {a: {b for b in deps if (a, b) not in ALLOWED_UP} for a, deps in _graph().items()}
    state: dict[str, int] = {}  # 1: on the stack, 2: done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(g.get(node, ())):
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*path, node, nxt]))
            if nxt not in state:
                visit(nxt, [*path, node])
        state[node] = 2

    for node in sorted(g):
        if node not in state:
            visit(node, [])


def test_the_checker_sees_lazy_and_relative_imports(tmp_path):
    """The parser finds an import inside a function and a `from crosschain import x` submodule."""
    src = PKG / "_trajectory.py"
    assert "crosschain.plots" in _imports(src)  # lazy, inside Trajectory.plot
    assert any(m.startswith("crosschain._") for m in _imports(PKG / "_simulate.py"))


@pytest.mark.parametrize("edge", sorted(ALLOWED_UP))
def test_allowed_upward_edges_are_still_used(edge):
    """An exception nobody needs any more is removed, not kept."""
    assert edge[1] in _graph()[edge[0]]
