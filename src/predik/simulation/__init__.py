"""Closed loop: plant, logging, metrics."""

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

__all__ = [
    "METRICS_SCHEMA",
    "IntegratorPlant",
    "MetricsTable",
    "RunLog",
    "RunMetrics",
    "RunResult",
    "bound_violations",
    "compute_metrics",
    "joint_profiles",
    "render_metrics",
    "saturated_cycles",
    "simulate",
]
