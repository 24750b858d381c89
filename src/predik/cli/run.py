"""``predik run`` and ``predik scenarios``."""

from __future__ import annotations

from pathlib import Path

import click

from ..exceptions import PredikError
from ..scenarios.builtin import builtin_scenarios
from ..scenarios.scenario import controller_kinds
from ..simulation.loop import simulate
from .common import (
    console,
    duration_option,
    metrics_table,
    open_scenario,
    progress_bar,
    stdout_console,
    write_json,
)


@click.command()
@click.argument("scenario")
@click.option(
    "--controller",
    "kind",
    default="predictive",
    show_default=True,
    help="Controller kind: " + ", ".join(controller_kinds()) + " (more with extras).",
)
@click.option(
    "--order",
    type=click.IntRange(1, 3),
    default=None,
    help="Integrator order k (default: the scenario's).",
)
@duration_option
@click.option(
    "--json",
    "json_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the metrics as JSON here.",
)
@click.option(
    "--plots",
    "plots_dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Write PNG figures (joint q, q̇, q̈, task error) into this folder.",
)
@click.option(
    "--log",
    "log_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the full log of the run (.npz).",
)
def run(
    scenario: str,
    kind: str,
    order: int | None,
    duration: float | None,
    json_path: str | None,
    plots_dir: str | None,
    log_path: str | None,
) -> None:
    """Run a controller in closed loop on SCENARIO (a built-in name or a TOML file)."""
    spec = open_scenario(scenario)
    try:
        controller = spec.make_controller(kind, order)
        k = controller.order
        cycles = round((duration or spec.task.duration) / controller.sample_time)
        with progress_bar(f"{spec.name} · {kind} k={k}", cycles) as update:
            result = simulate(
                controller, spec.initial_state(k), duration, scenario=spec.name, progress=update
            )
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    stdout_console().print(metrics_table([result.metrics], title=f"{spec.name}"))
    if result.interrupted:
        console.print("[yellow]interrupted: the metrics and files cover the cycles run so far")
    if json_path:
        write_json(json_path, result.metrics)
        console.print(f"metrics written to {json_path}")
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        result.log.save(log_path)
        console.print(f"log written to {log_path}")
    if plots_dir:
        from ..plots.timeseries import save_run_figures

        for path in save_run_figures(result, spec, plots_dir):
            console.print(f"figure written to {path}")


@click.command()
def scenarios() -> None:
    """List the built-in scenarios."""
    for name, description in builtin_scenarios().items():
        click.echo(f"{name:20s} {description}")
