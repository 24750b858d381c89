"""``predik compare``: every controller on one scenario, side by side (the paper's Figs. 1-4)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import click
from rich.markup import escape
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from ..comparison import (
    FIGURES,
    Comparison,
    RunSpec,
    comparison_files,
    default_runs,
    paper_claims,
    run_comparison,
)
from ..exceptions import PredikError
from ..scenarios.scenario import Scenario
from .common import (
    ProgressLines,
    console,
    duration_option,
    open_scenario,
    print_metrics,
    scenario_inputs,
)
from .outputs import OutputPlan, OutputWriter
from .plant import chosen_plant, plant_options
from .view import COMPARISON_PAGE, VIEWER_EXTRA, viewer_installed, write_comparison_page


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
@plant_options
def compare(
    scenario: str,
    out_dir: str,
    duration: float | None,
    plant: str | None,
    position_noise: float | None,
    velocity_noise: float | None,
    command_delay: bool,
    noise_seed: int | None,
) -> None:
    """Run predictive and local QP at k = 1 and 2, the pseudo-inverse (and pink) on SCENARIO.

    pink (``pip install "predik[robots]"``) and mink (``pip install "predik[mujoco]"``) join
    on URDF robots. With ``--plant mujoco`` every run's commands are executed by the robot's
    MuJoCo model.

    SCENARIO is a built-in name or a TOML file. Writes metrics.json, metrics.md and the figures
    fig1_arm.png, fig2_velocities_k1.png, fig3_velocities_k2.png, fig4_accelerations_k2.png and
    task_error.png into the --out folder.
    """
    spec = open_scenario(scenario)
    plan = OutputPlan(inputs=scenario_inputs(scenario))
    page = viewer_installed()  # the page is optional: the [viewer] extra
    out = plan.folder(
        "--out",
        out_dir,
        writes=("metrics.json", "metrics.md", *FIGURES, *([COMPARISON_PAGE] if page else [])),
    )
    runs = default_runs(spec)
    spec.plant = chosen_plant(
        spec.plant, plant, position_noise, velocity_noise, command_delay, noise_seed
    )
    try:
        comparison = _run(spec, runs, duration, record_prediction=page)
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    print_metrics(comparison.metrics, title=f"{spec.name}: compare")
    if spec.paper_claims:
        for name, value in paper_claims(comparison.metrics).items():
            console.print(f"{name}: {value:.4g}")
    if comparison.interrupted:
        console.print(f"[yellow]{comparison.interruption_note()}")
    if comparison.failed:  # the others' results are written all the same
        console.print(escape(comparison.failure_note()), style="red", highlight=False)
    outputs = [(name, _writing(write, out / name)) for name, write in comparison_files(comparison)]
    if page and comparison.runs:
        logs = [(run.label, run.result.log) for run in comparison.runs]
        path = out / COMPARISON_PAGE
        outputs.append((COMPARISON_PAGE, lambda: write_comparison_page(path, spec, logs)))
    elif not page:
        console.print(
            f"{COMPARISON_PAGE} not written: {VIEWER_EXTRA}", highlight=False, markup=False
        )
    OutputWriter().write_all(outputs, interrupted=comparison.interrupted)
    if comparison.failed and not comparison.runs:
        raise click.ClickException("no controller could run (the errors above)")


def _writing(write: Callable[[Path], None], path: Path) -> Callable[[], Path]:
    def action() -> Path:
        write(path)
        return path

    return action


def _run(
    spec: Scenario, runs: tuple[RunSpec, ...], duration: float | None, record_prediction: bool
) -> Comparison:
    """The comparison, with a progress bar per run (progress lines without a TTY)."""
    if not console.is_terminal:
        return run_comparison(
            spec,
            runs,
            duration=duration,
            progress=ProgressLines(),
            record_prediction=record_prediction,
        )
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

        return run_comparison(
            spec, runs, duration=duration, progress=update, record_prediction=record_prediction
        )
