"""Scenarios: the built-ins (the paper's planar arm first) and the TOML loader."""

from importlib.util import find_spec as _find_spec

from . import baselines as baselines  # registers the local-qp and pinv controllers
from .builtin import builtin_scenarios, get_builtin, paper_bounds, register_scenario
from .loader import load_scenario, register_robot_type, register_task_type, scenario_from_dict
from .scenario import Scenario, controller_kinds, register_controller

if _find_spec("pinocchio") is not None:  # the [robots] extra
    from . import robots as robots  # panda-circle, ur5-line, TOML "urdf"/"pose", pink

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
