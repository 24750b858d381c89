"""Scenarios: the built-ins (the paper's planar arm first) and the TOML loader.

Each registry is one table, name → factory: the built-in scenarios in
:mod:`predik.scenarios.builtin`, the controller kinds and peer baselines in
:mod:`predik.scenarios.scenario`, the robot and task types of the TOML files in
:mod:`predik.scenarios.loader`. The entries of the ``[robots]`` extra (the URDF robot type
``"urdf"``, the task type ``"pose"``, the controller kind ``"pink"``, the built-ins
``panda-circle`` and ``ur5-line``) live in :mod:`predik.scenarios.robots`, which imports
Pinocchio: the tables import it on first use only (``import predik`` never imports Pinocchio).
"""

from __future__ import annotations

from .builtin import builtin_scenarios, get_builtin, paper_bounds, register_scenario
from .loader import load_scenario, register_robot_type, register_task_type, scenario_from_dict
from .scenario import (
    Scenario,
    controller_kinds,
    peer_baselines,
    register_controller,
    register_peer_baseline,
)

__all__ = [
    "Scenario",
    "builtin_scenarios",
    "controller_kinds",
    "get_builtin",
    "load_scenario",
    "paper_bounds",
    "peer_baselines",
    "register_controller",
    "register_peer_baseline",
    "register_robot_type",
    "register_scenario",
    "register_task_type",
    "scenario_from_dict",
]
