"""Base scenarios as TOML tables, and parameters set into them by their dotted keys.

A study varies the keys of a scenario file, so every base is read as its tables: a scenario file
as parsed, a built-in name as its file form (:data:`BUILTIN_FILES`, the files of
``examples/scenarios`` shipped in :mod:`predik.sweep.base_files`; a test keeps them equal).
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ..exceptions import ScenarioError
from ..scenarios.builtin import builtin_scenarios
from ..scenarios.loader import scenario_from_dict
from ..scenarios.scenario import Scenario
from .study import RUN_KEYS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

BASES_PACKAGE = "predik.sweep.base_files"
BUILTIN_FILES: dict[str, str] = {
    "paper-planar4": "paper_planar4.toml",
    "panda-circle": "panda_circle.toml",
    "ur5-line": "ur5_line.toml",
}
"""Built-in scenario → its file form in :mod:`predik.sweep.base_files`."""

Table = dict[str, Any]


@dataclass(frozen=True)
class BaseScenario:
    """A base scenario of a study, as the tables of its file.

    Attributes:
        label: The base as the study names it (a built-in name or a path as written).
        data: The scenario file's tables.
        base_dir: Folder of the file, where its relative paths (a URDF) are read; None for a
            built-in.
    """

    label: str
    data: Table
    base_dir: str | None = None

    @property
    def default_name(self) -> str:
        """The scenario's name when its file gives none: the file name without ``.toml``."""
        return Path(self.label).stem

    def scenario(self, data: Table | None = None) -> Scenario:
        """Build the scenario of ``data`` (default the base's own tables).

        Raises:
            ScenarioError: What the scenario loader refuses.
        """
        folder = None if self.base_dir is None else Path(self.base_dir)
        return scenario_from_dict(
            self.data if data is None else data, self.default_name, base_dir=folder
        )


def load_base(label: str, folder: Path | None = None) -> BaseScenario:
    """The base ``label``: a built-in with a file form, or a scenario file.

    Args:
        label: A built-in name (:data:`BUILTIN_FILES`) or the path of a scenario file.
        folder: Where a relative path is read from (the study file's folder); None: the
            working directory.

    Raises:
        ScenarioError: A built-in without a file form, a missing or malformed file.
    """
    if label in BUILTIN_FILES:
        text = resources.files(BASES_PACKAGE).joinpath(BUILTIN_FILES[label]).read_text("utf-8")
        return BaseScenario(label, tomllib.loads(text))
    path = Path(label)
    if not path.is_absolute() and folder is not None:
        path = folder / path
    if not path.is_file():
        if path.suffix != ".toml" and label in builtin_scenarios():
            raise ScenarioError(
                f"base {label!r}: this built-in has no file form to vary (the bases with one: "
                f"{', '.join(BUILTIN_FILES)}); write the scenario as a file and give its path"
            )
        raise ScenarioError(
            f"base {label!r} is neither a built-in scenario with a file form "
            f"({', '.join(BUILTIN_FILES)}) nor a scenario file ({str(path)!r} does not exist)"
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"base {label!r}: cannot read {str(path)!r}: {error}") from error
    return BaseScenario(label, data, str(path.parent.resolve()))


def set_key(data: Table, key: str, value: Any) -> None:
    """Set the scenario key ``key`` (a dotted path, ``"controller.grid.n_control"``) in place.

    Missing tables on the way are created.

    Raises:
        ScenarioError: If a part of the path holds a value that is no table (``grid =
            "table1"`` under ``controller.grid.n_control``).
    """
    *tables, last = key.split(".")
    node = data
    for depth, part in enumerate(tables):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            held = ".".join(tables[: depth + 1])
            raise ScenarioError(
                f"parameter {key!r}: the base sets {held} = {child!r}, which is no table; vary "
                f"{held!r} itself or give the base a table there"
            )
        node = child
    node[last] = copy.deepcopy(value)


def scenario_data(base: Table, parameters: Mapping[str, Any], task: Table | None) -> Table:
    """The tables of one run: the base's, its task replaced, the parameters set.

    Args:
        base: The base's tables (not changed).
        parameters: Parameter → value; the run keys (:data:`RUN_KEYS`) are left out.
        task: A random task's ``[task]`` and ``[initial]`` tables (replacing the base's), or
            None for the base's own task.
    """
    data = copy.deepcopy(base)
    if task is not None:
        data.update(copy.deepcopy(task))
    for key, value in parameters.items():
        if key not in RUN_KEYS:
            set_key(data, key, value)
    return data
