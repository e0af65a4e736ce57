"""Imports go one way: down the layers of crosschain/ (and of derive/), no cycle anywhere, lazy imports included.

Every ``import`` of a package is read from the source, also those inside functions (which Python runs
lazily), so a cycle hidden behind a lazy import fails here too. Imports under ``if TYPE_CHECKING:``
are not edges: they never run (a plotting module names the result class it draws only for the type
checker, so that the result can draw itself by a lazy, downward import).

Two rules, both without exceptions:

- between the top-level entries of a package (its folders and modules, the keys of ``LAYERS``) an
  import goes to a lower layer only;
- inside each folder, the imports between its modules form no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# bottom first: an entry may import only from lower layers; one set is one layer (no imports inside it)
LAYERS: dict[str, list[set[str]]] = {
    "crosschain": [
        {"_generated"},  # generated/, installed as crosschain._generated
        {"_core"},  # modes, design, validation, kernel access, one-state kernels, u / ||u||
        {"_model"},  # (1) and the figure-8 coordinates: transform, dynamics, the exact hold flow, quaternions
        {"_plotting"},  # every figure; the result classes only for the type checker
        {"_backends"},  # CasADi, the C build chain and CFeedback, python-control
        {"_law"},  # the static feedback, the digital controller, the solve_ivp events
        {"_sim"},  # simulate, Trajectory, the closed-form phases, the unit-input clock, the batch engine
        {"systems"},  # the mechanical systems of Fig. 1 and their steering
        {"__init__"},  # the facade: crosschain.simulate, SwitchedFeedback, ...
        {"optimal", "tuning", "montecarlo", "plots"},  # the studies
        {"paper"},  # Section IV, drawn with plots
        {"cli"},
        {"__main__"},
    ],
    "derive": [
        {"__init__", "codegen", "model", "lie"},  # the emitters (they know Specs, not the paper), (1), Lie brackets
        {"nilpotent", "transform"},  # nilpotent approximations; the figure-8 coordinates (13)-(17), Lemma 1
        {"dynamics"},  # the mu-dynamics (26)
        {"law", "paper"},  # the switched law of Section III-D; the paper check (printed, derived, errata)
        {"args", "digital", "sphere"},  # the shared Args; the sampled-data controller; the rolling sphere
        {"phases"},  # the closed-form phases of the law
        {"specs"},  # the catalogue of every generated function
        {"systems"},  # the machines of Fig. 1 from their constraints, their checks, the user's own systems
        {"pipeline"},  # make generate, stage by stage
        {"__main__"},
    ],
}


def _key(root: str, path: Path) -> tuple[str, str]:
    """(dotted module name, layer key) of a file of package ``root``: the key is its top-level entry."""
    rel = path.relative_to(ROOT / root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    name = ".".join([root, *parts]) if parts != ["__init__"] else root
    return name, parts[0]


def _type_checking_lines(tree: ast.Module) -> set[int]:
    """Line numbers of the statements under ``if TYPE_CHECKING:``."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for stmt in node.body:
                lines.update(range(stmt.lineno, stmt.end_lineno + 1))
    return lines


def _resolve(root: str, mod: str) -> str | None:
    """The module or package of ``root`` that a dotted name ``mod`` (or its longest prefix) is."""
    parts = mod.split(".")
    if parts[0] != root:
        return None
    if root == "crosschain" and parts[1:2] == ["_generated"]:
        return "crosschain._generated"  # generated/ in the source tree
    while len(parts) > 1:
        path = ROOT.joinpath(*parts)
        if path.with_suffix(".py").exists() or (path / "__init__.py").exists():
            return ".".join(parts)
        parts = parts[:-1]
    return root


def imports(root: str, path: Path) -> set[str]:
    """Dotted names of the modules of ``root`` that this file imports anywhere in its body (not TYPE_CHECKING)."""
    name, _ = _key(root, path)
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text(), str(path))
    skip = _type_checking_lines(tree)
    out: set[str] = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.Import):
            out |= {m for a in node.names if (m := _resolve(root, a.name))}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            if mod.split(".")[0] != root:
                continue
            for a in node.names:  # `from crosschain import plots` imports the submodule, not a facade name
                sub = _resolve(root, f"{mod}.{a.name}")
                out.add(sub if sub == f"{mod}.{a.name}" else _resolve(root, mod))
    out.discard(name)
    return out


def modules(root: str) -> dict[str, Path]:
    skip = {"_generated"} if root == "crosschain" else set()
    return {_key(root, p)[0]: p for p in sorted((ROOT / root).rglob("*.py"))
            if "__pycache__" not in p.parts and not skip & set(p.relative_to(ROOT / root).parts)}


def entry(root: str, name: str) -> str:
    """The layer key of a dotted module name (the root package itself is its __init__)."""
    if name == root:
        return "__init__"
    if name.startswith(f"{root}._generated"):
        return "_generated"
    return name.split(".")[1]


def rank(root: str, key: str) -> int:
    for i, layer in enumerate(LAYERS[root]):
        if key in layer:
            return i
    raise AssertionError(f"{root}/{key} is in no layer: add it to LAYERS[{root!r}] in tests/test_layers.py")


ROOTS = sorted(LAYERS)


@pytest.mark.parametrize("root", ROOTS)
def test_every_entry_has_a_layer_and_every_listed_name_exists(root):
    present = {entry(root, m) for m in modules(root)} | ({"_generated"} if root == "crosschain" else set())
    for key in present:
        rank(root, key)
    listed = set().union(*LAYERS[root])
    missing = sorted(k for k in listed if k not in present)
    assert not missing, f"LAYERS[{root!r}] lists entries that do not exist: {missing}"


@pytest.mark.parametrize("root", ROOTS)
def test_imports_go_down_the_layers(root):
    bad = []
    for name, path in modules(root).items():
        a = entry(root, name)
        for dep in imports(root, path):
            b = entry(root, dep)
            if b != a and rank(root, b) >= rank(root, a):
                bad.append(f"{name} ({a}, layer {rank(root, a)}) imports {dep} ({b}, layer {rank(root, b)})")
    assert not bad, "imports must go down the layers:\n" + "\n".join(sorted(bad))


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the stack, 2: done

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*path, node, nxt]
            if nxt not in state and (found := visit(nxt, [*path, node])):
                return found
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node, [])):
            return found
    return None


@pytest.mark.parametrize("root", ROOTS)
def test_no_import_cycle_between_any_modules(root):
    """Module by module, edges inside packages included (a package's __init__ is a module of its own)."""
    graph = {name: imports(root, path) for name, path in modules(root).items()}
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_checker_sees_lazy_imports_and_skips_type_checking_ones():
    """An import inside a function is an edge; one under TYPE_CHECKING is not; a cycle is found."""
    traj = ROOT / "crosschain" / "_sim" / "trajectory.py"
    assert "crosschain._plotting.figures" in imports("crosschain", traj)  # lazy, inside Trajectory.plot
    fig = ROOT / "crosschain" / "_plotting" / "figures.py"
    assert "TYPE_CHECKING" in fig.read_text() and "crosschain._sim.trajectory" not in imports("crosschain", fig)
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
