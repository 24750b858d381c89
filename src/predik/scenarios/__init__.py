"""Scenarios: the built-ins (the paper's planar arm first) and the TOML loader."""

from . import baselines as baselines  # registers the local-qp and pinv controllers
from .builtin import builtin_scenarios, get_builtin, paper_bounds, register_scenario
from .loader import load_scenario, register_robot_type, register_task_type, scenario_from_dict
from .scenario import Scenario, controller_kinds, register_controller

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
