"""Entries of the scenario tables that need the ``[robots]`` extra, imported on first use.

The scenario layer's tables map a name to a function: the controller kinds and the peer
baselines in :mod:`predik.scenarios.scenario`, the robot and task types of the TOML files in
:mod:`predik.scenarios.loader`. The entries of the ``[robots]`` extra live in
:mod:`predik.scenarios.robots`, which imports Pinocchio, so a table gives them as a string
``"module:function"`` (e.g. ``"predik.scenarios.robots:make_pink"``): reading a table imports
nothing (``import predik`` never imports Pinocchio), and :func:`resolve` imports the function
when it is first used.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

from ..exceptions import ScenarioError
from ..extras import import_from, robots_installed

T = TypeVar("T")


def installed(entry: object) -> bool:
    """Whether a table entry can be used: a function, or a string with Pinocchio installed.

    Pinocchio is looked for without being imported.
    """
    return not isinstance(entry, str) or robots_installed()


def names(table: Mapping[str, object], registered: Mapping[str, object]) -> tuple[str, ...]:
    """The names of ``table`` whose entries are :func:`installed`, then those of ``registered``.

    ``registered`` holds users' own entries (``register_*``): one of a name already in ``table``
    replaces that entry and keeps its place.
    """
    found = [name for name, entry in table.items() if installed(entry)]
    return tuple(dict.fromkeys([*found, *registered]))


def resolve(entry: T | str, what: str) -> T:
    """``entry`` itself, or the function that its ``"module:function"`` names, imported now.

    Args:
        entry: A table entry.
        what: The entry in words, for the message (``"controller 'pink'"``).

    Raises:
        ScenarioError: If the module needs Pinocchio and it is not installed:
            ``controller 'pink' needs Pinocchio, the [robots] extra: pip install "predik[robots]"``.
    """
    if not isinstance(entry, str):
        return entry
    module, function = entry.split(":")
    found: T = import_from(module, function, what, error=ScenarioError)
    return found
