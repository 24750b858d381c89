"""Closed loop: plant, logging, metrics."""

from .log import RunLog
from .loop import RunResult, simulate
from .metrics import bound_violations, compute_metrics, joint_profiles
from .plant import IntegratorPlant

__all__ = [
    "IntegratorPlant",
    "RunLog",
    "RunResult",
    "bound_violations",
    "compute_metrics",
    "joint_profiles",
    "simulate",
]
