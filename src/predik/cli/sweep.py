"""``predik sweep``: a study over scenarios × settings × random tasks, on Dask."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import click
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from ..exceptions import PredikError
from .common import console, stdout_console
from .entry import exit_interrupted

LINE_INTERVAL = 5.0
"""Seconds between progress lines without a terminal [s]."""


@click.command()
@click.argument("study")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    required=True,
    help="Folder for runs/, results.parquet, summary.md, summary.json and the figures "
    "(created; the runs already in it are skipped).",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="A running Dask scheduler (tcp://host:8786); default: a local cluster.",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Worker processes of the local cluster (default: one per processor).",
)
@click.option("--sequential", is_flag=True, help="Make the runs in this process, without Dask.")
@click.option("--retry-failed", is_flag=True, help="Make the runs stored with an error again.")
def sweep(
    study: str,
    out_dir: str,
    scheduler: str | None,
    workers: int | None,
    sequential: bool,
    retry_failed: bool,
) -> None:
    """Run STUDY (a built-in study name or a study file, .toml) and summarise it.

    Every run is stored in OUT/runs as it finishes: a study interrupted (Ctrl-C) and started
    again makes only the runs not done (exit code 130 on Ctrl-C). A run that fails is a row
    with its error; the study goes on. Built-in studies: random-targets,
    panda-control-instants (docs/sweep.md).
    """
    from ..sweep.runner import run_study
    from ..sweep.study import load_study

    if sequential and (scheduler or workers):
        raise click.UsageError("--sequential makes the runs here: leave out --scheduler/--workers")
    if scheduler and workers:
        raise click.UsageError("--workers sizes the local cluster: leave it out with --scheduler")
    try:
        spec = load_study(study)
        with _progress(spec.name) as update:
            result = run_study(
                spec,
                out_dir,
                scheduler=scheduler,
                workers=workers,
                use_dask=not sequential,
                retry_failed=retry_failed,
                progress=update,
            )
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    except KeyboardInterrupt:
        console.print(
            f"interrupted: the runs finished are stored in {escape(out_dir)}/runs; the same "
            "command resumes the study",
            style="yellow",
            highlight=False,
        )
        exit_interrupted(None)
    out = stdout_console()
    out.print(
        f"{spec.name}: {len(result.rows)} runs, {result.made} made now in "
        f"{result.wall_time_s:.1f} s, {result.skipped} already done, "
        f"{len(result.failed)} failed",
        highlight=False,
    )
    for summary in result.summaries:
        out.print(
            f"  {escape(summary.setting)}: success {100.0 * summary.rates['success']:.0f} % "
            f"of {summary.runs}",
            highlight=False,
        )
    errors: dict[str, int] = {}
    for row in result.failed:
        errors[str(row["error"])] = errors.get(str(row["error"]), 0) + 1
    for message, count in list(errors.items())[:5]:
        console.print(f"{count} × {escape(message)}", style="red", highlight=False)
    if result.lost:
        console.print(
            f"{result.lost} runs lost with their worker: start the study again to make them",
            style="yellow",
        )
    for path in result.unreadable:
        console.print(f"unreadable run file made again: {escape(str(path))}", style="yellow")
    for path in result.files:
        out.print(f"wrote {escape(str(path))}", highlight=False)


@contextmanager
def _progress(name: str) -> Iterator[Any]:
    """A progress bar over the runs (lines every few seconds without a TTY)."""
    if not console.is_terminal:
        start = last = time.monotonic()
        failed = 0

        def line(done: int, total: int, row: dict[str, Any]) -> None:
            nonlocal last, failed
            failed += row.get("error") is not None
            now = time.monotonic()
            if now - last >= LINE_INTERVAL or done == total:
                last = now
                click.echo(
                    f"{name}: {done}/{total} runs ({100.0 * done / total:.0f} %), {failed} "
                    f"failed, {now - start:.0f} s",
                    err=True,
                )

        yield line
        return
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs · {task.fields[failed]} failed"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    ) as progress:
        task_id = progress.add_task(escape(name), total=None, failed=0)
        failed = 0

        def update(done: int, total: int, row: dict[str, Any]) -> None:
            nonlocal failed
            failed += row.get("error") is not None
            progress.update(task_id, completed=done, total=total, failed=failed)

        yield update
