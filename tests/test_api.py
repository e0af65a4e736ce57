"""The public surface: what __all__ promises is documented (numpydoc), typed and runnable."""

from __future__ import annotations

import dataclasses
import doctest
import enum
import inspect

import pytest

import crosschain
import crosschain._core.design
import crosschain._law.feedback

# enums (Gamma, Mode) are value types: calling one looks a value up; their docs list Attributes
PUBLIC = [name for name in crosschain.__all__ if callable(getattr(crosschain, name))
          and not (inspect.isclass(getattr(crosschain, name)) and issubclass(getattr(crosschain, name), enum.Enum))]
ENUMS = [name for name in crosschain.__all__ if inspect.isclass(getattr(crosschain, name))
         and issubclass(getattr(crosschain, name), enum.Enum)]


@pytest.mark.parametrize("name", PUBLIC)
def test_public_callables_have_numpydoc(name):
    obj = getattr(crosschain, name)
    doc = inspect.getdoc(obj)
    assert doc, f"{name} has no docstring"
    target = obj.__init__ if inspect.isclass(obj) else obj
    params = [p for p in inspect.signature(target).parameters if p not in ("self", "cls")]
    section = "Attributes\n----------" if dataclasses.is_dataclass(obj) else "Parameters\n----------"
    if params:
        assert section in doc, f"{name}: no numpydoc {section.splitlines()[0]} section"
        for p in params:
            assert p in doc, f"{name}: parameter {p} is not documented"


@pytest.mark.parametrize("name", [n for n in PUBLIC if inspect.isfunction(getattr(crosschain, n))])
def test_public_functions_have_type_hints(name):
    sig = inspect.signature(getattr(crosschain, name))
    assert sig.return_annotation is not inspect.Signature.empty, f"{name}: no return annotation"


def test_all_names_exist_and_are_unique():
    assert len(set(crosschain.__all__)) == len(crosschain.__all__)
    for name in crosschain.__all__:
        assert hasattr(crosschain, name), name


@pytest.mark.parametrize("name", ENUMS)
def test_public_enums_document_their_attributes(name):
    obj = getattr(crosschain, name)
    doc = inspect.getdoc(obj)
    props = [k for k, v in vars(obj).items() if isinstance(v, property)]
    assert props and "Attributes\n----------" in doc
    for p in props:
        assert p in doc, f"{name}: attribute {p} is not documented"


def test_enums_and_design_are_exported():
    assert {"Gamma", "Mode"} <= set(ENUMS) and "Design" in PUBLIC


@pytest.mark.parametrize("module", [crosschain, crosschain._law.feedback, crosschain._core.design])
def test_docstring_examples_run(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0 and result.failed == 0
