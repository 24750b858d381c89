"""Whole control cycles in closed loop, and a copy of the QP of some cycles for the solver study."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from predik.controllers.predictive import PredictiveController
from predik.qp.problem import QuadraticProgram
from predik.scenarios.builtin import get_builtin
from predik.simulation.plant import IntegratorPlant


@dataclass
class CycleRun:
    scenario: str
    controller: str
    order: int
    cycle_time: np.ndarray  # [s], one per cycle: the whole step() (build + solve + shift)
    solve_time: np.ndarray  # [s], the QP backend's share of each cycle
    levels: np.ndarray
    statuses: list[str] = field(default_factory=list)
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
    """Closed loop of the whole task; keep a copy of the QP of every ``keep_every``-th cycle.

    The plant is the integrator chain of the controller's order (1 for pink, whatever the
    requested order).
    """
    sc = get_builtin(scenario)
    ctrl = sc.make_controller(controller, order)
    k, n, T = ctrl.order, sc.bounds.n_joints, sc.sample_time
    cycles = round(sc.task.duration / T)
    plant = IntegratorPlant(k, n, T)
    xi = sc.initial_state(k)
    ctrl.reset(xi)
    keep = keep_every and isinstance(ctrl, PredictiveController)
    run = CycleRun(
        sc.name, controller, k, np.empty(cycles), np.empty(cycles), np.empty(cycles, int)
    )
    for i in range(cycles):
        t = i * T
        start = time.perf_counter()
        result = ctrl.step(xi, t)
        run.cycle_time[i] = time.perf_counter() - start
        run.solve_time[i] = result.solve_time
        run.levels[i] = int(result.level)
        run.statuses.append(result.status)
        if keep and i % keep_every == 0:
            # step() leaves the cycle's QP in ctrl.problem (the task rows of the accepted pass).
            run.problems.append(ctrl.problem.copy())
            run.problem_cycles.append(i)
            run.problem_statuses.append(result.status if result.level == 0 else "fallback")
        xi = plant.advance(xi, result.command)
    return run
