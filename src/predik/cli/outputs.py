"""The files a command writes: checked before it runs, each written on its own.

A run can take minutes; an output path that cannot be written must not be found out after it.
:class:`OutputPlan` checks every path when the command starts (writable, not the scenario file,
no two outputs at one place) and :class:`OutputWriter` writes each output independently, so
that one failure loses nothing else and is reported with the exit code.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import click
from rich.markup import escape

from ..exceptions import PredikError
from .common import console
from .entry import exit_interrupted

EXIT_FAILED_OUTPUT = 1


@dataclass
class OutputPlan:
    """The outputs of one command, each checked when it is added.

    Args:
        inputs: Files the command reads (the scenario file): no output may be one of them.

    Raises (from :meth:`file` and :meth:`folder`):
        click.UsageError: The path is an input, another output's, or cannot be written; the
            message names the option and the reason.
    """

    inputs: Iterable[str | Path] = ()
    _taken: dict[Path, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._inputs = {_absolute(path) for path in self.inputs}

    def file(self, option: str, path: str) -> Path:
        """Check the file ``path`` of ``option``; its folder is created."""
        with _unusable_path(option, path):
            target = _absolute(path)
            self._claim(option, target)
            if target.is_dir():
                raise click.UsageError(f"{option} {path}: is a folder; give a file name")
            _probe_folder(option, path, target.parent)
            if target.exists() and not os.access(target, os.W_OK):
                raise click.UsageError(f"{option} {path}: the file exists and is not writable")
        return target

    def folder(self, option: str, path: str, writes: Iterable[str] = ()) -> Path:
        """Check (and create) the folder ``path`` of ``option``; ``writes``: its file names."""
        with _unusable_path(option, path):
            target = _absolute(path)
            if target.exists() and not target.is_dir():
                raise click.UsageError(f"{option} {path}: is a file; give a folder")
            self._claim(option, target)
            for name in writes:
                self._claim(f"{option} (its {name})", target / name)
            _probe_folder(option, path, target)
        return target

    def _claim(self, option: str, target: Path) -> None:
        if target in self._inputs:
            raise click.UsageError(
                f"{option} {target}: is the scenario file itself; write elsewhere"
            )
        if target in self._taken:
            raise click.UsageError(
                f"{option} and {self._taken[target]} both write {target}; give each its own path"
            )
        self._taken[target] = option


@contextmanager
def _unusable_path(option: str, given: str) -> Iterator[None]:
    """Turn an OSError of a path check into a usage error naming the option and the path.

    ``Path.exists`` and ``is_dir`` raise for some paths instead of answering False: a name
    longer than the file system allows (ENAMETOOLONG), a path through a file without search
    permission (EACCES), …
    """
    try:
        yield
    except OSError as error:
        reason = error.strerror or str(error)
        raise click.UsageError(
            f"{option} {given}: cannot use this path ({reason}); give another"
        ) from error


def _absolute(path: str | Path) -> Path:
    return Path(path).expanduser().resolve(strict=False)


def _probe_folder(option: str, given: str, folder: Path) -> None:
    """Create ``folder`` and check that a file can be created in it (removed at once)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".predik-probe-"):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        raise click.UsageError(f"{option} {given}: cannot write in {folder} ({reason})") from error


Output = tuple[str, Callable[[], Path | Iterable[Path]]]
"""``(what, write)``: an output in words, and the function that writes it and returns the
path or paths written."""


@dataclass
class OutputWriter:
    """Writes outputs one by one; a failure is reported and the others are still written."""

    failures: list[str] = field(default_factory=list)

    def write_all(self, outputs: Iterable[Output], interrupted: bool = False) -> None:
        """Write each output, then exit: 130 if interrupted, 1 if one failed, else return.

        Ctrl-C while writing stops the writing: the outputs not written are named.
        """
        pending = list(outputs)
        try:
            while pending:
                self.write(*pending[0])
                pending.pop(0)
        except KeyboardInterrupt:
            names = ", ".join(what for what, _ in pending)
            console.print(f"[yellow]interrupted while writing; not written: {names}")
            exit_interrupted(None)
        self.exit(interrupted)

    def write(self, what: str, action: Callable[[], Path | Iterable[Path]]) -> None:
        """Run ``action`` (which returns the path or paths it wrote) and report the result."""
        try:
            written = action()
        except (OSError, PredikError, ValueError) as error:
            self.failures.append(f"{what}: {error}")
            console.print(
                f"[red]could not write the {what}:[/red] {escape(str(error))}", soft_wrap=True
            )
            return
        for path in [written] if isinstance(written, Path) else written:
            console.print(f"{what} written to {escape(str(path))}", soft_wrap=True)

    def exit(self, interrupted: bool) -> None:
        """Leave with 130 if the run was interrupted, 1 if an output failed, else return."""
        if interrupted:
            console.print("[yellow]interrupted: the outputs cover the cycles run so far")
            exit_interrupted(None)
        if self.failures:
            raise SystemExit(EXIT_FAILED_OUTPUT)
