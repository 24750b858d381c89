"""The runs already made, stored one small JSON file per run under ``DIR/runs``.

Each finished run is written at once (to a temporary file then renamed, so a file is complete
or absent): a study interrupted and started again skips the runs whose file is there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import InvalidInputError

RUNS_FOLDER = "runs"


@dataclass
class RunStore:
    """The folder of finished runs of a study.

    Attributes:
        folder: ``DIR/runs``.
        unreadable: Files found but not readable as a run (left out of :meth:`done`: their runs
            are made again and the files overwritten).
    """

    folder: Path
    unreadable: list[Path] = field(default_factory=list)

    @classmethod
    def at(cls, out: str | Path) -> RunStore:
        """The store of the output folder ``out`` (created).

        Raises:
            InvalidInputError: If ``out`` or ``out/runs`` exists and is no folder.
        """
        folder = Path(out) / RUNS_FOLDER
        for path in (Path(out), folder):
            if path.exists() and not path.is_dir():
                raise InvalidInputError(f"{str(path)!r} exists and is no folder; give a folder")
        folder.mkdir(parents=True, exist_ok=True)
        return cls(folder)

    def path(self, run_id: str) -> Path:
        """The file of one run."""
        return self.folder / f"{run_id}.json"

    def done(self) -> dict[str, dict[str, Any]]:
        """``{run_id: row}`` of every readable run file."""
        self.unreadable = []
        rows: dict[str, dict[str, Any]] = {}
        for path in sorted(self.folder.glob("*.json")):
            try:
                row = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError):
                self.unreadable.append(path)
                continue
            if not isinstance(row, dict) or row.get("run_id") != path.stem:
                self.unreadable.append(path)
                continue
            rows[path.stem] = row
        return rows

    def save(self, row: dict[str, Any]) -> Path:
        """Write one run's row (atomically); return its file."""
        path = self.path(str(row["run_id"]))
        partial = path.with_name(path.name + ".partial")
        partial.write_text(json.dumps(row, sort_keys=True) + "\n", encoding="utf-8")
        partial.replace(path)
        return path
