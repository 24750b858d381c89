"""Figures of one run: joint positions, velocities, accelerations with their bounds, task error.

Every function returns the figure (and axes); nothing is shown. ``save_run_figures`` writes the
PNGs that ``predik run --plots DIR`` produces.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..limits.bounds import DERIVATIVE_NAMES
from ..robots.base import Robot, joint_names, joint_types, joint_unit
from ..simulation.metrics import joint_profiles
from .files import new_figure, save_figures

if TYPE_CHECKING:
    from ..scenarios.scenario import Scenario
    from ..simulation.loop import RunResult
    from ..tasks.task import Task


def joint_labels(robot: Robot, derivative: int) -> list[str]:
    """Panel labels of q^(d): the joint's name (a URDF's) and the unit of its type.

    ``"q̇ shoulder_pan_joint [rad/s]"``, ``"q̈ slider [m/s²]"``; robots without joint names
    (the planar arm) get ``"q̇1 [rad/s]"``, as the paper's figures.
    """
    symbol = ("q", "q̇", "q̈", "q⃛")[derivative]
    types = joint_types(robot)
    named = getattr(robot, "joint_names", None) is not None
    return [
        f"{symbol} {name} [{joint_unit(kind, derivative)}]"
        if named
        else f"{symbol}{i + 1} [{joint_unit(kind, derivative)}]"
        for i, (name, kind) in enumerate(zip(joint_names(robot), types, strict=True))
    ]


def joint_figure(result: RunResult, scenario: Scenario, derivative: int) -> tuple[Any, Any]:
    """q^(d) of every joint over time, one panel per joint, bounds dashed in grey.

    Panels are labelled by :func:`joint_labels` (the URDF's joint names, m for prismatic
    joints).
    """
    log = result.log
    profiles = joint_profiles(log)
    values = profiles[derivative]
    times = log.time[: values.shape[0]]
    n = values.shape[1]
    fig = new_figure((8, 1.6 * n + 0.8))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    lo, hi = scenario.bounds.of(derivative)
    controller = result.metrics["controller"]
    labels = joint_labels(scenario.robot, derivative)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(times, values[:, i], color="tab:blue", lw=1.2, label=controller)
        for bound in (lo[i], hi[i]):
            if np.isfinite(bound):
                ax.axhline(bound, color="0.4", ls="--", lw=0.9)
        ax.set_ylabel(labels[i], fontsize=8 if len(labels[i]) > 16 else None)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(
        f"{scenario.name}: joint {DERIVATIVE_NAMES[derivative]}, {controller} k = {log.order} "
        "(dashed: bounds)"
    )
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return fig, axes


def task_error_figure(result: RunResult, scenario: Scenario) -> tuple[Any, Any]:
    """Norm of the end-effector position error over time (log scale).

    For tasks with orientation rows the orientation error [rad] is a second panel below.

    Returns:
        ``(fig, ax)``: the position error's axes, or an array of both for a pose task.
    """
    log = result.log
    task = scenario.task
    error, angle = task.error_norms(log.positions, log.task_time)
    rows = 2 if task.orientation_rows else 1
    fig = new_figure((8, 3 * rows))
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    axes[0].semilogy(log.time, np.maximum(error, 1e-12), color="tab:blue")
    axes[0].set_ylabel("position error [m]")
    if rows == 2:
        axes[1].semilogy(log.time, np.maximum(angle, 1e-12), color="tab:blue")
        axes[1].set_ylabel("orientation error [rad]")
    axes[-1].set_xlabel("time [s]")
    controller = result.metrics["controller"]
    what = "pose" if rows == 2 else "position"
    axes[0].set_title(f"{scenario.name}: end-effector {what} error, {controller} k = {log.order}")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig, axes if rows == 2 else axes[0]


RUN_FIGURES = (
    "positions.png",
    "velocities.png",
    "accelerations.png",
    "task_error.png",
    "arm.png",
)
"""The files :func:`save_run_figures` writes, in order."""


def save_run_figures(result: RunResult, scenario: Scenario, folder: str | Path) -> list[Path]:
    """Write :data:`RUN_FIGURES`: q, q̇, q̈ per joint, the task error, the arm and paths.

    ``arm.png`` draws the desired and the executed path with the arm
    (:func:`~predik.plots.arm.arm_figure`).
    """
    from .arm import arm_figure

    figures = [(RUN_FIGURES[d], joint_figure(result, scenario, d)[0]) for d in range(3)]
    figures.append((RUN_FIGURES[3], task_error_figure(result, scenario)[0]))
    controller = f"{result.metrics['controller']} k={result.log.order}"
    title = f"{scenario.name}: desired and executed path ({controller})"
    arm = arm_figure(scenario.robot, result.log, scenario.task, title=title)[0]
    figures.append((RUN_FIGURES[4], arm))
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
