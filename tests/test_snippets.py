"""Every code block of the README, of docs/*.md and of the public docstrings runs as written.

A reader copies one block into a file and runs it: each Python block runs alone, in a fresh
namespace and an empty folder, with nothing but the public API. A shell block's ``crosschain``
commands run through ``crosschain.cli.main`` (exit status 0), its ``make`` targets exist in the
Makefile, and anything else is one of the few set-up commands listed here. A block that cannot
run as written (a fragment of a larger program) says so with ``<!-- snippet: partial -->`` on
the line before it; such blocks stay few (PARTIAL_MAX) and a partial Python block still compiles.
"""

from __future__ import annotations

import contextlib
import doctest
import importlib
import inspect
import io
import re
import shlex
import warnings
from dataclasses import dataclass
from pathlib import Path

import pytest

import crosschain
from crosschain.cli import main as cli_main

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PUBLIC_MODULES = ["crosschain", "crosschain.tuning", "crosschain.optimal", "crosschain.montecarlo",
                  "crosschain.plots", "crosschain.paper", "crosschain.systems", "crosschain.cli"]
PARTIAL_MAX = 3  # fragments a page shows on purpose (the C struct API in a robot's loop); the rest run
CODE = {"python", "sh", "c"}  # fenced languages that are code; "text" is a formula or an output
SETUP = ("source ", "python3 -m venv", "python -m venv", ".venv/bin/pip ", "pip ")  # the environment itself
_FENCE = re.compile(r"^```(?P<info>[^\n`]*)\n(?P<body>.*?)^```\s*$", re.S | re.M)
_PRIVATE = re.compile(r"\bcrosschain\._(?!generated\b)\w+")


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    lang: str
    body: str
    partial: bool

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def _blocks() -> list[Block]:
    out = []
    for page in PAGES:
        text = page.read_text()
        for m in _FENCE.finditer(text):
            info = m.group("info").strip()
            if info.startswith("{"):  # a MyST directive (toctree, include, ...): no code of its own
                continue
            line = text.count("\n", 0, m.start()) + 1
            before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
            lang = info.split()[0] if info else ""
            out.append(Block(page, line, lang, m.group("body"), "<!-- snippet: partial -->" in before))
    return out


BLOCKS = _blocks()
PYTHON = [b for b in BLOCKS if b.lang == "python" and not b.partial]
SHELL = [b for b in BLOCKS if b.lang == "sh" and not b.partial]


def _indented_blocks() -> list[str]:
    """Indented (4-space) code blocks outside fences and lists: code a reader cannot tell from a formula."""
    found = []
    for page in PAGES:
        lines, fenced, prev = page.read_text().splitlines(), False, ""
        for i, line in enumerate(lines):
            if line.startswith("```"):
                fenced = not fenced
            elif not fenced and line.startswith("    ") and i and not lines[i - 1].strip() \
                    and not re.match(r"\s*([-*]|\d+\.)\s", prev) and not prev.startswith("  "):
                found.append(f"{page.relative_to(ROOT)}:{i + 1}")
            if line.strip():
                prev = line
    return found


def test_every_fenced_block_names_its_language():
    """A bare fence hides whether it is code to run or a formula; indented code blocks likewise."""
    assert not _indented_blocks(), f"indented code blocks (fence them as python, sh or text): {_indented_blocks()}"
    bare = [b.id for b in BLOCKS if not b.lang]
    assert not bare, f"fenced blocks without a language (python, sh, c, or text for formulas): {bare}"
    unknown = [(b.id, b.lang) for b in BLOCKS if b.lang not in CODE | {"text"}]
    assert not unknown, f"unknown block languages: {unknown}"


def test_partial_blocks_are_few_and_python_ones_compile():
    """C on a page is a fragment of a machine's loop (the complete programs are docs/examples/*.c, built by
    tests/test_generated.py and tests/test_digital.py): it says so."""
    unmarked = [b.id for b in BLOCKS if b.lang == "c" and not b.partial]
    assert not unmarked, f"C blocks not marked partial: {unmarked}"
    partial = [b for b in BLOCKS if b.partial]
    assert len(partial) <= PARTIAL_MAX, [b.id for b in partial]
    for b in partial:
        if b.lang == "python":
            compile(b.body, b.id, "exec")
    assert len(PYTHON) >= 10, "the pages lost their Python examples"


@pytest.mark.parametrize("block", PYTHON, ids=[b.id for b in PYTHON])
def test_python_block_runs_alone(block, tmp_path, monkeypatch):
    assert not _PRIVATE.search(block.body), f"{block.id} uses a private module: {_PRIVATE.search(block.body)[0]}"
    monkeypatch.chdir(tmp_path)  # blocks write their figures where they run
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        exec(compile(block.body, block.id, "exec"), {"__name__": "__main__"})
    # a block a reader copies prints no warning (such as python-control's "X0 too short")
    loud = [f"{w.category.__name__}: {w.message}" for w in caught
            if issubclass(w.category, (UserWarning, RuntimeWarning))]
    assert not loud, f"{block.id} warns: {loud}"


def _commands(body: str) -> list[str]:
    """The shell commands of a block: continuation lines joined, comments dropped."""
    joined = re.sub(r"\\\n\s*", " ", body)
    return [line.split(" #", 1)[0].strip() for line in joined.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def _make_targets() -> set[str]:
    return set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), flags=re.M))


_CLI = re.compile(r"^(?:\.venv/bin/crosschain|crosschain|python3? -m crosschain)\s+")
_RAN: dict[str, int] = {}  # a command shown on several pages runs once


@pytest.mark.parametrize("block", SHELL, ids=[b.id for b in SHELL])
def test_shell_block_runs(block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    targets = _make_targets()
    for cmd in _commands(block.body):
        if cmd.startswith("make"):
            missing = [t for t in cmd.split()[1:] if t not in targets]
            assert not missing, f"{block.id}: no make target {missing}"
        elif _CLI.match(cmd):
            argv = shlex.split(_CLI.sub("", cmd))
            out = io.StringIO()
            if " ".join(argv) not in _RAN:
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
                    _RAN[" ".join(argv)] = cli_main(argv)
            status = _RAN[" ".join(argv)]
            assert status == 0, f"{block.id}: `{cmd}` exited {status}: {out.getvalue()[-400:]}"
        else:
            assert cmd.startswith(SETUP), f"{block.id}: `{cmd}` is neither crosschain, make nor set-up"


def _docstring_tests() -> list[doctest.DocTest]:
    finder = doctest.DocTestFinder(recurse=True, exclude_empty=True)
    seen, tests = set(), []
    for name in PUBLIC_MODULES:
        module = importlib.import_module(name)
        objs = [(name, module)] + [(f"{name}.{n}", getattr(module, n)) for n in getattr(module, "__all__", ())]
        for qualname, obj in objs:
            if not (inspect.isclass(obj) or inspect.isroutine(obj) or inspect.ismodule(obj)):
                continue  # constants carry their type's docstring
            # globs={}: an example sees only what it imports, as a reader's file would
            for t in finder.find(obj, qualname, module=False, globs={}):
                if t.examples and t.docstring not in seen:  # a re-exported name: one test
                    seen.add(t.docstring)
                    tests.append(t)
    return tests


DOCTESTS = _docstring_tests()


def test_public_docstrings_have_examples():
    assert len(DOCTESTS) >= 10


@pytest.mark.parametrize("test", DOCTESTS, ids=[t.name for t in DOCTESTS])
def test_docstring_example_runs_on_the_public_api(test, tmp_path, monkeypatch):
    private = [ex.source for ex in test.examples if _PRIVATE.search(ex.source)]
    assert not private, f"{test.name} uses a private module: {private}"
    monkeypatch.chdir(tmp_path)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    out = io.StringIO()
    result = runner.run(test, out=out.write)
    assert result.failed == 0, out.getvalue()


def test_gallery_uses_the_public_api_only():
    for script in sorted((ROOT / "docs" / "examples").glob("*.py")):
        m = _PRIVATE.search(script.read_text())
        assert m is None, f"{script.name} uses a private module: {m[0]}"
        assert "hasattr(crosschain" not in script.read_text(), f"{script.name} guards on a missing name"


def test_lazy_public_names_resolve():
    for name in crosschain._BACKENDS:
        assert name in crosschain.__all__ and getattr(crosschain, name) is not None
