"""Meta-tests that keep the public API honest: documented, no ``**kwargs`` sinks."""

from __future__ import annotations

import inspect
import re

import pytest

import predik


def public_objects() -> list[tuple[str, object]]:
    return [(name, getattr(predik, name)) for name in predik.__all__ if not name.startswith("_")]


def documented_parameters(obj: object) -> tuple[list[str], str]:
    """The parameters a caller passes, and the docstring that must describe them."""
    if inspect.isclass(obj):
        target = obj.__init__  # type: ignore[misc]
        doc = inspect.getdoc(obj) or ""
    else:
        target = obj
        doc = inspect.getdoc(obj) or ""
    try:
        signature = inspect.signature(target)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return [], doc
    names = [
        p.name
        for p in signature.parameters.values()
        if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    return names, doc


@pytest.mark.parametrize(("name", "obj"), public_objects())
def test_public_object_has_a_docstring(name: str, obj: object) -> None:
    if isinstance(obj, str):  # __version__
        return
    assert (inspect.getdoc(obj) or "").strip(), f"{name} has no docstring"


@pytest.mark.parametrize(("name", "obj"), public_objects())
def test_every_public_parameter_is_documented(name: str, obj: object) -> None:
    if not callable(obj) or (inspect.isclass(obj) and issubclass(obj, BaseException)):
        return
    names, doc = documented_parameters(obj)
    missing = [p for p in names if not re.search(rf"\b{re.escape(p)}\b", doc)]
    assert not missing, f"{name}: parameters {missing} are not described in its docstring"


@pytest.mark.parametrize(("name", "obj"), public_objects())
def test_no_kwargs_sink(name: str, obj: object) -> None:
    if not callable(obj) or (isinstance(obj, type) and issubclass(obj, BaseException)):
        return
    if inspect.isclass(obj) and (obj.__init__ is object.__init__ or issubclass(obj, int)):
        return  # no constructor of its own (abstract bases, enums)
    target = obj.__init__ if inspect.isclass(obj) else obj  # type: ignore[misc]
    try:
        signature = inspect.signature(target)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return
    kinds = {p.kind for p in signature.parameters.values()}
    assert inspect.Parameter.VAR_KEYWORD not in kinds, f"{name} takes **kwargs"
