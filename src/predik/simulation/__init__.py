"""Closed loop: plant, robot protocol, paced loop, logging, metrics."""

from .log import RunLog
from .loop import RunResult, simulate
from .metrics import (
    METRICS_SCHEMA,
    MetricsTable,
    RunMetrics,
    bound_violations,
    compute_metrics,
    joint_profiles,
    render_metrics,
    saturated_cycles,
)
from .plant import IntegratorPlant
from .realtime import JointCommand, Pacer, RobotInterface, SimulatedRobot

__all__ = [
    "METRICS_SCHEMA",
    "IntegratorPlant",
    "JointCommand",
    "MetricsTable",
    "Pacer",
    "RobotInterface",
    "RunLog",
    "RunMetrics",
    "RunResult",
    "SimulatedRobot",
    "bound_violations",
    "compute_metrics",
    "joint_profiles",
    "render_metrics",
    "saturated_cycles",
    "simulate",
]
