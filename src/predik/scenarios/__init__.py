"""Scenarios: the built-ins (the paper's planar arm first) and the TOML loader.

With the ``[robots]`` extra, :mod:`predik.scenarios.robots` adds the URDF robot type ``"urdf"``,
the task type ``"pose"``, the controller kind ``"pink"`` and the built-ins ``panda-circle`` and
``ur5-line``. It imports Pinocchio, so it is imported on first use only: the entries below stand
for its builders until then (``import predik`` never imports Pinocchio).
"""

from __future__ import annotations

import sys
from importlib.util import find_spec as _find_spec
from typing import Any

from ..controllers.base import Controller
from ..limits.bounds import JointBounds
from ..robots.base import Robot
from ..tasks.task import Task
from . import baselines as baselines  # registers the local-qp and pinv controllers
from .builtin import builtin_scenarios, get_builtin, paper_bounds, register_scenario
from .loader import load_scenario, register_robot_type, register_task_type, scenario_from_dict
from .scenario import Scenario, controller_kinds, register_controller, register_peer_baseline

__all__ = [
    "Scenario",
    "builtin_scenarios",
    "controller_kinds",
    "get_builtin",
    "load_scenario",
    "paper_bounds",
    "register_controller",
    "register_robot_type",
    "register_scenario",
    "register_task_type",
    "scenario_from_dict",
]


def _urdf_robot(table: dict[str, Any]) -> tuple[Robot, JointBounds | None]:
    """``[robot] type = "urdf"``: :func:`predik.scenarios.robots._urdf_robot`, imported here."""
    from . import robots

    return robots._urdf_robot(table)


def _pose_task(table: dict[str, Any], robot: Robot) -> Task:
    """``[task] type = "pose"``: :func:`predik.scenarios.robots._pose_task`, imported here."""
    from . import robots

    return robots._pose_task(table, robot)


def _pink(scenario: Scenario, order: int | None) -> Controller:
    """Controller kind ``"pink"``: :func:`predik.scenarios.robots._pink`, imported here."""
    from . import robots

    return robots._pink(scenario, order)


def _has_urdf_robot(scenario: Scenario) -> bool:
    """Whether the scenario's robot is a :class:`~predik.robots.pinocchio.PinocchioRobot`."""
    # A PinocchioRobot exists only once its module is imported: no need to import Pinocchio here.
    module = sys.modules.get("predik.robots.pinocchio")
    return module is not None and isinstance(scenario.robot, module.PinocchioRobot)


if _find_spec("pinocchio") is not None:  # the [robots] extra is installed
    register_robot_type("urdf", _urdf_robot)
    register_task_type("pose", _pose_task)
    register_controller("pink", _pink)
    register_peer_baseline("pink", 1, _has_urdf_robot)
