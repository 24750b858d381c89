"""``predik compare``: every controller on one scenario, side by side (the paper's Figs. 1-4)."""

from __future__ import annotations

from pathlib import Path

import click
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from ..comparison import DEFAULT_RUNS, paper_claims, run_comparison, write_comparison
from ..exceptions import PredikError
from ..scenarios.scenario import peer_baselines
from .common import console, duration_option, metrics_table, open_scenario, stdout_console


@click.command()
@click.argument("scenario")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    required=True,
    help="Folder for metrics.json, metrics.md and the figures (created).",
)
@duration_option
def compare(scenario: str, out_dir: str, duration: float | None) -> None:
    """Run predictive and local QP at k = 1 and 2, the pseudo-inverse (and pink) on SCENARIO.

    pink (``pip install "predik[robots]"``) joins on URDF robots.

    SCENARIO is a built-in name or a TOML file. Writes metrics.json, metrics.md and the figures
    fig1_arm.png, fig2_velocities_k1.png, fig3_velocities_k2.png, fig4_accelerations_k2.png and
    task_error.png into the --out folder.
    """
    spec = open_scenario(scenario)
    runs = DEFAULT_RUNS + peer_baselines(spec)
    with Progress(
        TextColumn("[bold]{task.description:<22}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} cycles"),
        TimeElapsedColumn(),
        console=console,
        disable=not console.is_terminal,
    ) as progress:
        tasks: dict[str, TaskID] = {
            f"{kind} k={order}": progress.add_task(f"{kind} k={order}", total=None)
            for kind, order in runs
        }

        def update(label: str, done: int, total: int) -> None:
            progress.update(tasks[label], completed=done, total=total)

        try:
            comparison = run_comparison(spec, runs, duration=duration, progress=update)
        except PredikError as error:
            raise click.ClickException(str(error)) from error
    stdout_console().print(metrics_table(comparison.metrics, title=f"{spec.name}: compare"))
    for name, value in paper_claims(comparison.metrics).items():
        console.print(f"{name}: {value:.4g}")
    for path in write_comparison(comparison, Path(out_dir)):
        console.print(f"written {path}")
