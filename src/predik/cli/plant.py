"""The plant options of ``predik run`` and ``predik compare``: ``--plant mujoco``, noise, delay."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any, TypeVar

import click

from ..exceptions import PredikError
from ..simulation.physics import PLANTS, PlantOptions

F = TypeVar("F", bound=Callable[..., Any])


def plant_options(command: F) -> F:
    """Add the plant's options to a command (its function receives them as keywords).

    ``--plant``, ``--position-noise``, ``--velocity-noise``, ``--command-delay`` and
    ``--noise-seed``.
    """
    options = (
        click.option(
            "--plant",
            type=click.Choice(PLANTS),
            default=None,
            help="What executes the commands: the exact integrator, or the robot's MuJoCo "
            "model under a computed-torque servo (the [mujoco] extra). Default: the "
            "scenario's (the integrator).",
        ),
        click.option(
            "--position-noise",
            type=click.FloatRange(min=0.0),
            default=None,
            help="σ of the noise on each measured q [rad] (MuJoCo plant).",
        ),
        click.option(
            "--velocity-noise",
            type=click.FloatRange(min=0.0),
            default=None,
            help="σ of the noise on each measured q̇ [rad/s] (MuJoCo plant).",
        ),
        click.option(
            "--command-delay",
            is_flag=True,
            default=False,
            help="Execute each command one period late (MuJoCo plant).",
        ),
        click.option("--noise-seed", type=int, default=None, help="Seed of the sensor noise."),
    )
    for option in reversed(options):
        command = option(command)
    return command


def chosen_plant(
    scenario_plant: PlantOptions,
    plant: str | None,
    position_noise: float | None,
    velocity_noise: float | None,
    command_delay: bool,
    noise_seed: int | None,
) -> PlantOptions:
    """The scenario's plant with what the command line sets replaced.

    Raises:
        click.ClickException: Noise or delay on the integrator plant.
    """
    given: dict[str, Any] = {
        "kind": plant,
        "position_noise": position_noise,
        "velocity_noise": velocity_noise,
        "command_delay": command_delay or None,
        "seed": noise_seed,
    }
    try:
        return replace(scenario_plant, **{k: v for k, v in given.items() if v is not None})
    except PredikError as error:
        raise click.ClickException(str(error)) from error
