"""Whole predictive cycle on paper-planar4, and a copy of every cycle's QP for the solver study."""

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
    order: int
    cycle_time: np.ndarray  # [s], one per cycle
    solve_time: np.ndarray  # [s], DAQP's share of each cycle
    levels: np.ndarray
    problems: list[QuadraticProgram] = field(default_factory=list)
    problem_cycles: list[int] = field(default_factory=list)


def summary(times: np.ndarray) -> dict[str, float]:
    return {
        "median": float(np.median(times)),
        "p99": float(np.percentile(times, 99)),
        "max": float(times.max()),
    }


def run_cycle(order: int, keep_every: int = 0, scenario: str = "paper-planar4") -> CycleRun:
    """Closed loop of the whole task; keep a copy of the QP of every ``keep_every``-th cycle."""
    sc = get_builtin(scenario)
    ctrl = sc.make_controller("predictive", order)
    assert isinstance(ctrl, PredictiveController)
    n, T = sc.bounds.n_joints, sc.sample_time
    cycles = round(sc.task.duration / T)
    plant = IntegratorPlant(order, n, T)
    xi = sc.initial_state(order)
    ctrl.reset(xi)
    run = CycleRun(sc.name, order, np.empty(cycles), np.empty(cycles), np.empty(cycles, int))
    for i in range(cycles):
        t = i * T
        start = time.perf_counter()
        result = ctrl.step(xi, t)
        run.cycle_time[i] = time.perf_counter() - start
        run.solve_time[i] = result.solve_time
        run.levels[i] = int(result.level)
        if keep_every and i % keep_every == 0 and ctrl.problem.n_variables:
            # step() leaves the cycle's QP in ctrl.problem (the task rows of the accepted pass).
            run.problems.append(ctrl.problem.copy())
            run.problem_cycles.append(i)
        xi = plant.advance(xi, result.command)
    return run
