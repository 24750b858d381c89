"""The robot protocol, the simulated robot and the loop paced on the wall clock."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest

from predik import get_builtin, simulate
from predik.exceptions import InvalidInputError
from predik.simulation.realtime import JointCommand, Pacer, RobotInterface, SimulatedRobot


def test_the_command_carries_the_state_at_the_end_of_its_period() -> None:
    """k = 3: q, q̇, q̈ after one period of constant jerk, against the Taylor closed form."""
    T, u = 1e-3, np.array([300.0, -50.0])
    q, v, a = np.array([0.1, -0.2]), np.array([0.5, 1.0]), np.array([2.0, -3.0])
    xi = np.column_stack((q, v, a)).ravel()
    robot = SimulatedRobot(3, xi, T)
    end = robot._plant.advance(xi, u)
    command = JointCommand.from_end_state(u, end, 3)
    np.testing.assert_allclose(command.position, q + v * T + a * T**2 / 2 + u * T**3 / 6)
    np.testing.assert_allclose(command.velocity, v + a * T + u * T**2 / 2)
    np.testing.assert_allclose(command.acceleration, a + u * T)
    np.testing.assert_array_equal(command.input, u)
    # k = 1: the input is the velocity, and there is no acceleration to send.
    k1 = JointCommand.from_end_state(np.array([0.3]), np.array([1.0003]), 1)
    assert (k1.position, k1.velocity, k1.acceleration) == (1.0003, 0.3, 0.0)


class RecordingRobot:
    """A robot whose measurements lag one period behind, and that keeps what it was sent."""

    def __init__(self, xi0: np.ndarray, order: int, sample_time: float) -> None:
        self.inner = SimulatedRobot(order, xi0, sample_time)
        self.n_joints, self.order, self.sample_time = self.inner.n_joints, order, sample_time
        self.sent: list[JointCommand] = []
        self.reads: list[np.ndarray] = []
        self._measured = self.inner.read()

    def read(self) -> np.ndarray:
        self.reads.append(self._measured.copy())
        return self._measured.copy()

    def write(self, command: JointCommand) -> None:
        self._measured = self.inner.read()  # what the sensors saw before this period
        self.inner.write(command)
        self.sent.append(command)


def test_the_loop_reads_and_writes_through_the_robot_interface() -> None:
    """A robot behind the protocol: the controller sees what the robot measures (here one
    period late), every command reaches the robot, and the log holds both."""
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive", 2)
    xi0 = scenario.initial_state(2)
    robot = RecordingRobot(xi0, 2, controller.sample_time)
    assert isinstance(robot, RobotInterface)
    result = simulate(controller, xi0, 0.3, robot=robot)
    log = result.log
    assert len(robot.sent) == log.cycles_done == 300
    np.testing.assert_array_equal(np.array([c.input for c in robot.sent]), log.command)
    # The states the loop logged are the robot's reads (the first is ξ0, the last read after).
    reads = np.array(robot.reads).reshape(-1, scenario.robot.n_joints, 2)
    np.testing.assert_array_equal(log.state[1:], reads)
    # The lag is visible: the measured state trails the ideal plant's.
    ideal = simulate(scenario.make_controller("predictive", 2), xi0, 0.3).log
    assert not np.allclose(ideal.state[-1], log.state[-1])


def test_the_default_robot_is_the_integrator_plant() -> None:
    """simulate with an explicit SimulatedRobot equals the default run, bit for bit."""
    scenario = get_builtin("paper-planar4")
    xi0 = scenario.initial_state(2)
    runs = [
        simulate(scenario.make_controller("predictive", 2), xi0, 0.2, robot=robot).log
        for robot in (None, SimulatedRobot(2, xi0, 1e-3))
    ]
    np.testing.assert_array_equal(runs[0].state, runs[1].state)
    np.testing.assert_array_equal(runs[0].command, runs[1].command)


def test_a_robot_unlike_the_controller_is_refused() -> None:
    scenario = get_builtin("paper-planar4")
    xi0 = scenario.initial_state(2)
    with pytest.raises(InvalidInputError, match="the robot has 4 joints, order 1"):
        simulate(
            scenario.make_controller("predictive", 2),
            xi0,
            0.1,
            robot=SimulatedRobot(1, xi0[::2], 1e-3),
        )
    with pytest.raises(InvalidInputError, match="robot must implement RobotInterface"):
        simulate(scenario.make_controller("predictive", 2), xi0, 0.1, robot=object())  # type: ignore[arg-type]


class FakeClock:
    """A clock that advances only when told (sleeps advance it, spinning reads advance it by
    a tick so a busy wait ends)."""

    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        self.now += 1e-6
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


def test_the_pacer_starts_each_period_on_time_and_counts_late_commands() -> None:
    """With a fake clock: cycle i starts at t0 + i T (never earlier), a command written more
    than T after its period began is a miss, and a late cycle makes the next ones late until
    the loop has caught up (no period is skipped)."""
    clock, T = FakeClock(), 1e-3
    pacer = Pacer(T, 6, clock=clock, sleep=True, sleeper=clock.sleep)
    work = [2e-4, 2e-4, 2.5e-3, 2e-4, 2e-4, 2e-4]  # cycle 2 overruns by 1.5 periods
    starts = []
    for i, duration in enumerate(work):
        pacer.wait(i)
        starts.append(clock.now)
        clock.now += duration
        pacer.sent(i)
    t0 = starts[0]
    assert all(s >= t0 + i * T - 1e-12 for i, s in enumerate(starts))
    # Cycles 0, 1 on time; 2 overruns; 3 starts at once 0.7 ms late, 4 at once 0.4 ms late
    # (caught up within its period); 5 on time.
    np.testing.assert_allclose(pacer.latency[:2], 2e-4, atol=1e-5)
    np.testing.assert_allclose(pacer.latency[2], 2.5e-3, atol=1e-5)
    np.testing.assert_allclose(pacer.latency[3], 1.7e-3, atol=1e-5)
    np.testing.assert_allclose(pacer.latency[4], 0.9e-3, atol=1e-5)
    np.testing.assert_allclose(pacer.latency[5], 2e-4, atol=1e-5)
    stats = pacer.stats()
    assert stats["deadline_misses"] == 2  # cycles 2 and 3
    assert stats["latency_s"]["max"] == pytest.approx(2.5e-3, abs=1e-5)
    assert stats["latency_s"]["median"] == pytest.approx(np.median(pacer.latency))


def test_a_paced_run_takes_its_duration_and_reports_its_timing() -> None:
    """simulate(realtime=True): the run does not finish before its simulated duration on the
    wall clock, gives the same motion as the unpaced run, and adds the realtime metrics."""
    scenario = get_builtin("paper-planar4")
    xi0 = scenario.initial_state(1)
    start = time.perf_counter()
    paced = simulate(scenario.make_controller("predictive", 1), xi0, 0.2, realtime=True)
    elapsed = time.perf_counter() - start
    assert elapsed >= 0.2 - 1e-3  # 200 periods of 1 ms, the first at once
    free = simulate(scenario.make_controller("predictive", 1), xi0, 0.2)
    np.testing.assert_array_equal(paced.log.command, free.log.command)
    stats: Any = paced.metrics["realtime"]
    assert 0 <= stats["deadline_misses"] <= 200
    latency = stats["latency_s"]
    assert 0.0 < latency["median"] <= latency["p99"] <= latency["max"]
    assert "realtime" not in free.metrics


def test_the_realtime_benchmark_runs_a_case_and_refuses_a_malformed_one(tmp_path) -> None:
    from predik.bench.realtime import main, parse_case

    assert parse_case("paper-planar4:predictive:2") == ("paper-planar4", "predictive", 2)
    with pytest.raises(InvalidInputError, match="SCENARIO:KIND:ORDER"):
        parse_case("paper-planar4:predictive:4")
    out = tmp_path / "realtime.json"
    main(["--duration", "0.05", "--json", str(out), "paper-planar4:local-qp:1"])
    import json

    data = json.loads(out.read_text())
    assert data["machine"]["cores"] >= 1
    (case,) = data["cases"]
    assert case["cycles"] == 50
    assert case["controller"] == "local-qp"
    assert case["realtime"]["latency_s"]["max"] > 0.0


def test_the_pacer_spins_unless_told_to_sleep() -> None:
    """By default the wait spins on the clock (no sleep call), and still starts each period
    no earlier than its time."""
    clock, T = FakeClock(), 1e-3
    pacer = Pacer(T, 3, clock=clock, sleeper=clock.sleep)
    starts = []
    for i in range(3):
        pacer.wait(i)
        starts.append(clock.now)
        pacer.sent(i)
    assert clock.sleeps == []
    assert all(s >= starts[0] + i * T - 1e-12 for i, s in enumerate(starts))
