"""The arm drawn at a few instants along its task (the paper's Figure 1)."""

from __future__ import annotations

from typing import Any

import matplotlib
import numpy as np

from ..exceptions import InvalidInputError
from ..simulation.log import RunLog
from ..tasks.task import Task
from .files import new_figure


def arm_figure(
    robot: Any,
    log: RunLog,
    task: Task,
    instants: int = 7,
    title: str = "",
) -> tuple[Any, Any]:
    """Desired path, executed end-effector path and the arm at ``instants`` times.

    The first configuration (the initial one, as in the paper's Figure 1) is drawn in black,
    later ones in colours of the viridis map, each with its time in the legend. The arm itself
    is drawn when the robot has ``joint_positions(q)`` giving planar points
    (:class:`~predik.robots.PlanarArm`); otherwise only the paths are drawn, projected on the
    x-y plane.

    Args:
        robot: The robot of the run.
        log: The run's log (its positions are drawn).
        task: The task (its reference gives the desired path).
        instants: Number of configurations drawn, evenly spaced in time (at least 1).
        title: Axes title.

    Returns:
        ``(fig, ax)``.
    """
    if not isinstance(instants, int) or instants < 1:
        raise InvalidInputError(f"instants must be a positive integer, got {instants!r}")
    reference = getattr(task, "reference", None)
    fig = new_figure((8.6, 6.2))
    ax = fig.subplots()
    if reference is not None:
        times = np.linspace(0.0, reference.duration, 721)
        path = np.asarray(reference.evaluate(times)[0])
        ax.plot(path[:, 0], path[:, 1], color="0.6", lw=5, alpha=0.5, label="desired path")
    position = getattr(robot, "position", None)
    if position is not None:
        executed = np.asarray(position(log.positions))
        ax.plot(executed[:, 0], executed[:, 1], color="tab:orange", lw=1.2, label="end effector")
    points_of = getattr(robot, "joint_positions", None)
    # Evenly spaced instants over [0, end), so that a closed path's end does not hide its start.
    last = log.positions.shape[0] - 1
    indices = np.unique(np.linspace(0, last, instants, endpoint=instants == 1).astype(int))
    if points_of is not None and getattr(robot, "position_dim", 0) == 2:
        frames = np.asarray(points_of(log.positions[indices]))  # (instants, n + 1, 2)
        colors = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, len(indices)))
        for j, (index, frame) in enumerate(zip(indices, frames, strict=True)):
            color = "k" if j == 0 else colors[j]
            initial = " (initial)" if j == 0 else ""
            ax.plot(
                frame[:, 0],
                frame[:, 1],
                "-o",
                color=color,
                lw=2.6 if j == 0 else 1.5,
                ms=4,
                label=f"arm at t = {log.time[index]:.2f} s{initial}",
                zorder=3 if j == 0 else 2,
            )
        ax.plot([0.0], [0.0], "ks", ms=9, label="base")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if title:
        ax.set_title(title, fontsize=11)
    fig.tight_layout()
    return fig, ax
