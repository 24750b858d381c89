"""Which plant executes the commands, and what a physics plant reports (no MuJoCo import here).

:class:`PlantOptions` is what ``--plant``, ``--position-noise``, ``--velocity-noise`` and
``--command-delay`` (and a scenario file's ``plant``) set; :func:`make_plant` builds the robot
of one run from it (None: the exact integrator of :func:`~predik.simulation.simulate`).
:class:`PhysicsRobot` is the part of a plant the loop asks for after the run: the states it
really went through (not the noisy ones it reported) and :class:`PlantMetrics`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_flag, as_integer, as_number
from .metrics import PlantMetrics

if TYPE_CHECKING:
    from ..robots.base import Robot
    from .realtime import RobotInterface

PLANTS: tuple[str, ...] = ("integrator", "mujoco")
"""The plants a run can execute its commands on."""


@dataclass(frozen=True)
class PlantOptions:
    """The plant of a run and its imperfections.

    Attributes:
        kind: ``"integrator"`` (the exact chain of integrators) or ``"mujoco"`` (the robot's
            MuJoCo model under a joint-level controller, :mod:`predik.simulation.mujoco_plant`).
        position_noise: σ of the Gaussian noise on each measured q [rad or m] (MuJoCo only).
        velocity_noise: σ on each measured q̇ [rad/s or m/s] (MuJoCo only; a measured q̈,
            k = 3, is left without noise).
        command_delay: Execute each command one period late (MuJoCo only): the servo tracks
            the previous cycle's command, as a bus with one cycle of latency would.
        seed: Seed of the noise generator.
    """

    kind: str = "integrator"
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    command_delay: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in PLANTS:
            raise InvalidInputError(f"plant must be one of {', '.join(PLANTS)}, got {self.kind!r}")
        for name in ("position_noise", "velocity_noise"):
            value = as_number(name, getattr(self, name))
            if not np.isfinite(value) or value < 0.0:
                raise InvalidInputError(
                    f"{name} must be a finite standard deviation >= 0, got {value!r}"
                )
        as_flag("command_delay", self.command_delay)
        as_integer("seed", self.seed)
        if self.kind == "integrator" and self.imperfect:
            raise InvalidInputError(
                "sensor noise and command delay need the MuJoCo plant (plant = 'mujoco'): the "
                "integrator plant is exact"
            )

    @classmethod
    def from_value(cls, value: Any) -> PlantOptions:
        """A scenario file's ``plant``: a name, or a table with ``type`` and the fields above.

        ``plant = "mujoco"``, or ``[plant]`` with ``type = "mujoco"``, ``position_noise = 1e-4``.

        Raises:
            InvalidInputError: Not a name or a table, an unknown key, or a bad value.
        """
        if isinstance(value, str):
            return cls(kind=value)
        if not isinstance(value, dict):
            raise InvalidInputError(
                f"plant must be a name ({', '.join(PLANTS)}) or a table, got {value!r}"
            )
        table = dict(value)
        allowed = ("type", *(f.name for f in fields(cls) if f.name != "kind"))
        unknown = sorted(set(table) - set(allowed))
        if unknown:
            raise InvalidInputError(
                f"unknown key {unknown[0]!r} in [plant]; allowed: {', '.join(allowed)}"
            )
        kind = table.pop("type", "integrator")
        return cls(kind=kind, **table)

    @property
    def imperfect(self) -> bool:
        """Whether noise or delay is asked for."""
        return bool(self.position_noise or self.velocity_noise or self.command_delay)


@runtime_checkable
class PhysicsRobot(Protocol):
    """A plant that reports what it executed (the MuJoCo plant)."""

    def executed_states(self) -> FloatArray:
        """The true states ξ after each period, the initial one first, ``(writes + 1, n, k)``."""
        ...

    def plant_metrics(self) -> PlantMetrics:
        """``plant``, ``torque_peak_ratio`` and ``command_tracking_error_max``."""
        ...


def make_plant(
    options: PlantOptions | None,
    robot: Robot,
    xi0: ArrayLike,
    order: int,
    sample_time: float,
) -> RobotInterface | None:
    """The robot one run's commands go to: None for the integrator (simulate's default).

    Raises:
        InvalidInputError: MuJoCo is asked for and not installed, or the robot has no MuJoCo
            model (:func:`~predik.robots.mujoco.mujoco_model`).
    """
    if options is None or options.kind == "integrator":
        return None
    from .mujoco_plant import MujocoRobot

    return MujocoRobot.for_robot(robot, order, xi0, sample_time, options)
