"""Whole control cycles in closed loop, and a copy of the QP of some cycles for the solver study."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from predik.controllers.predictive import PredictiveController
from predik.qp.problem import QuadraticProgram
from predik.scenarios.builtin import get_builtin
from predik.simulation import simulate


@dataclass
class CycleRun:
    scenario: str
    controller: str
    order: int
    cycle_time: np.ndarray  # [s], one per cycle: the whole step() (build + solve + shift)
    solve_time: np.ndarray  # [s], the QP backend's share of each cycle
    levels: np.ndarray
    problems: list[QuadraticProgram] = field(default_factory=list)
    problem_cycles: list[int] = field(default_factory=list)
    problem_statuses: list[str] = field(default_factory=list)


def summary(times: np.ndarray) -> dict[str, float]:
    return {
        "median": float(np.median(times)),
        "p99": float(np.percentile(times, 99)),
        "max": float(times.max()),
    }


def run_cycle(
    order: int,
    keep_every: int = 0,
    scenario: str = "paper-planar4",
    controller: str = "predictive",
) -> CycleRun:
    """Closed loop of the whole task (``predik.simulate``, which times every ``step()``); keep
    a copy of the QP of every ``keep_every``-th cycle of a predictive controller.

    The plant is the integrator chain of the controller's order (1 for pink, whatever the
    requested order).
    """
    sc = get_builtin(scenario)
    ctrl = sc.make_controller(controller, order)
    kept: list[tuple[int, QuadraticProgram]] = []

    def keep(done: int, total: int) -> None:
        # Called after cycle done - 1: step() left that cycle's QP in ctrl.problem.
        if done % keep_every == 0:
            kept.append((done - 1, ctrl.problem.copy()))

    keeping = keep_every and isinstance(ctrl, PredictiveController)
    result = simulate(
        ctrl,
        sc.initial_state(ctrl.order),
        scenario=sc.name,
        progress=keep if keeping else None,
        progress_every=keep_every or 1,
    )
    log = result.log
    levels = np.asarray(log.level, dtype=int)
    return CycleRun(
        sc.name,
        controller,
        ctrl.order,
        log.cycle_time,
        log.solve_time,
        levels,
        problems=[problem for _, problem in kept],
        problem_cycles=[cycle for cycle, _ in kept],
        # NOMINAL cycles are the ones DAQP solved "optimal" with every hard row.
        problem_statuses=["optimal" if levels[c] == 0 else "fallback" for c, _ in kept],
    )
