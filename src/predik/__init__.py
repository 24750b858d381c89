"""predik: predictive redundancy resolution for robot manipulators.

The method of "A Predictive Approach to Redundancy Resolution for Robot Manipulators": every
joint a chain of k integrators, prediction in continuous time over irregular instants, the task
constraint linearised along the previous prediction, joint bounds over the whole horizon, one QP
per cycle.
"""

from .controllers import Controller, Level, PredictiveConfig, PredictiveController, StepResult
from .costs import InputEffort, JointRangeAvailability, MinimumEffort, StateTracking, paper_cost
from .exceptions import (
    InfeasibleProblemError,
    InvalidInputError,
    PredikError,
    ScenarioError,
    SolverError,
    WorkspaceError,
)
from .limits import JointBounds
from .model import PredictionModel
from .qp import QuadraticProgram, solve_qp
from .robots import PlanarArm
from .scenarios import Scenario, get_builtin
from .simulation import RunLog, RunResult, simulate
from .tasks import CartesianReference, Circle, Line, PositionTask, Quintic, Trapezoidal, Waypoints
from .timegrid import TimeGrid

__version__ = "0.1.0"

__all__ = [
    "CartesianReference",
    "Circle",
    "Controller",
    "InfeasibleProblemError",
    "InputEffort",
    "InvalidInputError",
    "JointBounds",
    "JointRangeAvailability",
    "Level",
    "Line",
    "MinimumEffort",
    "PlanarArm",
    "PositionTask",
    "PredictionModel",
    "PredictiveConfig",
    "PredictiveController",
    "PredikError",
    "QuadraticProgram",
    "Quintic",
    "RunLog",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SolverError",
    "StateTracking",
    "StepResult",
    "TimeGrid",
    "Trapezoidal",
    "Waypoints",
    "WorkspaceError",
    "__version__",
    "get_builtin",
    "paper_cost",
    "simulate",
    "solve_qp",
]
