"""predik: predictive redundancy resolution for robot manipulators.

The method of "A Predictive Approach to Redundancy Resolution for Robot Manipulators": every
joint a chain of k integrators, prediction in continuous time over irregular instants, the task
constraint linearised along the previous prediction, joint bounds over the whole horizon, one QP
per cycle.

:class:`PinocchioRobot` and :class:`PinkController` (the ``[robots]`` extra) are imported on
first access, so that ``import predik`` needs no Pinocchio and does not load it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .controllers import (
    Controller,
    Level,
    LocalQPConfig,
    LocalQPController,
    PredictiveConfig,
    PredictiveController,
    PseudoInverseConfig,
    PseudoInverseController,
    StepResult,
)
from .costs import InputEffort, JointRangeAvailability, MinimumEffort, StateTracking, paper_cost
from .exceptions import (
    InfeasibleProblemError,
    InvalidInputError,
    PredikError,
    RobotModelError,
    ScenarioError,
    SolverError,
    WorkspaceError,
)
from .extras import lazy_module, robots_installed
from .limits import JointBounds
from .model import PredictionModel
from .qp import QuadraticProgram, solve_qp
from .robots import PlanarArm, Robot, closest_configuration
from .scenarios import Scenario, builtin_scenarios, get_builtin, load_scenario
from .simulation import RunLog, RunResult, simulate
from .tasks import (
    CartesianReference,
    Circle,
    FixedOrientation,
    Line,
    OrientationReference,
    PoseTask,
    PositionTask,
    Quintic,
    SlerpOrientation,
    Task,
    Trapezoidal,
    Waypoints,
)
from .timegrid import TimeGrid

if TYPE_CHECKING:
    from .controllers.pink_ik import PinkController as PinkController
    from .robots.pinocchio import PinocchioRobot as PinocchioRobot

__version__ = "0.1.0"

# Imported on first access: name -> sub-package that holds it (needs the [robots] extra).
_LAZY = {"PinkController": ".controllers", "PinocchioRobot": ".robots"}

__all__ = [
    "CartesianReference",
    "Circle",
    "Controller",
    "FixedOrientation",
    "InfeasibleProblemError",
    "InputEffort",
    "InvalidInputError",
    "JointBounds",
    "JointRangeAvailability",
    "Level",
    "Line",
    "LocalQPConfig",
    "LocalQPController",
    "MinimumEffort",
    "OrientationReference",
    "PlanarArm",
    "PoseTask",
    "PositionTask",
    "PredictionModel",
    "PredictiveConfig",
    "PredictiveController",
    "PredikError",
    "PseudoInverseConfig",
    "PseudoInverseController",
    "QuadraticProgram",
    "Quintic",
    "Robot",
    "RobotModelError",
    "RunLog",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SlerpOrientation",
    "SolverError",
    "StateTracking",
    "StepResult",
    "Task",
    "TimeGrid",
    "Trapezoidal",
    "Waypoints",
    "WorkspaceError",
    "__version__",
    "builtin_scenarios",
    "closest_configuration",
    "get_builtin",
    "load_scenario",
    "paper_cost",
    "simulate",
    "solve_qp",
]

if robots_installed():  # so that ``from predik import *`` works without it
    __all__ += list(_LAZY)


__getattr__, __dir__ = lazy_module(__name__, _LAZY, globals())
