"""Closed-loop simulation of a controller on the exact integrator plant."""

from __future__ import annotations

import gc
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..collision.avoidance import CollisionAvoidance
from ..controllers.base import Controller
from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, as_positive_float
from .log import RunLog
from .metrics import AssumedBound, RunMetrics, collision_metrics, compute_metrics
from .physics import PhysicsRobot
from .plant import IntegratorPlant
from .realtime import JointCommand, Pacer, RobotInterface, SimulatedRobot

Progress = Callable[[int, int], None]


@runtime_checkable
class Predicting(Protocol):
    """A controller that predicts its joint positions over a horizon (the predictive one)."""

    def predicted(self, derivative: int = 0) -> FloatArray:
        """q̂^(d) of the last accepted plan at the prediction instants, ``(p, n)``."""
        ...


DEFAULT_MEMORY_LIMIT = 4 * 2**30
"""The most memory [bytes] a run's log and metrics take by default (about 7 h of the paper's
arm at 1 kHz); ``simulate(max_memory=...)`` sets another limit."""


def memory_limit() -> int:
    """The default limit [bytes]: 4 GiB, or half the memory available now if that is less."""
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (AttributeError, ValueError, OSError):  # not Linux: no such sysconf name
        return DEFAULT_MEMORY_LIMIT
    return min(DEFAULT_MEMORY_LIMIT, available)


def check_log_memory(
    cycles: int, n_joints: int, order: int, sample_time: float, limit: int | None = None
) -> None:
    """Refuse a run whose log and metrics (twice the log) would not fit in ``limit`` bytes.

    Raises:
        InvalidInputError: With the memory needed and the longest duration that fits.
    """
    limit = memory_limit() if limit is None else limit
    needed = 2 * RunLog.nbytes_for(cycles, n_joints, order)
    if needed > limit:
        per_second = 2 * RunLog.nbytes_for(round(1.0 / sample_time), n_joints, order)
        # Numbers of 300 digits (a sample time of 1e-300 s) are shown in scientific notation.
        count = f"{cycles:,}" if cycles < 10**15 else f"{cycles:.3g}"
        longest = limit / per_second
        longest_text = f"{longest:,.0f}" if longest >= 1.0 else f"{longest:.3g}"
        raise InvalidInputError(
            f"a run of {count} cycles ({cycles * sample_time:g} s at {1 / sample_time:g} Hz) "
            f"needs {needed / 2**30:.3g} GiB for its log and metrics, more than the "
            f"{limit / 2**30:.1f} GiB allowed: shorten the duration (at most about "
            f"{longest_text} s here), or raise the limit with simulate(max_memory=...)"
        )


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
    range_reference: ArrayLike | None = None,
    max_memory: int | None = None,
    record_prediction: bool = False,
    assumed_bounds: Sequence[AssumedBound] = (),
    robot: RobotInterface | None = None,
    realtime: bool = False,
    collision: CollisionAvoidance | None = None,
) -> RunResult:
    """Run ``controller`` in closed loop from ξ0 for ``duration`` seconds.

    Args:
        controller: Any :class:`~predik.controllers.base.Controller`.
        xi0: Initial joint-major state, shape ``(n k,)``.
        duration: Simulated time [s]; default the task's duration.
        scenario: Name written into the metrics.
        progress: Called as ``progress(done, total)`` every ``progress_every`` cycles.
        progress_every: Cycles between progress calls.
        range_reference: q̄ of the metrics' ``range_usage`` [rad], ``(n,)``; None: the
            mid-range (a scenario's is ``scenario.tuning.reference(bounds.mid_range)``).
        max_memory: Largest memory [bytes] the log and its metrics may take (twice the log's
            arrays, :meth:`RunLog.nbytes_for`); None: :func:`memory_limit`. The run is refused
            before its first cycle beyond it.
        record_prediction: Log each cycle's predicted joint positions q̂ at t + τ_i
            (:attr:`RunLog.prediction`, ``p n`` more numbers per cycle, counted against
            ``max_memory``) when the controller predicts them (the predictive controller);
            the viewer draws them as the ghost path of the horizon.
        assumed_bounds: The bounds of the controller's that were assumed (a scenario's
            :attr:`~predik.scenarios.Scenario.assumed_bounds`), written into the metrics.
        robot: The robot the commands go to and the states come from
            (:class:`~predik.simulation.realtime.RobotInterface`); default the exact integrator
            plant from ξ0 (:class:`~predik.simulation.realtime.SimulatedRobot`). A robot's
            first :meth:`~predik.simulation.realtime.RobotInterface.read` must equal ξ0.
        realtime: Pace the loop at the sample rate on the wall clock
            (:class:`~predik.simulation.realtime.Pacer`) and add ``realtime`` (deadline misses,
            latency) to the metrics.
        collision: The scenario's obstacles and margin (:attr:`Scenario.collision
            <predik.scenarios.Scenario.collision>`): the metrics get the run's clearance
            (``clearance_min`` and its pair and time), whether or not the controller avoids
            them.

    Returns:
        The log and metrics. A ``KeyboardInterrupt`` ends the run early: the cycles run so far
        are kept, ``interrupted`` is set, and the exception is not re-raised.

    Raises:
        WorkspaceError: The task's reference leaves the robot's workspace, or ξ0 misses the
            task's start.
        InvalidInputError: ξ0 has the wrong shape, NaN, or lies outside the bounds; or the
            run's log would not fit in ``max_memory``.
    """
    T = controller.sample_time
    total_time = (
        controller.task.duration if duration is None else as_positive_float("duration", duration)
    )
    cycles = round(total_time / T)
    if cycles < 1:
        raise InvalidInputError(f"duration {total_time!r} s is shorter than one sample ({T} s)")
    n, k = controller.n_joints, controller.order
    if (
        isinstance(progress_every, bool)
        or not isinstance(progress_every, int)
        or progress_every < 1
    ):
        raise InvalidInputError(
            f"progress_every must be a positive integer, got {progress_every!r}"
        )
    if max_memory is not None:
        as_positive_float("max_memory", max_memory)
    predicts = record_prediction and isinstance(controller, Predicting)
    taus = _prediction_times(controller) if predicts else None
    predictor = controller if taus is not None and isinstance(controller, Predicting) else None
    extra = 0 if taus is None else 8 * cycles * taus.size * n  # the prediction array [bytes]
    limit = memory_limit() if max_memory is None else max_memory
    check_log_memory(cycles, n, k, T, limit - 2 * extra)  # the log and its metrics' copy
    controller.task.check_workspace()
    state = as_float_array("initial state", xi0, (n * k,))
    robot = SimulatedRobot(k, state, T) if robot is None else _checked_robot(robot, n, k, T)
    plant = IntegratorPlant(k, n, T)  # the state each command leads to, for the robot
    pacer = Pacer(T, cycles) if realtime else None
    log = RunLog.allocate(cycles, n, k, T)
    log.scenario, log.controller = scenario, controller.name
    if taus is not None:
        log.prediction = np.full((cycles, taus.size, n), np.nan)
        log.prediction_times = taus
    predictions = log.prediction
    controller.reset(state, 0.0)
    log.state[0] = state.reshape(n, k)
    interrupted = False
    if pacer is not None:  # a full collection can take milliseconds: none while paced
        gc.collect()
        gc.disable()
    try:
        for i in range(cycles):
            t = i * T
            if pacer is not None:
                pacer.wait(i)
            if i > 0:
                state = robot.read()
                log.state[i] = state.reshape(n, k)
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
            if predictor is not None and predictions is not None and result.level != Level.FAULT:
                predictions[i] = predictor.predicted(0)
            robot.write(
                JointCommand.from_end_state(result.command, plant.advance(state, result.command), k)
            )
            if pacer is not None:
                pacer.sent(i)
            log.cycles_done = i + 1
            if progress is not None and (i + 1) % progress_every == 0:
                progress(i + 1, cycles)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if pacer is not None:
            gc.enable()
    log.state[log.cycles_done] = robot.read().reshape(n, k)
    if progress is not None:
        progress(log.cycles_done, cycles)
    log = log.trimmed()
    physics = robot if isinstance(robot, PhysicsRobot) else None
    if physics is not None:  # the states the plant went through, not the noisy ones it reported
        log.state[:] = physics.executed_states()[: log.cycles_done + 1]
    metrics = compute_metrics(
        log,
        controller.task,
        controller.bounds,
        scenario=scenario,
        controller=controller.name,
        qp_size=controller.qp_size(),
        interrupted=interrupted,
        range_reference=None
        if range_reference is None
        else as_float_array("range_reference", range_reference, (n,)),
        assumed_bounds=assumed_bounds,
        plant=None if physics is None else physics.plant_metrics(),
        collision=None if collision is None else collision_metrics(log, collision),
    )
    if pacer is not None:
        metrics["realtime"] = pacer.stats(log.cycles_done)
    return RunResult(log, metrics, interrupted)


def _checked_robot(robot: RobotInterface, n: int, k: int, T: float) -> RobotInterface:
    """``robot`` if it matches the controller's joints, order and sample time."""
    if not isinstance(robot, RobotInterface):
        raise InvalidInputError(
            f"robot must implement RobotInterface (n_joints, order, sample_time, read(), "
            f"write()), got {type(robot).__name__}"
        )
    found = (robot.n_joints, robot.order, robot.sample_time)
    if found[:2] != (n, k) or not np.isclose(found[2], T, rtol=1e-12, atol=0.0):
        raise InvalidInputError(
            f"the robot has {found[0]} joints, order {found[1]} and sample time {found[2]} s; "
            f"the controller {n}, {k} and {T} s: build them alike"
        )
    return robot


def _prediction_times(controller: Controller) -> FloatArray | None:
    """τ_1 … τ_p [s] of a predicting controller's grid, or None if it has none."""
    model = getattr(controller, "model", None)
    grid = getattr(model, "grid", None)
    taus = getattr(grid, "prediction_times", None)
    return None if taus is None else np.array(taus, dtype=float)
