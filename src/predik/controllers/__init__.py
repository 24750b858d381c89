"""Controllers: the paper's predictive one and the local baselines."""

from .base import Controller, Level, StepResult, braking_command
from .predictive import PredictiveConfig, PredictiveController

__all__ = [
    "Controller",
    "Level",
    "PredictiveConfig",
    "PredictiveController",
    "StepResult",
    "braking_command",
]
