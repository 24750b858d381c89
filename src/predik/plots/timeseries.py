"""Figures of one run: joint positions, velocities, accelerations with their bounds, task error.

Every function returns the figure (and axes); nothing is shown. ``save_run_figures`` writes the
PNGs that ``predik run --plots DIR`` produces.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..limits.bounds import DERIVATIVE_NAMES, UNITS
from ..simulation.metrics import joint_profiles
from .files import new_figure, save_figures

if TYPE_CHECKING:
    from ..scenarios.scenario import Scenario
    from ..simulation.loop import RunResult
    from ..tasks.task import Task


def joint_figure(result: RunResult, scenario: Scenario, derivative: int) -> tuple[Any, Any]:
    """q^(d) of every joint over time, one panel per joint, bounds dashed in grey."""
    log = result.log
    profiles = joint_profiles(log)
    values = profiles[derivative]
    times = log.time[: values.shape[0]]
    n = values.shape[1]
    fig = new_figure((8, 1.6 * n + 0.8))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    lo, hi = scenario.bounds.of(derivative)
    controller = result.metrics["controller"]
    symbol = ("q", "q̇", "q̈", "q⃛")[derivative]
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(times, values[:, i], color="tab:blue", lw=1.2, label=controller)
        for bound in (lo[i], hi[i]):
            if np.isfinite(bound):
                ax.axhline(bound, color="0.4", ls="--", lw=0.9)
        ax.set_ylabel(f"{symbol}{i + 1} [{UNITS[derivative]}]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(
        f"{scenario.name}: joint {DERIVATIVE_NAMES[derivative]}, {controller} k = {log.order} "
        "(dashed: bounds)"
    )
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return fig, axes


def task_error_figure(result: RunResult, scenario: Scenario) -> tuple[Any, Any]:
    """Norm of the end-effector position error over time (log scale)."""
    log = result.log
    error, _ = scenario.task.error_norms(log.positions, log.task_time)
    fig = new_figure((8, 3))
    ax = fig.subplots()
    ax.semilogy(log.time, np.maximum(error, 1e-12), color="tab:blue")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("task error [m]")
    controller = result.metrics["controller"]
    ax.set_title(f"{scenario.name}: end-effector position error, {controller} k = {log.order}")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig, ax


RUN_FIGURES = ("positions.png", "velocities.png", "accelerations.png", "task_error.png")
"""The files :func:`save_run_figures` writes, in order."""


def save_run_figures(result: RunResult, scenario: Scenario, folder: str | Path) -> list[Path]:
    """Write :data:`RUN_FIGURES`: q, q̇, q̈ per joint and the task error."""
    figures = [(RUN_FIGURES[d], joint_figure(result, scenario, d)[0]) for d in range(3)]
    figures.append((RUN_FIGURES[3], task_error_figure(result, scenario)[0]))
    return save_figures(figures, folder)


def time_scaling_figure(
    runs: list[tuple[str, RunResult, Task]], title: str = "task scaling in time"
) -> tuple[Any, Any]:
    """Progress rate, accumulated delay and task error over time, a line per run.

    Args:
        runs: ``(label, result, task)``: the task each run followed (its error is taken at the
            run's task clock).
        title: Figure title.
    """
    fig = new_figure((8, 7))
    axes = fig.subplots(3, 1, sharex=True)
    for label, result, task in runs:
        log = result.log
        error, _ = task.error_norms(log.positions, log.task_time)
        axes[0].plot(log.time[:-1], log.time_scaling, lw=1.2, label=label)
        axes[1].plot(log.time, (log.time - log.task_time) * 1e3, lw=1.2, label=label)
        axes[2].semilogy(log.time, np.maximum(error, 1e-12), lw=1.0, label=label)
    axes[0].set_ylabel("progress rate [-]")
    axes[0].set_ylim(-0.05, 1.1)
    axes[1].set_ylabel("delay t − σ [ms]")
    axes[2].set_ylabel("task error [m]")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(title)
    axes[0].legend(loc="lower right", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig, axes
