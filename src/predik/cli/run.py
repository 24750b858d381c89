"""``predik run`` and ``predik scenarios``."""

from __future__ import annotations

from pathlib import Path

import click

from ..exceptions import PredikError
from ..scenarios.builtin import builtin_scenarios
from ..scenarios.scenario import Scenario, controller_kinds
from ..simulation.loop import RunResult, simulate
from .common import (
    duration_option,
    open_scenario,
    print_metrics,
    progress_bar,
    scenario_inputs,
    write_json,
)
from .outputs import Output, OutputPlan, OutputWriter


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
    """Run a controller in closed loop on SCENARIO (a built-in name or a TOML file).

    Every output path is checked before the run; each output is written on its own. Exit
    code: 0, 1 if an output could not be written, 130 if the run was interrupted (Ctrl-C; the
    outputs then cover the cycles run).
    """
    spec = open_scenario(scenario)
    plan = OutputPlan(inputs=scenario_inputs(scenario))
    json_file = plan.file("--json", json_path) if json_path else None
    log_file = plan.file("--log", log_path) if log_path else None
    plots = plan.folder("--plots", plots_dir, _run_figures()) if plots_dir else None
    try:
        controller = spec.make_controller(kind, order)
        k = controller.order
        cycles = round((duration or spec.task.duration) / controller.sample_time)
        with progress_bar(f"{spec.name} · {kind} k={k}", cycles) as update:
            result = simulate(
                controller,
                spec.initial_state(k),
                duration,
                scenario=spec.name,
                progress=update,
                range_reference=spec.range_reference,
            )
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    print_metrics([result.metrics], title=f"{spec.name}")
    outputs: list[Output] = []
    if json_file is not None:
        outputs.append(("metrics", lambda: write_json(json_file, result.metrics)))
    if log_file is not None:
        outputs.append(("log", lambda: result.log.save(log_file)))
    if plots is not None:
        outputs.append(("figures", lambda: _save_figures(result, spec, plots)))
    OutputWriter().write_all(outputs, interrupted=result.interrupted)


def _save_figures(result: RunResult, spec: Scenario, folder: Path) -> list[Path]:
    from ..plots.timeseries import save_run_figures

    return save_run_figures(result, spec, folder)


def _run_figures() -> tuple[str, ...]:
    from ..plots.timeseries import RUN_FIGURES  # imports matplotlib: only when plots are asked

    return RUN_FIGURES


@click.command()
def scenarios() -> None:
    """List the built-in scenarios."""
    for name, description in builtin_scenarios().items():
        click.echo(f"{name:20s} {description}")
