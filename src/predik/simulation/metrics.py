"""The metrics contract of DESIGN.md §4, computed from a run's log."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..controllers.base import Level
from ..limits.bounds import DERIVATIVE_NAMES, JointBounds
from ..tasks.task import Task
from ..validation import FloatArray
from .log import RunLog


def joint_profiles(log: RunLog) -> dict[int, FloatArray]:
    """q, q̇, q̈ and q⃛ per sample, ``{d: (samples, n)}`` for d = 0..3.

    Derivatives below k are the logged states (N + 1 samples); d = k is the applied input
    (N samples, one per cycle); higher derivatives are backward finite differences of the one
    below, starting from rest (``(x_i - x_{i-1}) / T``).
    """
    k, T = log.order, log.sample_time
    profiles: dict[int, FloatArray] = {d: log.state[:, :, d] for d in range(k)}
    profiles[k] = log.command
    for d in range(k + 1, 4):
        below = profiles[d - 1]
        profiles[d] = np.diff(below, axis=0, prepend=np.zeros((1, below.shape[1]))) / T
    return profiles


def bound_violations(profiles: dict[int, FloatArray], bounds: JointBounds) -> dict[str, float]:
    """Largest excess beyond each bound over all samples and joints (0 if none)."""
    result = {}
    for d, name in enumerate(DERIVATIVE_NAMES[:3]):
        lo, hi = bounds.of(d)
        values = profiles[d]
        excess = np.maximum(values - hi, lo - values)
        result[name] = float(max(0.0, np.nanmax(excess))) if values.size else 0.0
    return result


def _stats(values: FloatArray) -> dict[str, float]:
    if values.size == 0:
        return {
            "median": float("nan"),
            "p99": float("nan"),
            "max": float("nan"),
            "first": float("nan"),
        }
    return {
        "median": float(np.median(values)),
        "p99": float(np.percentile(values, 99)),
        "max": float(values.max()),
        "first": float(values[0]),
    }


def compute_metrics(
    log: RunLog,
    task: Task,
    bounds: JointBounds,
    *,
    scenario: str = "",
    controller: str = "",
    qp_size: dict[str, int] | None = None,
) -> dict[str, Any]:
    """The metrics of DESIGN.md §4 (plus a few diagnostics) as a JSON-ready dict.

    The task error is measured against the reference at the nominal time of each sample
    (against the scaled task time when the controller slows the task down, reported in
    ``time_scaling``).
    """
    profiles = joint_profiles(log)
    position_error, orientation_error = task.error_norms(log.positions, log.task_time)
    levels = np.asarray(log.level)
    peak = {
        name: float(np.abs(profiles[d]).max()) if profiles[d].size else 0.0
        for d, name in ((1, "velocity"), (2, "acceleration"), (3, "jerk"))
    }
    metrics: dict[str, Any] = {
        "scenario": scenario,
        "controller": controller,
        "order": log.order,
        "cycles": int(log.cycles_done),
        "duration_s": float(log.cycles_done * log.sample_time),
        "task_error_max": float(position_error.max()),
        "task_error_rms": float(np.sqrt(np.mean(position_error**2))),
        "violation": bound_violations(profiles, bounds),
        "peak": peak,
        "control_rms": float(np.sqrt(np.mean(log.command**2))) if log.command.size else 0.0,
        "fallback_cycles": int(np.count_nonzero(levels > Level.NOMINAL)),
        "levels": {level.name.lower(): int(np.count_nonzero(levels == level)) for level in Level},
        "cycle_time_s": _stats(log.cycle_time),
        "solve_time_s": _stats(log.solve_time),
        "qp": qp_size or {"variables": 0, "equalities": 0, "inequalities": 0},
        "time_scaling": {
            "min": float(log.time_scaling.min()) if log.time_scaling.size else 1.0,
            "final_delay_s": float(log.time[-1] - log.task_time[-1]),
        },
    }
    if task.orientation_rows:
        metrics["orientation_error_max"] = float(orientation_error.max())
        metrics["orientation_error_rms"] = float(np.sqrt(np.mean(orientation_error**2)))
    return metrics
