"""Sphinx configuration of the crosschain documentation (``make docs``; warnings are errors there).

Pages are Markdown (myst-parser); the API reference is generated from the numpydoc docstrings
(autosummary + numpydoc); the scripts of docs/examples/ are executed by sphinx-gallery and their
figures put in the pages.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # derive/ is not installed; crosschain comes from the (editable) install
sys.path.insert(0, str(DOCS))  # _gallery: the gallery's image scraper
os.environ.setdefault("MPLBACKEND", "Agg")

import crosschain  # noqa: E402

project = "crosschain"
author = "The crosschain developers"
copyright = "2026, The crosschain developers (MIT License)"
release = version = crosschain.__version__

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
templates_path = ["_templates"]
html_theme = "alabaster"
html_title = f"crosschain {release}"
html_theme_options = {"description": "Finite-time switched feedback for the cross-chained system",
                      "fixed_sidebar": True, "page_width": "1100px", "sidebar_width": "240px"}
html_static_path: list[str] = []
html_last_updated_fmt = None

exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "examples/GALLERY_HEADER.rst", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.md5"]

# Markdown: $...$ and $$...$$ maths, ::: fences, definition lists (the glossary), heading anchors
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# API reference: the public modules' __all__, documented from their numpydoc docstrings
autosummary_generate = True
autosummary_imported_members = True  # the public modules re-export names of private ones
autosummary_ignore_module_all = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
numpydoc_show_class_members = False  # autosummary lists them; numpydoc's table would repeat each one
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False


def _abbreviations() -> None:
    """The API tables show a docstring's first sentence; "Fig. 1" and "ref. [7]" do not end one."""
    import sphinx.ext.autosummary as autosummary

    extra = ("Fig.", "Figs.", "Sec.", "Eq.", "eq.", "ref.", "refs.", "cf.")
    autosummary.WELL_KNOWN_ABBREVIATIONS = (*autosummary.WELL_KNOWN_ABBREVIATIONS, *extra)


_abbreviations()

# modules of the reference: (module, what it is)
API_MODULES = [
    ("crosschain", "simulation, the switched feedback, transforms and the backends"),
    ("crosschain.tuning", "per-state tuning of the law's free design choices"),
    ("crosschain.optimal", "minimum-time steering, the yardstick of the law"),
    ("crosschain.montecarlo", "randomised check of finite-time convergence"),
    ("crosschain.plots", "figures and the animation of a run"),
    ("crosschain.paper", "Section IV: the paper's case and its timeline"),
    ("crosschain.systems", "the mechanical systems of Fig. 1 (rolling sphere)"),
]


# Example gallery: every docs/examples/*.py is executed by the build; figures land in the pages
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"\.py$",  # execute every example, not only plot_*.py
    "ignore_pattern": r"__init__\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "run_stale_examples": True,  # re-run every example each build: a code change must not leave stale output
    "only_warn_on_example_error": False,
    "matplotlib_animations": False,
    "image_scrapers": ("_gallery.scraper",),  # matplotlib's, after the label rule (units, no code names)
    "reset_modules": ("matplotlib",),
    "within_subsection_order": "FileNameSortKey",
    "write_computation_times": False,
    "show_memory": False,
    "show_signature": False,
}


def _write_reference() -> None:
    """docs/reference/index.md: the module list and the autosummary directive (read by autosummary's scan)."""
    ref = DOCS / "reference"
    ref.mkdir(exist_ok=True)
    table = "\n".join(f"- [`{name}`]({name}.rst): {what}" for name, what in API_MODULES)
    rows = "\n".join(f"   {name}" for name, _ in API_MODULES)
    text = (f"# API reference\n\nThe public modules and their `__all__`, from the numpydoc docstrings. "
            f"Names starting with `_` are private and may change.\n\n{table}\n\n"
            f"```{{eval-rst}}\n.. autosummary::\n   :toctree: .\n   :template: autosummary/module.rst\n\n{rows}\n```\n")
    index = ref / "index.md"
    if not index.is_file() or index.read_text() != text:  # unchanged sources keep incremental builds fast
        index.write_text(text)


_write_reference()
for _name in crosschain._BACKENDS:  # lazy names (module __getattr__) are not in dir()
    setattr(crosschain, _name, getattr(crosschain, _name))


_LITERAL = re.compile(r"(``.*?``)")
_LONE_STAR = re.compile(r"(?<![\w*\\])\*(?=\w[^*]*$)")  # *name with no closing star: not emphasis


def _plain_math(app, what, name, obj, options, lines: list[str]) -> None:
    """Docstrings write math in plain text (|x|, ||u||, *shape): keep it literal for reStructuredText.

    A pipe would start a substitution reference and a lone star emphasis; both are escaped
    outside ``literals``. Runs before numpydoc (priority 100 < 500).
    """
    type_doc = (type(obj).__doc__ or "").strip().splitlines()[:1]
    if what == "data" and lines[:1] == type_doc:  # a constant has no docstring of its own: not the tuple's
        lines.clear()
    for i, line in enumerate(lines):
        parts = _LITERAL.split(line)
        for j in range(0, len(parts), 2):  # even parts are outside ``...``
            parts[j] = _LONE_STAR.sub(r"\\*", parts[j].replace("|", r"\|"))
        lines[i] = "".join(parts)


def setup(app):
    app.connect("autodoc-process-docstring", _plain_math, priority=100)
    return {"parallel_read_safe": True}
