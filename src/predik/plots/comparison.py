"""The paper's comparison figures: joint profiles of two or more runs, and their task errors.

Figures 2-4 of the paper draw the local QP dashed magenta and the predictive controller solid
blue, one panel per joint; :data:`RUN_STYLES` keeps those colours and adds the pseudo-inverse.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from matplotlib.lines import Line2D

from ..collision.avoidance import CollisionAvoidance
from ..exceptions import InvalidInputError
from ..limits.bounds import DERIVATIVE_NAMES, UNITS, JointBounds
from ..robots.base import Robot
from ..simulation.log import RunLog
from ..simulation.metrics import joint_profiles
from ..tasks.task import Task
from .files import new_figure
from .timeseries import joint_labels

RUN_STYLES: dict[str, dict[str, Any]] = {
    "predictive": {"color": "tab:blue", "linestyle": "-", "linewidth": 1.4},
    "local-qp": {"color": "magenta", "linestyle": "--", "linewidth": 1.2},
    "pinv": {"color": "tab:green", "linestyle": ":", "linewidth": 1.3},
    "predictive-ignoring-obstacles": {"color": "tab:orange", "linestyle": "--", "linewidth": 1.2},
    "pink": {"color": "tab:purple", "linestyle": "-.", "linewidth": 1.2},
    "mink": {"color": "tab:brown", "linestyle": "-.", "linewidth": 1.2},
}
_DARKER: dict[str, str] = {
    "predictive": "navy",
    "local-qp": "darkmagenta",
    "pinv": "darkgreen",
    "predictive-ignoring-obstacles": "darkorange",
}
_DEFAULT_STYLE: dict[str, Any] = {"color": "0.3", "linestyle": "-.", "linewidth": 1.0}

Run = tuple[str, str, RunLog]
"""``(label, controller kind, log)`` of one run to draw."""


def _style(kind: str) -> dict[str, Any]:
    return RUN_STYLES.get(kind, _DEFAULT_STYLE)


def profile_comparison_figure(
    runs: Sequence[Run],
    bounds: JointBounds,
    derivative: int,
    title: str = "",
    robot: Robot | None = None,
) -> tuple[Any, Any]:
    """q^(d) of every joint for several runs, one panel per joint, the bounds drawn.

    Derivatives a run does not have as a state or input are backward finite differences
    (:func:`~predik.simulation.metrics.joint_profiles`), as in the metrics.

    Args:
        runs: ``(label, kind, log)`` per run; ``kind`` picks the line style.
        bounds: Joint bounds; the bounds on q^(d) are drawn as grey dash-dotted lines and the
            band beyond them is shaded.
        derivative: d, 0 (positions) to 3 (jerks).
        title: Figure title.
        robot: Names the panels by its joints with the units of their types
            (:func:`~predik.plots.timeseries.joint_labels`); None: ``q1 [rad]``, ….

    Returns:
        ``(fig, axes)`` with ``axes`` of shape ``(n,)``.
    """
    if not runs:
        raise InvalidInputError("runs must contain at least one run, got none")
    if not 0 <= derivative <= 3:
        raise InvalidInputError(f"derivative must be in 0..3, got {derivative!r}")
    n = bounds.n_joints
    lo, hi = bounds.of(derivative)
    symbol = ("q", "q̇", "q̈", "q⃛")[derivative]
    labels = (
        [f"{symbol}{i + 1} [{UNITS[derivative]}]" for i in range(n)]
        if robot is None
        else joint_labels(robot, derivative)
    )
    fig = new_figure((9, 1.9 * n + 1.0))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    axes = axes[:, 0]
    peaks = np.zeros(n)
    for label, kind, log in runs:
        values = joint_profiles(log)[derivative]
        times = log.time[: values.shape[0]]
        peaks = np.maximum(peaks, np.nanmax(np.abs(values), axis=0))
        for i, ax in enumerate(axes):
            ax.plot(times, values[:, i], label=label, **_style(kind))
    for i, ax in enumerate(axes):
        finite = [b for b in (lo[i], hi[i]) if np.isfinite(b)]
        for bound in finite:
            ax.axhline(bound, color="0.35", linestyle="-.", linewidth=1.0)
        span = max([peaks[i], *np.abs(finite)]) if finite else peaks[i]
        margin = 0.12 * span if span > 0 else 1.0
        bottom = min(lo[i] if np.isfinite(lo[i]) else -peaks[i], -peaks[i]) - margin
        top = max(hi[i] if np.isfinite(hi[i]) else peaks[i], peaks[i]) + margin
        ax.set_ylim(bottom, top)
        for bound, edge in ((lo[i], bottom), (hi[i], top)):
            if np.isfinite(bound):
                ax.axhspan(min(bound, edge), max(bound, edge), color="0.85", alpha=0.6, lw=0)
        ax.set_ylabel(labels[i], fontsize=8 if len(labels[i]) > 16 else None)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    handles, labels = axes[0].get_legend_handles_labels()
    bound_line = Line2D([], [], color="0.35", linestyle="-.", linewidth=1.0)
    axes[0].legend(
        [*handles, bound_line],
        [*labels, f"{DERIVATIVE_NAMES[derivative]} bound"],
        loc="lower left",
        bbox_to_anchor=(0.0, 1.02),
        ncol=len(labels) + 1,
        frameon=False,
        fontsize=9,
    )
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig, axes


def task_error_comparison_figure(
    runs: Sequence[Run], task: Task, title: str = ""
) -> tuple[Any, Any]:
    """End-effector position error [m] over time for every run, log scale.

    For a task with orientation rows the orientation error [rad] is a second panel below.

    Args:
        runs: ``(label, kind, log)`` per run; the order ``k`` of the log picks a shade.
        task: The task tracked (its error norms are evaluated from the logged positions).
        title: Figure title.

    Returns:
        ``(fig, ax)``: the position error's axes, or an array of both for a pose task.
    """
    if not runs:
        raise InvalidInputError("runs must contain at least one run, got none")
    rows = 2 if task.orientation_rows else 1
    fig = new_figure((10, 3.8 * rows))
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    floor = 1e-12
    for label, kind, log in runs:
        error, angle = task.error_norms(log.positions, log.task_time)
        style = dict(_style(kind))
        if log.order >= 2:  # same colour family as k = 1, darker
            style["color"] = _DARKER.get(kind, style["color"])
        axes[0].semilogy(log.time, np.maximum(error, floor), label=label, **style)
        if rows == 2:
            axes[1].semilogy(log.time, np.maximum(angle, floor), label=label, **style)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_ylabel("task error ‖x_d − f(q)‖ [m]")
    if rows == 2:
        axes[1].set_ylabel("orientation error [rad]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    # Outside the axes: the curves span the whole time and error range, no corner is free.
    axes[0].legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if title:
        axes[0].set_title(title, fontsize=11)
    fig.tight_layout()
    return fig, axes if rows == 2 else axes[0]


def clearance_comparison_figure(
    runs: Sequence[Run], avoidance: CollisionAvoidance, title: str = ""
) -> tuple[Any, Any]:
    """The smallest distance between any checked pair [m] over time, for every run.

    The margin is a dash-dotted line, overlap (d < 0) is shaded: what ``clearance_min``
    summarises, sample by sample.

    Args:
        runs: ``(label, kind, log)`` per run.
        avoidance: The scenario's obstacles and margin (the distances are computed here, for
            every run alike, whatever the controller avoided).
        title: Figure title.

    Returns:
        ``(fig, axes)``: the whole range above, zoomed in on the margin below.
    """
    if not runs:
        raise InvalidInputError("runs must contain at least one run, got none")
    scene = replace(avoidance.scene, reach=np.inf)  # every pair, every sample
    fig = new_figure((10, 6.0))
    axes = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1.0, 1.3]})
    lowest = 0.0
    for label, kind, log in runs:
        times = log.time[: len(log.positions)]
        found = scene.distances(log.positions, times, gradients=False).distance.min(axis=1)
        style = dict(_style(kind))
        if log.order >= 2:
            style["color"] = _DARKER.get(kind, style["color"])
        for ax in axes:
            ax.plot(times, found, label=label, **style)
        lowest = min(lowest, float(found.min()))
    margin = avoidance.margin
    bottom = min(1.2 * lowest, -0.25 * max(margin, 0.01))
    for ax in axes:
        ax.axhline(margin, color="k", linestyle="-.", linewidth=1.0, label="margin")
        ax.axhspan(bottom, 0.0, color="tab:red", alpha=0.12, lw=0)
        ax.axhline(0.0, color="tab:red", linewidth=0.8)
        ax.grid(alpha=0.3)
    # The lower panel zooms in on the margin, where the runs differ.
    axes[1].set_ylim(bottom, margin + 4.0 * max(margin, 0.01))
    axes[0].set_ylabel("smallest distance [m]")
    axes[1].set_ylabel("near the margin [m]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if title:
        axes[0].set_title(title, fontsize=11)
    fig.tight_layout()
    return fig, axes
