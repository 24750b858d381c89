"""Helpers shared by the commands: loading scenarios, progress bars, tables, error handling."""

from __future__ import annotations

import json
import math
import time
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
from ..scenarios.scenario import Scenario, assumed_bounds_note
from ..simulation.metrics import TABLE_CAPTION, RealtimeStats, RunMetrics, render_metrics

console = Console(stderr=True)


def positive_seconds(
    ctx: click.Context, param: click.Parameter, value: float | None
) -> float | None:
    """Refuse ``nan``, ``inf``, 0 and negative durations (click's float accepts them)."""
    if value is not None and (not math.isfinite(value) or value <= 0.0):
        raise click.BadParameter(f"must be a positive, finite number of seconds, got {value!r}")
    return value


duration_option = click.option(
    "--duration",
    type=float,
    default=None,
    callback=positive_seconds,
    help="Simulated time [s] (default: the task's).",
)


def stdout_console() -> Console:
    """Console for results: as wide as the terminal, or 160 columns when redirected."""
    out = Console()
    return out if out.is_terminal else Console(width=160)


def open_scenario(name_or_path: str) -> Scenario:
    """Load a scenario or exit with its error message; warn of the bounds it assumes."""
    try:
        spec = load_scenario(name_or_path)
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    note = assumed_bounds_note(spec.assumed_bounds)
    if note:
        console.print(f"warning: {escape(note)}", style="yellow", highlight=False)
    return spec


class ProgressLines:
    """Progress as a short line on stderr every ``interval`` seconds, for runs without a TTY.

    Args:
        interval: Seconds between lines [s].
    """

    def __init__(self, interval: float = 5.0) -> None:
        self.interval = interval
        self._start = self._last = time.monotonic()
        self._shown: tuple[str, int] | None = None

    def __call__(self, label: str, done: int, total: int) -> None:
        """Print ``label: done/total cycles`` every ``interval`` seconds and when a run ends."""
        now = time.monotonic()
        if (now - self._last < self.interval and done < total) or self._shown == (label, done):
            return
        self._last, self._shown = now, (label, done)
        share = 100.0 * done / total if total else 100.0
        click.echo(
            f"{label}: {done}/{total} cycles ({share:.0f} %), {now - self._start:.0f} s",
            err=True,
        )


@contextmanager
def progress_bar(description: str, total: int) -> Iterator[Any]:
    """A rich progress bar on stderr (lines every few seconds without a TTY).

    Yields:
        ``callback(done, total)``.
    """
    if not console.is_terminal:
        lines = ProgressLines()
        yield lambda done, expected: lines(description, done, expected)
        return
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} cycles"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    ) as progress:
        task_id = progress.add_task(description, total=total)

        def update(done: int, expected: int) -> None:
            progress.update(task_id, completed=done, total=expected)

        yield update


def metrics_tables(
    rows: Iterable[RunMetrics], title: str = "metrics", width: int = 80
) -> list[Table]:
    """The metrics table of ``rows`` (one per run), the columns of metrics.md, as rich tables.

    The columns are split over as many tables as it takes to fit ``width`` characters, each
    starting with the controller and k, so that no cell is cut.
    """
    parts = render_metrics(rows).split(width)
    tables = []
    for number, cells in enumerate(parts, start=1):
        suffix = f" ({number}/{len(parts)})" if len(parts) > 1 else ""
        table = Table(title=escape(title + suffix))
        for header, column_width in zip(cells.headers, cells.widths, strict=True):
            table.add_column(escape(header), justify="right", width=column_width)
        for row in cells.rows:
            table.add_row(*(escape(cell) for cell in row))
        tables.append(table)
    return tables


def print_metrics(rows: Iterable[RunMetrics], title: str) -> None:
    """Print the metrics tables of ``rows`` and their caption on stdout, at its width."""
    out = stdout_console()
    for table in metrics_tables(rows, title, out.width):
        out.print(table)
    out.print(escape(TABLE_CAPTION), style="dim", highlight=False)


def write_json(path: str | Path, data: Any) -> Path:
    """Write JSON, creating the parent folder; return the path written."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return target


def scenario_inputs(name_or_path: str) -> list[Path]:
    """The files a scenario argument reads (none for a built-in name)."""
    path = Path(name_or_path)
    try:
        return [path] if path.is_file() else []
    except OSError:  # a name too long to be a file (open_scenario has said so already)
        return []


def print_realtime(stats: RealtimeStats, cycles: int) -> None:
    """One line: the paced loop's deadline misses and command latency."""
    latency = stats["latency_s"]
    misses = stats["deadline_misses"]
    share = 100.0 * misses / cycles if cycles else 0.0
    stdout_console().print(
        f"real time: {misses} deadline misses in {cycles} cycles ({share:.2f} %); latency "
        f"median {1e6 * latency['median']:.0f} µs, p99 {1e6 * latency['p99']:.0f} µs, "
        f"max {1e6 * latency['max']:.0f} µs",
        highlight=False,
    )
