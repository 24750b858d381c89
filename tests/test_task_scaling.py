"""Task scaling in time on the paper's circle done far faster than in the paper.

The paper draws the circle in 3 s. Here the same robot and bounds (Table 2) draw it in 1.0 s
and 0.5 s (trapezoidal law, acceleration phase duration / 6, peak speeds 7.5 and 15 m/s), and
run 3 × duration so that the delayed task can finish. The references are independent of the
controller's code: the planar FK written link by link (``conftest.planar_fk``), the circle and
the trapezoidal law written from their definitions, and the delay summed from the logged rates.

What the code guarantees, and what is asserted:
- the applied command lies in its box exactly (it is clipped after the solve);
- at cycles solved with the in-horizon state rows hard (NOMINAL, SOFT_TAIL, SCALED) the next
  sample's state lies in its bounds up to DAQP's primal tolerance, 1e-6 (the first prediction
  instant is τ_1 = T);
- the path is preserved: the end effector stays within ``PATH_TOLERANCE[k]`` of the circle.
  k = 2: 1e-3 m (measured 2.2e-5 m at 0.5 s). k = 1: 1.5e-3 m, because the end-point rule of
  (32) is first order in T (docs/design.md, "Drift of the linearised task"): at 7.5-15 m/s the
  nominal cycles alone already miss the path by up to 1.0e-3 m, scaling or not (measured
  1.34e-3 m at 0.5 s).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

import paper_setup
from conftest import planar_fk, trapezoidal_progress
from predik import (
    Level,
    RunResult,
    simulate,
)
from predik.scenarios import paper_bounds

pytestmark = pytest.mark.slow

LENGTHS = np.ones(4)
CENTER, RADIUS = np.array([0.0, 2.0]), 1.0
STATE_TOLERANCE = 1e-6  # DAQP primal_tol on the hard rows [rad, rad/s]
PATH_TOLERANCE = {1: 1.5e-3, 2: 1e-3}  # [m], see the module docstring
HARD_STATE_LEVELS = (Level.NOMINAL, Level.SOFT_TAIL, Level.SCALED)


@cache
def run(order: int, duration: float, task_scaling: bool = True) -> RunResult:
    """The paper's planar4 scenario with the circle done in ``duration`` seconds."""
    task = paper_setup.circle_task(duration)
    controller = paper_setup.controller(order, task, task_scaling=task_scaling)
    return simulate(controller, paper_setup.initial_state(order), 3.0 * duration)


def end_effector(result: RunResult) -> np.ndarray:
    return np.array([planar_fk(q, LENGTHS) for q in result.log.positions])


def distance_from_circle(result: RunResult) -> np.ndarray:
    """|‖f(q) - c‖ - r| at every sample [m]."""
    return np.abs(np.linalg.norm(end_effector(result) - CENTER, axis=1) - RADIUS)


CASES = [(2, 1.0), (2, 0.5), (1, 1.0), (1, 0.5)]


@pytest.mark.parametrize(("order", "duration"), CASES)
def test_path_is_preserved(order: int, duration: float) -> None:
    result = run(order, duration)
    assert distance_from_circle(result).max() < PATH_TOLERANCE[order]
    # Against the reference at the task clock σ (log.task_time), from the law's definition.
    theta = 2.0 * np.pi * trapezoidal_progress(result.log.task_time, duration, duration / 6)
    desired = CENTER + RADIUS * np.stack((np.cos(theta), np.sin(theta)), axis=1)
    error = np.linalg.norm(desired - end_effector(result), axis=1)
    assert error.max() < PATH_TOLERANCE[order]
    assert result.metrics["task_error_max"] == pytest.approx(error.max(), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize(("order", "duration"), CASES)
def test_bounds_hold(order: int, duration: float) -> None:
    result = run(order, duration)
    log, bounds = result.log, paper_bounds()
    levels = log.level
    assert not np.isin(levels, [Level.SOFT_STATE, Level.TASK_RELAXED, Level.FAULT]).any()
    # The command box q^(k) exactly.
    lo, hi = bounds.of(order)
    assert (log.command >= lo).all()
    assert (log.command <= hi).all()
    # The states q .. q^(k-1) after every cycle (all cycles have hard in-horizon rows here).
    assert np.isin(levels, HARD_STATE_LEVELS).all()
    for d in range(order):
        lo, hi = bounds.of(d)
        values = log.state[1:, :, d]
        assert (values >= lo - STATE_TOLERANCE).all()
        assert (values <= hi + STATE_TOLERANCE).all()
    violation = result.metrics["violation"]
    assert violation["position"] <= STATE_TOLERANCE
    if order == 2:
        assert violation["velocity"] <= STATE_TOLERANCE
        assert violation["acceleration"] == 0.0  # the command
    else:
        assert violation["velocity"] == 0.0  # the command; no acceleration bound for k = 1


@pytest.mark.parametrize(("order", "duration"), [(2, 0.5), (1, 1.0), (1, 0.5)])
def test_scaling_slows_down_and_recovers(order: int, duration: float) -> None:
    result = run(order, duration)
    log, metrics = result.log, result.metrics
    rates = log.time_scaling
    assert np.count_nonzero(log.level == Level.SCALED) > 0
    assert metrics["time_scaling"]["min"] == rates.min() < 1.0
    assert (rates >= 0.0).all()
    assert (rates <= 1.0).all()
    # Back to nominal speed: the last tenth of the run at rate 1, NOMINAL cycles.
    tail = slice(-len(rates) // 10, None)
    np.testing.assert_array_equal(rates[tail], 1.0)
    assert (log.level[tail] == Level.NOMINAL).all()
    # The delay is the lost progress, Σ (1 - rate) T, and the delayed task finished.
    delay = float(np.sum(1.0 - rates) * log.sample_time)
    assert delay > 0.0
    assert metrics["time_scaling"]["final_delay_s"] == pytest.approx(delay, abs=1e-9)
    assert log.task_time[-1] > duration


def test_feasible_fast_circle_is_not_scaled() -> None:
    """k = 2 does the 1.0 s circle within the bounds: the scaling stays at 1, no delay."""
    result = run(2, 1.0)
    np.testing.assert_array_equal(result.log.time_scaling, 1.0)
    assert abs(result.metrics["time_scaling"]["final_delay_s"]) < 1e-9
    assert np.count_nonzero(result.log.level == Level.SCALED) == 0


def test_without_scaling_the_deformation_is_flagged() -> None:
    """task_scaling=False on the 0.5 s circle (k = 2): the path is deformed, and flagged."""
    result = run(2, 0.5, task_scaling=False)
    levels = result.metrics["levels"]
    assert levels["scaled"] == 0
    assert levels["soft_state"] > 0
    assert levels["task_relaxed"] > 0
    assert levels["fault"] == 0  # the controller recovers (it used to lock up in FAULT)
    distance = distance_from_circle(result)
    assert distance.max() > 0.1
    # Every sample off the path comes after the first flagged cycle.
    first_flag = int(np.argmax(result.log.level >= Level.SOFT_STATE))
    assert (distance[: first_flag + 1] < PATH_TOLERANCE[2]).all()
    # And the task is met again at the end (recovered).
    assert distance[-1] < 1e-6
