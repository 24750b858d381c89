"""``predik compare``: every controller on one scenario, side by side (the paper's Figs. 1-4)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import click
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from ..comparison import (
    DEFAULT_RUNS,
    FIGURES,
    Comparison,
    RunSpec,
    comparison_files,
    paper_claims,
    run_comparison,
)
from ..exceptions import PredikError
from ..scenarios.scenario import Scenario, peer_baselines
from .common import (
    ProgressLines,
    console,
    duration_option,
    open_scenario,
    print_metrics,
    scenario_inputs,
)
from .outputs import OutputPlan, OutputWriter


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
    plan = OutputPlan(inputs=scenario_inputs(scenario))
    out = plan.folder("--out", out_dir, writes=("metrics.json", "metrics.md", *FIGURES))
    runs = DEFAULT_RUNS + peer_baselines(spec)
    try:
        comparison = _run(spec, runs, duration)
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    print_metrics(comparison.metrics, title=f"{spec.name}: compare")
    if spec.paper_claims:
        for name, value in paper_claims(comparison.metrics).items():
            console.print(f"{name}: {value:.4g}")
    if comparison.interrupted:
        console.print(f"[yellow]{comparison.interruption_note()}")
    outputs = [(name, _writing(write, out / name)) for name, write in comparison_files(comparison)]
    OutputWriter().write_all(outputs, interrupted=comparison.interrupted)


def _writing(write: Callable[[Path], None], path: Path) -> Callable[[], Path]:
    def action() -> Path:
        write(path)
        return path

    return action


def _run(spec: Scenario, runs: tuple[RunSpec, ...], duration: float | None) -> Comparison:
    """The comparison, with a progress bar per run (progress lines without a TTY)."""
    if not console.is_terminal:
        return run_comparison(spec, runs, duration=duration, progress=ProgressLines())
    with Progress(
        TextColumn("[bold]{task.description:<22}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} cycles"),
        TimeElapsedColumn(),
        console=console,
    ) as progress:
        tasks: dict[str, TaskID] = {
            f"{kind} k={order}": progress.add_task(f"{kind} k={order}", total=None)
            for kind, order in runs
        }

        def update(label: str, done: int, total: int) -> None:
            progress.update(tasks[label], completed=done, total=total)

        return run_comparison(spec, runs, duration=duration, progress=update)
