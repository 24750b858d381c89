"""Scenarios: the built-ins (the paper's planar arm first) and the TOML loader."""

from .builtin import builtin_scenarios, get_builtin, paper_bounds, register_scenario
from .scenario import Scenario, controller_kinds, register_controller

__all__ = [
    "Scenario",
    "builtin_scenarios",
    "controller_kinds",
    "get_builtin",
    "paper_bounds",
    "register_controller",
    "register_scenario",
]
