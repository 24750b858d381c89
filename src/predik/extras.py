"""Names imported on first access, from modules that need an optional extra (Pinocchio).

``import predik`` needs none of the extras: the packages that export such names keep a table
``name -> module`` and resolve it here when the name is first used.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from importlib.util import find_spec
from typing import Any


def robots_installed() -> bool:
    """Whether Pinocchio, the ``[robots]`` extra, is installed (looked for, not imported)."""
    return find_spec("pinocchio") is not None


def import_from(
    module: str,
    attribute: str,
    what: str,
    package: str | None = None,
    error: type[Exception] = ImportError,
) -> Any:
    """``getattr(import_module(module, package), attribute)``, naming the extra if it is missing.

    Args:
        module: The module (relative to ``package`` if it starts with a dot).
        attribute: The name to take from it.
        what: The thing in words, for the message (``"PinkController"``, ``"controller 'pink'"``).
        package: The package of a relative ``module``.
        error: The exception raised when Pinocchio is missing.

    Raises:
        error: ``{what} needs Pinocchio, the [robots] extra: pip install "predik[robots]"``.
    """
    try:
        return getattr(import_module(module, package), attribute)
    except ModuleNotFoundError as missing:
        if missing.name != "pinocchio":
            raise
        raise error(
            f'{what} needs Pinocchio, the [robots] extra: pip install "predik[robots]"'
        ) from missing


def lazy_attribute(package: str, table: dict[str, str], name: str) -> Any:
    """The attribute ``name`` of ``table[name]`` (a module relative to ``package``).

    Raises:
        AttributeError: ``name`` is not in the table (the usual message of a module).
        ImportError: Pinocchio is not installed; the message names the ``[robots]`` extra.
    """
    if name not in table:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    return import_from(table[name], name, name, package)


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
