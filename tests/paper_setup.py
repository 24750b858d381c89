"""The paper's planar arm, bounds and circle (Section 4, Tables 1-2), built for the tests.

Shared by the closed-loop tests that vary the circle's duration or the controller's options,
so that each builds the same scenario the same way.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from predik import (
    CartesianReference,
    Circle,
    PlanarArm,
    PositionTask,
    PredictiveConfig,
    PredictiveController,
    TimeGrid,
    Trapezoidal,
    paper_cost,
)
from predik.robots.initial import closest_configuration
from predik.scenarios import paper_bounds

ARM = PlanarArm([1.0, 1.0, 1.0, 1.0])
BOUNDS = paper_bounds()
T = 1e-3  # [s]


def circle_task(
    duration: float = 3.0,
    turns: float = 1.0,
    acceleration_time: float | None = None,
    task_type: type[PositionTask] = PositionTask,
    arm: PlanarArm = ARM,
) -> PositionTask:
    """The circle of centre (0, 2) and radius 1 from (1, 2), trapezoidal law (default T/6)."""
    timing = Trapezoidal(duration, duration / 6 if acceleration_time is None else acceleration_time)
    return task_type(arm, CartesianReference(Circle([0.0, 2.0], 1.0, turns=turns), timing))


def controller(
    order: int, task: PositionTask | None = None, **options: Any
) -> PredictiveController:
    """The predictive controller with Table 1 and the paper's cost, plus ``options``."""
    config = PredictiveConfig(
        order=order, grid=TimeGrid.table1(T), cost=paper_cost(5e-3), **options
    )
    return PredictiveController(circle_task() if task is None else task, BOUNDS, config)


def initial_state(order: int) -> np.ndarray:
    """At rest on (1, 2), closest to mid-range."""
    xi0 = np.zeros(4 * order)
    xi0[::order] = closest_configuration(ARM, [1.0, 2.0], BOUNDS)
    return xi0
