"""Helpers shared by the commands: loading scenarios, progress bars, tables, error handling."""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from ..exceptions import PredikError
from ..scenarios.loader import load_scenario
from ..scenarios.scenario import Scenario
from ..simulation.metrics import RunMetrics, render_metrics

console = Console(stderr=True)

duration_option = click.option(
    "--duration", type=float, default=None, help="Simulated time [s] (default: the task's)."
)


def stdout_console() -> Console:
    """Console for results: as wide as the terminal, or 160 columns when redirected."""
    out = Console()
    return out if out.is_terminal else Console(width=160)


def open_scenario(name_or_path: str) -> Scenario:
    """Load a scenario or exit with its error message."""
    try:
        return load_scenario(name_or_path)
    except PredikError as error:
        raise click.ClickException(str(error)) from error


@contextmanager
def progress_bar(description: str, total: int) -> Iterator[Any]:
    """A rich progress bar on stderr; yields a ``callback(done, total)``."""
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} cycles"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=False,
        disable=not console.is_terminal,
    ) as progress:
        task_id = progress.add_task(description, total=total)

        def update(done: int, expected: int) -> None:
            progress.update(task_id, completed=done, total=expected)

        yield update


def metrics_table(rows: Iterable[RunMetrics], title: str = "metrics") -> Table:
    """The metrics table of ``rows`` (one per run) as a rich table, the columns of metrics.md."""
    cells = render_metrics(rows)
    table = Table(title=title)
    for header in cells.headers:
        table.add_column(escape(header), justify="right")
    for row in cells.rows:
        table.add_row(*(escape(cell) for cell in row))
    return table


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON, creating the parent folder."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
