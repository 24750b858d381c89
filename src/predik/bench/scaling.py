"""Cycle time against joints, prediction and control instants, for k = 1, 2, 3."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import PredictiveConfig, PredictiveController
from ..costs import paper_cost
from ..limits import JointBounds
from ..robots.initial import closest_configuration
from ..robots.planar import PlanarArm
from ..simulation.plant import IntegratorPlant
from ..tasks.paths import Circle
from ..tasks.reference import CartesianReference
from ..tasks.task import PositionTask
from ..tasks.timing import Trapezoidal
from ..timegrid import TimeGrid
from ..validation import FloatArray

T = 1e-3
"""Sample time [s]."""

HORIZON = 0.705
"""Prediction horizon [s], Table 1's."""

ScalingRow = dict[str, Any]
"""One case: ``joints, order, control, prediction, variables, rows`` and the medians [s]
``cycle_median_s, cycle_p99_s, solve_median_s, build_median_s``."""


def arm_case(
    n: int, order: int, n_control: int, n_prediction: int
) -> tuple[PositionTask, JointBounds, FloatArray, TimeGrid]:
    """An n-link planar arm of total reach 4 m drawing the paper's circle scaled to its reach.

    Returns:
        ``(task, bounds, q0, grid)``.
    """
    robot = PlanarArm(np.full(n, 4.0 / n))
    half = np.pi / 2
    lower = np.full(n, -half)
    upper = np.full(n, half)
    lower[0], upper[0] = 0.0, np.pi
    limits = {"velocity": 4.0, "acceleration": 100.0}
    if order == 3:
        limits["jerk"] = 1e4
    bounds = JointBounds.symmetric(lower, upper, **limits)
    reference = CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5))
    q0 = closest_configuration(robot, [1.0, 2.0], bounds)
    grid = TimeGrid.geometric(T, n_control, n_prediction, HORIZON)
    task = PositionTask(robot, reference)
    return task, bounds, q0, grid


def time_case(n: int, order: int, n_control: int, n_prediction: int, cycles: int) -> ScalingRow:
    """Time ``cycles`` cycles of the predictive controller on :func:`arm_case` (first excluded)."""
    task, bounds, q0, grid = arm_case(n, order, n_control, n_prediction)
    config = PredictiveConfig(order=order, grid=grid, cost=paper_cost(5e-3))
    ctrl = PredictiveController(task, bounds, config)
    plant = IntegratorPlant(order, n, T)
    state = np.zeros((n, order))
    state[:, 0] = q0
    xi: FloatArray = state.ravel()
    ctrl.reset(xi)
    total, solve = np.empty(cycles), np.empty(cycles)
    for i in range(cycles):
        start = time.perf_counter()
        result = ctrl.step(xi, i * T)
        total[i] = time.perf_counter() - start
        solve[i] = result.solve_time
        xi = plant.advance(xi, result.command)
    size = ctrl.qp_size()
    return {
        "joints": n,
        "order": order,
        "control": n_control,
        "prediction": n_prediction,
        "variables": size["variables"],
        "rows": size["equalities"] + size["inequalities"],
        "cycle_median_s": float(np.median(total[1:])),
        "cycle_p99_s": float(np.percentile(total[1:], 99)),
        "solve_median_s": float(np.median(solve[1:])),
        "build_median_s": float(np.median(total[1:] - solve[1:])),
    }


def sweep(cycles: int, full: bool) -> list[ScalingRow]:
    """Every case of the sweep (more prediction and control counts with ``full``)."""
    joints = (4, 7, 12, 20)
    predictions = (10, 20, 40, 80, 160) if full else (10, 40, 160)
    controls = (5, 10, 20, 40) if full else (5, 10, 40)
    rows = []
    for order in (1, 2, 3):
        for n in joints:
            rows.append(time_case(n, order, 10, 40, cycles))
        for p in predictions:
            rows.append(time_case(4, order, 10, p, cycles))
        for c in controls:
            rows.append(time_case(4, order, c, max(40, c), cycles))
    return rows


def plot(rows: list[ScalingRow], path: str | Path) -> Any:
    """Write the median cycle and solve times [µs] of the sweep against each size, log-log.

    One panel per swept size (joints n, prediction instants p, control instants c), one colour
    per order k: solid the whole cycle (build and solve), dashed the QP solve alone. The sizes
    of the sweep are the major ticks, written as plain numbers.

    Returns:
        The figure (already saved to ``path``).
    """
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    from ..plots.files import new_figure

    fig = new_figure((13, 4.4))
    axes = fig.subplots(1, 3, sharey=True)
    colors = {1: "tab:blue", 2: "tab:orange", 3: "tab:green"}
    for ax, key, fixed, label in (
        (axes[0], "joints", {"control": 10, "prediction": 40}, "joints n (c = 10, p = 40)"),
        (
            axes[1],
            "prediction",
            {"joints": 4, "control": 10},
            "prediction instants p (n = 4, c = 10)",
        ),
        (axes[2], "control", {"joints": 4}, "control instants c (n = 4, p = max(40, c))"),
    ):
        sizes: set[int] = set()
        for order in (1, 2, 3):
            sel = [
                r
                for r in rows
                if r["order"] == order
                and all(r[f] == v for f, v in fixed.items())
                and (key != "control" or r["prediction"] == max(40, r["control"]))
            ]
            sel = sorted({r[key]: r for r in sel}.values(), key=lambda r: r[key])
            x = [r[key] for r in sel]
            sizes.update(x)
            color = colors[order]
            cycle = [1e6 * r["cycle_median_s"] for r in sel]
            solve = [1e6 * r["solve_median_s"] for r in sel]
            ax.plot(x, cycle, "o-", color=color, label=f"k = {order}: whole cycle")
            ax.plot(x, solve, "x--", color=color, label=f"k = {order}: QP solve")
        ax.set_xscale("log")
        ax.set_yscale("log")
        # Log axes label 3×10¹, 4×10¹ as minor ticks that collide; the swept sizes read better.
        ax.xaxis.set_major_locator(FixedLocator(sorted(sizes)))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("median time [µs]")
    # 1-2-5 steps in plain numbers: the span is one or two decades, 10² and 10³ alone are sparse.
    axes[0].yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axes[0].yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    axes[0].yaxis.set_minor_formatter(NullFormatter())
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=6, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.93))
    fig.savefig(path, dpi=120)
    return fig
