"""Names imported on first access, from modules that need an optional extra (Pinocchio).

``import predik`` needs none of the extras: the packages that export such names keep a table
``name -> module`` and resolve it here when the name is first used.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any


def lazy_attribute(package: str, table: dict[str, str], name: str) -> Any:
    """The attribute ``name`` of ``table[name]`` (a module relative to ``package``).

    Raises:
        AttributeError: ``name`` is not in the table (the usual message of a module).
        ImportError: Pinocchio is not installed; the message names the ``[robots]`` extra.
    """
    if name not in table:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    try:
        return getattr(import_module(table[name], package), name)
    except ModuleNotFoundError as error:
        if error.name != "pinocchio":
            raise
        raise ImportError(
            f'{name} needs Pinocchio, the [robots] extra: pip install "predik[robots]"'
        ) from error


def lazy_module(
    package: str, table: dict[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module hooks ``__getattr__`` and ``__dir__`` (PEP 562) of a package with lazy names.

    Args:
        package: The package's ``__name__``.
        table: Its lazy names, ``name -> module`` (relative to the package).
        namespace: Its ``globals()``: a name once imported is kept there.
    """

    def attribute(name: str) -> Any:
        value = lazy_attribute(package, table, name)
        namespace[name] = value
        return value

    def listing() -> list[str]:
        return sorted({*namespace, *table})

    return attribute, listing
