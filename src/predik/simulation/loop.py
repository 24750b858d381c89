"""Closed-loop simulation of a controller on the exact integrator plant."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..controllers.base import Controller
from ..exceptions import InvalidInputError
from ..validation import as_positive_float
from .log import RunLog
from .metrics import RunMetrics, compute_metrics
from .plant import IntegratorPlant

Progress = Callable[[int, int], None]


@dataclass
class RunResult:
    """A finished (or interrupted) run.

    Attributes:
        log: Everything that happened, cycle by cycle.
        metrics: The metrics of docs/design.md, "Metrics"
            (:class:`~predik.simulation.metrics.RunMetrics`).
        interrupted: True if the run was stopped early (KeyboardInterrupt); the log then holds
            the cycles run so far.
    """

    log: RunLog
    metrics: RunMetrics
    interrupted: bool = False


def simulate(
    controller: Controller,
    xi0: ArrayLike,
    duration: float | None = None,
    *,
    scenario: str = "",
    progress: Progress | None = None,
    progress_every: int = 100,
) -> RunResult:
    """Run ``controller`` in closed loop from ξ0 for ``duration`` seconds.

    Args:
        controller: Any :class:`~predik.controllers.base.Controller`.
        xi0: Initial joint-major state, shape ``(n k,)``.
        duration: Simulated time [s]; default the task's duration.
        scenario: Name written into the metrics.
        progress: Called as ``progress(done, total)`` every ``progress_every`` cycles.
        progress_every: Cycles between progress calls.

    Returns:
        The log and metrics. A ``KeyboardInterrupt`` ends the run early: the cycles run so far
        are kept, ``interrupted`` is set, and the exception is not re-raised.

    Raises:
        WorkspaceError: The task's reference leaves the robot's workspace, or ξ0 misses the
            task's start.
        InvalidInputError: ξ0 has the wrong shape, NaN, or lies outside the bounds.
    """
    T = controller.sample_time
    total_time = (
        controller.task.duration if duration is None else as_positive_float("duration", duration)
    )
    cycles = round(total_time / T)
    if cycles < 1:
        raise InvalidInputError(f"duration {total_time!r} s is shorter than one sample ({T} s)")
    n, k = controller.n_joints, controller.order
    controller.task.check_workspace()
    plant = IntegratorPlant(k, n, T)
    log = RunLog.allocate(cycles, n, k, T)
    state = np.asarray(xi0, dtype=float).copy()
    controller.reset(state, 0.0)
    log.state[0] = state.reshape(n, k)
    interrupted = False
    try:
        for i in range(cycles):
            t = i * T
            start = time.perf_counter()
            result = controller.step(state, t)
            log.cycle_time[i] = time.perf_counter() - start
            log.command[i] = result.command
            log.level[i] = int(result.level)
            log.build_time[i] = result.build_time
            log.solve_time[i] = result.solve_time
            log.iterations[i] = result.iterations
            log.solves[i] = result.solves
            log.time_scaling[i] = result.time_scaling
            log.task_time[i + 1] = log.task_time[i] + result.time_scaling * T
            state = plant.advance(state, result.command)
            log.state[i + 1] = state.reshape(n, k)
            log.cycles_done = i + 1
            if progress is not None and (i + 1) % progress_every == 0:
                progress(i + 1, cycles)
    except KeyboardInterrupt:
        interrupted = True
    if progress is not None:
        progress(log.cycles_done, cycles)
    log = log.trimmed()
    metrics = compute_metrics(
        log,
        controller.task,
        controller.bounds,
        scenario=scenario,
        controller=controller.name,
        qp_size=controller.qp_size(),
        interrupted=interrupted,
    )
    return RunResult(log, metrics, interrupted)
