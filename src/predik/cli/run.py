"""``predik run`` and ``predik scenarios``."""

from __future__ import annotations

from pathlib import Path

import click

from ..exceptions import PredikError
from ..scenarios.builtin import builtin_scenarios
from ..scenarios.scenario import Scenario, controller_kinds
from ..simulation.loop import RunResult, simulate
from ..simulation.physics import make_plant
from .common import (
    duration_option,
    open_scenario,
    print_metrics,
    print_realtime,
    progress_bar,
    scenario_inputs,
    write_json,
)
from .outputs import Output, OutputPlan, OutputWriter
from .plant import chosen_plant, plant_options
from .view import require_viewer, scenario_reference, write_run_page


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
@click.option(
    "--html",
    "html_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write a page that replays the run in 3-D (one HTML file; the [viewer] extra).",
)
@click.option(
    "--realtime",
    is_flag=True,
    help="Pace the loop at the sample rate on the wall clock; report deadline misses and latency.",
)
@plant_options
@click.option(
    "--video",
    "video_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Render the run offscreen with MuJoCo: .mp4 (with imageio-ffmpeg) or .gif "
    "(the [mujoco] extra; MUJOCO_GL=egl without a display).",
)
def run(
    scenario: str,
    kind: str,
    order: int | None,
    duration: float | None,
    json_path: str | None,
    plots_dir: str | None,
    log_path: str | None,
    html_path: str | None,
    realtime: bool,
    plant: str | None,
    position_noise: float | None,
    velocity_noise: float | None,
    command_delay: bool,
    noise_seed: int | None,
    video_path: str | None,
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
    if html_path:
        require_viewer("--html")
    page = plan.file("--html", html_path) if html_path else None
    video = plan.file("--video", video_path) if video_path else None
    options = chosen_plant(
        spec.plant, plant, position_noise, velocity_noise, command_delay, noise_seed
    )
    try:
        if video is not None:  # refused before the run: a suffix or an encoder missing
            from ..plots.video import video_format  # imports MuJoCo: only when asked

            video_format(video)
        controller = spec.make_controller(kind, order)
        k = controller.order
        robot = make_plant(options, spec.robot, spec.initial_state(k), k, controller.sample_time)
        duration = spec.run_duration if duration is None else duration
        cycles = round(duration / controller.sample_time)
        with progress_bar(f"{spec.name} · {kind} k={k}", cycles) as update:
            result = simulate(
                controller,
                spec.initial_state(k),
                duration,
                scenario=spec.name,
                progress=update,
                range_reference=spec.range_reference,
                record_prediction=bool(html_path or log_path),  # the page's ghost path
                assumed_bounds=spec.assumed_bounds,
                realtime=realtime,
                robot=robot,
                collision=spec.collision,
            )
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    print_metrics([result.metrics], title=f"{spec.name}")
    if "realtime" in result.metrics:
        print_realtime(result.metrics["realtime"], result.metrics["cycles"])
    result.log.scenario = scenario_reference(scenario)  # what predik view reopens
    outputs: list[Output] = []
    if json_file is not None:
        outputs.append(("metrics", lambda: write_json(json_file, result.metrics)))
    if log_file is not None:
        outputs.append(("log", lambda: result.log.save(log_file)))
    if plots is not None:
        outputs.append(("figures", lambda: _save_figures(result, spec, plots)))
    if page is not None:
        outputs.append(("page", lambda: write_run_page(page, spec, result.log)))
    if video is not None:
        outputs.append(("video", lambda: _save_video(video, spec, result)))
    OutputWriter().write_all(outputs, interrupted=result.interrupted)


def _save_video(path: Path, spec: Scenario, result: RunResult) -> Path:
    from ..plots.video import reference_path, render_video
    from ..robots.mujoco import mujoco_model

    return render_video(
        path,
        mujoco_model(spec.robot),
        result.log.positions,
        result.log.sample_time,
        reference_path(spec.task),
    )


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
