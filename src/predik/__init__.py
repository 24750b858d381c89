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

from .extras import lazy_module, robots_installed

if TYPE_CHECKING:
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
    from .controllers.pink_ik import PinkController as PinkController
    from .costs import (
        InputEffort,
        JointRangeAvailability,
        MinimumEffort,
        StateTracking,
        paper_cost,
    )
    from .exceptions import (
        InfeasibleProblemError,
        InvalidInputError,
        PredikError,
        RobotModelError,
        ScenarioError,
        SolverError,
        WorkspaceError,
    )
    from .limits import JointBounds
    from .model import PredictionModel
    from .qp import QuadraticProgram, solve_qp
    from .robots import PlanarArm, Robot, closest_configuration
    from .robots.pinocchio import PinocchioRobot as PinocchioRobot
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

__version__ = "0.1.0"

# Imported on first access (PEP 562), so that ``import predik`` is quick (the command line
# answers Ctrl-C from its first instant) and needs no extra: name -> sub-package.
_LAZY = {
    "Controller": ".controllers",
    "Level": ".controllers",
    "LocalQPConfig": ".controllers",
    "LocalQPController": ".controllers",
    "PredictiveConfig": ".controllers",
    "PredictiveController": ".controllers",
    "PseudoInverseConfig": ".controllers",
    "PseudoInverseController": ".controllers",
    "StepResult": ".controllers",
    "InputEffort": ".costs",
    "JointRangeAvailability": ".costs",
    "MinimumEffort": ".costs",
    "StateTracking": ".costs",
    "paper_cost": ".costs",
    "InfeasibleProblemError": ".exceptions",
    "InvalidInputError": ".exceptions",
    "PredikError": ".exceptions",
    "RobotModelError": ".exceptions",
    "ScenarioError": ".exceptions",
    "SolverError": ".exceptions",
    "WorkspaceError": ".exceptions",
    "JointBounds": ".limits",
    "PredictionModel": ".model",
    "QuadraticProgram": ".qp",
    "solve_qp": ".qp",
    "PlanarArm": ".robots",
    "Robot": ".robots",
    "closest_configuration": ".robots",
    "Scenario": ".scenarios",
    "builtin_scenarios": ".scenarios",
    "get_builtin": ".scenarios",
    "load_scenario": ".scenarios",
    "RunLog": ".simulation",
    "RunResult": ".simulation",
    "simulate": ".simulation",
    "CartesianReference": ".tasks",
    "Circle": ".tasks",
    "FixedOrientation": ".tasks",
    "Line": ".tasks",
    "OrientationReference": ".tasks",
    "PoseTask": ".tasks",
    "PositionTask": ".tasks",
    "Quintic": ".tasks",
    "SlerpOrientation": ".tasks",
    "Task": ".tasks",
    "Trapezoidal": ".tasks",
    "Waypoints": ".tasks",
    "TimeGrid": ".timegrid",
}
# The names of the [robots] extra (Pinocchio), listed in __all__ only when it is installed.
_ROBOTS = {"PinkController": ".controllers", "PinocchioRobot": ".robots"}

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
    __all__ += list(_ROBOTS)


__getattr__, __dir__ = lazy_module(__name__, {**_LAZY, **_ROBOTS}, globals())
