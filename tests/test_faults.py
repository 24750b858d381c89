"""Fault injection: a QP backend that finds nothing or raises, NaN kinematics, a NaN measurement.

Each fault is switched on for the cycles ``FAULTY`` of a closed-loop run of the paper's circle
(simulate's progress callback, called after every cycle, turns it on and off). At every faulty
cycle the controller must send the braking command of ``controllers.base.braking_command``,
checked here against its closed form from the docstring (k = 1: 0, k = 2: -q̇/T, each clipped to
what the bound on q^(k+1) allows from the previous command, then to the box on q^(k)), flag the
cycle FAULT, and go on; afterwards it must recover (nominal cycles, task error back within
tolerance) and the metrics must count exactly the faulty cycles.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from numpy.typing import ArrayLike

import paper_setup
from predik import (
    Controller,
    Level,
    PlanarArm,
    RunResult,
    StepResult,
    simulate,
)
from predik.qp import (
    DaqpSolver,
    QPSolution,
    QuadraticProgram,
    SolverWorkspace,
    register_solver,
)

ARM, BOUNDS, T = paper_setup.ARM, paper_setup.BOUNDS, paper_setup.T
FAULTY = frozenset(range(100, 110))  # cycles 100..109
DURATION = 0.3  # [s], 300 cycles
RECOVERED_ERROR = 1e-3  # [m], task error at the end of the run


class Switch:
    """On during the cycles in ``FAULTY``; driven by simulate's progress callback."""

    on = False

    @classmethod
    def progress(cls, done: int, total: int) -> None:
        cls.on = done in FAULTY  # called after cycle done - 1, before cycle done


@pytest.fixture(autouse=True)
def _switch_off() -> Iterator[None]:
    Switch.on = False
    yield
    Switch.on = False


class Injected(SolverWorkspace):
    """DAQP's workspace, except that while the switch is on every solve fails as ``fault`` says."""

    def __init__(self, inner: SolverWorkspace, fault: str) -> None:
        self.inner, self.fault = inner, fault

    def solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> QPSolution:
        if Switch.on:
            if self.fault == "raises":
                raise RuntimeError("injected solver crash")
            return QPSolution(None, "failed", 0, 0.0, float("nan"), {"injected": True})
        return self.inner.solve(problem, changed_rows)

    def reset(self) -> None:
        self.inner.reset()


class NoSolution(DaqpSolver):
    """DAQP, except that while the switch is on it reports a failure with no solution."""

    name = "test-no-solution"

    def workspace(self) -> SolverWorkspace:
        return Injected(super().workspace(), "no-solution")


class Raising(DaqpSolver):
    """DAQP, except that while the switch is on it raises RuntimeError."""

    name = "test-raising"

    def workspace(self) -> SolverWorkspace:
        return Injected(super().workspace(), "raises")


register_solver(NoSolution.name, NoSolution)
register_solver(Raising.name, Raising)


class NanKinematics(PlanarArm):
    """The paper's arm, whose Jacobians are NaN while the switch is on (every entry point)."""

    def position_jacobian(self, q: np.ndarray) -> np.ndarray:
        J = super().position_jacobian(q)
        return np.full_like(J, np.nan) if Switch.on else J

    def position_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, J = super().position_and_jacobian(q)
        return p, np.full_like(J, np.nan) if Switch.on else J


class NanMeasurement(Controller):
    """Wraps a controller; while the switch is on the measured state it receives is NaN."""

    name = "nan-measurement"

    def __init__(self, inner: Controller) -> None:
        self.inner = inner
        self.task, self.bounds = inner.task, inner.bounds
        self.order, self.sample_time = inner.order, inner.sample_time

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        self.inner.reset(xi0, t0)

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        measured = np.full(np.shape(xi), np.nan) if Switch.on else xi
        return self.inner.step(measured, t)


initial_state = paper_setup.initial_state


def make_controller(order: int, fault: str) -> Controller:
    solver = {"no-solution": NoSolution.name, "raises": Raising.name}.get(fault, "daqp")
    arm = NanKinematics(ARM.link_lengths) if fault == "nan-jacobian" else ARM
    task = paper_setup.circle_task(acceleration_time=0.5, arm=arm)
    controller: Controller = paper_setup.controller(order, task, solver=solver)
    if fault == "nan-state":
        controller = NanMeasurement(controller)
    return controller


def faulty_run(order: int, fault: str) -> RunResult:
    Switch.on = 0 in FAULTY
    return simulate(
        make_controller(order, fault),
        initial_state(order),
        DURATION,
        progress=Switch.progress,
        progress_every=1,
    )


def braking_reference(
    velocity_or_acceleration: np.ndarray, previous: np.ndarray, order: int
) -> np.ndarray:
    """The documented braking command, written out for the paper's bounds."""
    if order == 1:
        target = np.zeros(4)
        rate = BOUNDS.acceleration_max  # q^(k+1) = q̈ bounds the change of the velocity
        target = np.clip(target, previous - rate * T, previous + rate * T)
        return np.clip(target, BOUNDS.velocity_min, BOUNDS.velocity_max)
    target = -velocity_or_acceleration / T  # cancels q̇ in one sample; jerk is unbounded here
    return np.clip(target, BOUNDS.acceleration_min, BOUNDS.acceleration_max)


FAULTS = ["no-solution", "raises", "nan-jacobian", "nan-state"]


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("fault", FAULTS)
def test_fault_gives_braking_command_and_recovers(order: int, fault: str) -> None:
    result = faulty_run(order, fault)
    log, metrics = result.log, result.metrics
    assert not result.interrupted
    assert log.cycles_done == round(DURATION / T)
    faulty = np.zeros(log.cycles_done, dtype=bool)
    faulty[sorted(FAULTY)] = True
    # Flagged exactly where injected, and counted exactly.
    np.testing.assert_array_equal(log.level == Level.FAULT, faulty)
    assert metrics["levels"]["fault"] == len(FAULTY)
    # Every command within its box (faulty or not).
    lo, hi = BOUNDS.of(order)
    assert (log.command >= lo).all()
    assert (log.command <= hi).all()
    # The braking command, cycle by cycle, from the state at the start of the cycle.
    for i in sorted(FAULTY):
        previous = log.command[i - 1]
        expected = braking_reference(log.state[i, :, order - 1], previous, order)
        np.testing.assert_allclose(log.command[i], expected, rtol=0.0, atol=1e-12)
    # Braking slows the joints down over the faulty window.
    first, last = min(FAULTY), max(FAULTY) + 1
    speed = np.abs(log.state[:, :, 1] if order == 2 else log.command)
    assert speed[last - 1].max() <= speed[first - 1].max()
    # Recovered: no FAULT after the window, nominal cycles at the end, task met again.
    after = log.level[last:]
    assert (after != Level.FAULT).all()
    assert (log.level[-50:] <= Level.SOFT_TAIL).all()
    error, _ = paper_setup.circle_task(acceleration_time=0.5).error_norms(
        log.positions[-1:], log.task_time[-1:]
    )
    assert error[0] < RECOVERED_ERROR
    # With task scaling the task clock stops while braking: the delay is at least the window.
    assert metrics["time_scaling"]["final_delay_s"] >= len(FAULTY) * T - 1e-12


def test_fault_status_names_the_cause() -> None:
    """The StepResult of a faulty cycle says what went wrong."""
    statuses: dict[str, str] = {}
    for fault, expected in [
        ("no-solution", "QP failed"),
        ("raises", "QP solver raised RuntimeError('injected solver crash')"),
        ("nan-jacobian", "kinematics returned NaN or inf"),
        ("nan-state", "state measurement contains NaN or inf"),
    ]:
        controller = make_controller(2, fault)
        xi0 = initial_state(2)
        controller.reset(xi0)
        Switch.on = True
        result = controller.step(xi0, 0.0)
        Switch.on = False
        statuses[fault] = result.status
        assert result.level == Level.FAULT
        assert expected in result.status
        # At rest the braking command is zero (k = 2: -q̇/T = 0).
        np.testing.assert_array_equal(result.command, np.zeros(4))
        assert controller.step(xi0, 0.0).level <= Level.SOFT_TAIL  # and the next cycle works
    assert len(statuses) == 4


@pytest.mark.parametrize("order", [1, 2])
def test_braking_from_high_speed_is_clipped(order: int) -> None:
    """A NaN measurement while the arm moves fast: the braking command saturates its box."""
    from predik.controllers.base import braking_command

    state = np.zeros((4, order))
    state[:, 0] = BOUNDS.mid_range
    previous = np.array([3.0, -3.0, 0.05, 0.0])
    if order == 2:
        state[:, 1] = [3.0, -3.0, 0.05, 0.0]  # [rad/s]
        expected = np.array([-100.0, 100.0, -50.0, 0.0])  # -q̇/T clipped to ±100 rad/s²
    else:
        expected = np.array([2.9, -2.9, 0.0, 0.0])  # 0, at most 100 rad/s² · T away from u_prev
    command = braking_command(state, BOUNDS, order, T, previous)
    np.testing.assert_allclose(command, expected, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(
        command, braking_reference(state[:, order - 1], previous, order), rtol=0.0, atol=1e-12
    )
