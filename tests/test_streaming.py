"""Streaming references (servo mode): the generator's bounds, causality, SO(3) rates, closed loop.

Independent references: the bounds are checked on a fine sampling with the jerk as the finite
difference of the sampled acceleration; the angular velocity against the finite difference of
the rotation matrices (``so3_exp``/``so3_log`` of :mod:`predik.tasks.orientation`, not the
left Jacobian); the planar arm's end effector by ``conftest.planar_fk``; the joints' jerk as the
finite difference of the logged accelerations.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

pytest.importorskip("ruckig")

from conftest import planar_fk
from predik import simulate
from predik.controllers.predictive import PredictiveConfig, PredictiveController
from predik.controllers.tuning import Tuning
from predik.exceptions import InvalidInputError
from predik.limits.bounds import JointBounds
from predik.robots.initial import closest_configuration
from predik.robots.planar import PlanarArm
from predik.simulation.log import RunLog
from predik.tasks.orientation import so3_exp, so3_log
from predik.tasks.streaming import (
    MotionLimits,
    StreamingPositionTask,
    StreamingReference,
    TargetStream,
    rotation_vector_rates,
    so3_left_jacobian,
    so3_left_jacobian_inverse,
)
from predik.timegrid import TimeGrid

LIMITS = MotionLimits(
    velocity=[0.5, 0.4, 0.3], acceleration=[2.0, 3.0, 1.5], jerk=[20.0, 30.0, 40.0]
)
ANGULAR = MotionLimits(velocity=1.0, acceleration=4.0, jerk=40.0)
DT = 2e-4  # [s] sampling of the bound checks


def check_bounds(
    values: tuple[np.ndarray, np.ndarray, np.ndarray], limits: MotionLimits, dt: float
) -> None:
    """|v|, |a| and the finite-difference jerk within the limits on every axis."""
    _, v, a = values
    vmax, amax, jmax = limits.per_axis(v.shape[-1])
    assert (np.abs(v) <= vmax * (1 + 1e-9) + 1e-12).all(), np.abs(v).max(axis=0)
    assert (np.abs(a) <= amax * (1 + 1e-9) + 1e-12).all(), np.abs(a).max(axis=0)
    jerk = np.diff(a, axis=0) / dt
    assert (np.abs(jerk) <= jmax * (1 + 1e-6)).all(), np.abs(jerk).max(axis=0)


pushes = st.lists(
    st.tuples(
        st.floats(0.0, 0.4),  # gap to the previous push [s]
        st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),  # target offset [m]
        st.booleans(),  # with a target velocity
    ),
    min_size=1,
    max_size=5,
)


@settings(max_examples=25, deadline=None)
@given(pushes)
@example(  # found by CI: Ruckig's last profile ends 1.2e-9 m off the target
    [
        (0.0, [0.0, 0.0, 0.0], False),
        (0.0, [0.0, 0.03125, 0.25], False),
        (0.3125, [0.0, -0.046875, 0.0], False),
        (0.125, [0.0, 0.0, 0.0], False),
    ]
)
def test_reference_respects_its_bounds_and_reaches_the_target(plan) -> None:
    start = np.array([0.3, 0.0, 0.5])
    reference = StreamingReference(start, LIMITS)
    t = 0.0
    vmax = LIMITS.per_axis(3)[0]
    for gap, offset, moving in plan:
        t += gap
        velocity = 0.5 * vmax * np.sign(offset) if moving else None
        reference.push(t, start + np.array(offset), velocity=velocity)
    last_target, last_velocity = start + np.array(plan[-1][1]), 0.5 * vmax * np.sign(plan[-1][1])
    times = np.arange(-0.05, t + 4.0, DT)
    values = reference.evaluate(times)
    check_bounds(values, LIMITS, DT)
    # C² at every push: no jump of position, velocity or acceleration across it.
    for push in reference.segment_starts:
        p, _, a = reference.evaluate(np.array([push - 1e-9, push + 1e-9]))
        assert np.abs(p[1] - p[0]).max() < 1e-8
        assert np.abs(a[1] - a[0]).max() < 1e-6
    # The last target is reached (and, with a velocity, passed through at that velocity).
    end = t + 10.0
    p, v, a = (x[0] for x in reference.evaluate(np.array([end])))
    if plan[-1][2]:
        np.testing.assert_allclose(v, last_velocity, atol=1e-9)
        # Past the target at v: p(t) − v t is constant once the trajectory has ended.
        later = reference.evaluate(np.array([end + 1.0]))[0][0]
        np.testing.assert_allclose(later - p, last_velocity, atol=1e-9)
    else:
        # To Ruckig's precision, not to rounding: hypothesis found a plan whose last profile
        # ends 1.2e-9 m off its target, and Ruckig alone, from the same state, ends there too.
        np.testing.assert_allclose(p, last_target, atol=1e-8)
        np.testing.assert_allclose(v, 0.0, atol=1e-9)
    np.testing.assert_allclose(a, 0.0, atol=1e-9)


def test_a_push_at_t_does_not_change_the_reference_before_t() -> None:
    reference = StreamingReference([0.0, 0.0, 0.0], LIMITS)
    reference.push(0.0, [0.2, 0.1, 0.0])
    reference.push(0.3, [-0.1, 0.2, 0.05])
    times = np.linspace(-0.1, 2.0, 2001)
    before = reference.evaluate(times)
    reference.push(0.5, [0.3, -0.2, 0.1])
    after = reference.evaluate(times)
    earlier = times <= 0.5
    for x, y in zip(before, after, strict=True):
        np.testing.assert_array_equal(x[earlier], y[earlier])  # bit for bit, up to and at t
        assert np.abs(x[~earlier] - y[~earlier]).max() > 1e-3  # and it does change after t
    # The raw targets: the latest pushed at or before each time.
    targets, rotations = reference.targets(np.array([-1.0, 0.29, 0.3, 0.6]))
    assert rotations is None
    np.testing.assert_array_equal(
        targets, [[0, 0, 0], [0.2, 0.1, 0], [-0.1, 0.2, 0.05], [0.3, -0.2, 0.1]]
    )


def test_replay_pushes_each_target_when_the_task_clock_reaches_its_stamp() -> None:
    stamps = np.array([0.0, 0.0111, 0.0222, 0.0224, 0.05])
    positions = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.2, 0.1], [0.0, 0.0]])
    reference = StreamingReference([0.0, 0.0], MotionLimits(1.0, 10.0, 100.0))
    reference.replay(TargetStream(stamps, positions))
    assert reference.duration == 0.05
    for sigma in np.arange(0, 61) * 1e-3:
        reference.observe(float(sigma))
    # Each target at the first cycle at or after its stamp; the two stamps within one cycle
    # (0.0222 and 0.0224) pushed as one, the later one.
    np.testing.assert_allclose(reference.segment_starts, [0.0, 0.012, 0.023, 0.05])
    np.testing.assert_array_equal(reference.targets(0.0235)[0], [0.2, 0.1])
    np.testing.assert_array_equal(reference.targets(0.0229)[0], [0.1, 0.0])
    # A clock that goes back starts a new run: the replay restarts.
    reference.observe(0.0)
    assert reference.segment_starts == [0.0]


def test_bad_pushes_are_refused_with_clear_messages() -> None:
    reference = StreamingReference([0.0, 0.0, 0.0], LIMITS)
    reference.push(1.0, [0.1, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match=r"pushed in time order: t = 0.5 s is before"):
        reference.push(0.5, [0.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match=r"velocity \[1.0, 0.0, 0.0\] exceeds"):
        reference.push(1.5, [0.0, 0.0, 0.0], velocity=[1.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match="has no orientation"):
        reference.push(1.5, [0.0, 0.0, 0.0], rotation=np.eye(3))
    with pytest.raises(InvalidInputError, match=r"position must have shape \(3,\)"):
        reference.push(1.5, [0.0, 0.0])
    with pytest.raises(InvalidInputError, match=r"limits.jerk must be one number or 3 numbers"):
        StreamingReference([0.0, 0.0, 0.0], MotionLimits(1.0, 1.0, [1.0, 2.0]))
    with pytest.raises(InvalidInputError, match="velocity must be a positive finite number"):
        MotionLimits(0.0, 1.0, 1.0)
    with pytest.raises(InvalidInputError, match="angular_limits"):
        StreamingReference([0.0, 0.0, 0.0], LIMITS, rotation=np.eye(3))
    with pytest.raises(InvalidInputError, match="non-decreasing"):
        TargetStream(np.array([0.0, 0.2, 0.1]), np.zeros((3, 3)))


# --- SO(3) ------------------------------------------------------------------------------------

ROTATION_VECTORS = [
    np.array([1e-4, -2e-4, 5e-5]),  # the series branch of the coefficients
    np.array([0.3, -0.2, 0.5]),
    np.array([-1.2, 0.9, 1.6]),  # 2.2 rad
]


@pytest.mark.parametrize("r", ROTATION_VECTORS)
def test_left_jacobian_rates_against_finite_differences_of_exp(r) -> None:
    rng = np.random.default_rng(3)
    rd, rdd = rng.normal(size=3), rng.normal(size=3)

    def omega_fd(t: float, h: float = 1e-6) -> np.ndarray:
        # r(t) = r + ṙ t + r̈ t²/2; ω = vee(Ṙ Rᵀ) from Exp alone.
        def R(s: float) -> np.ndarray:
            return so3_exp(r + rd * s + 0.5 * rdd * s * s)

        return so3_log(R(t + h) @ R(t - h).T) / (2 * h)

    omega, omega_dot = rotation_vector_rates(r, rd, rdd)
    np.testing.assert_allclose(omega, omega_fd(0.0), atol=1e-8)
    np.testing.assert_allclose(so3_left_jacobian(r) @ rd, omega, atol=1e-12)
    h = 1e-4
    np.testing.assert_allclose(omega_dot, (omega_fd(h) - omega_fd(-h)) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(
        so3_left_jacobian(r) @ so3_left_jacobian_inverse(r), np.eye(3), atol=1e-12
    )


def test_streamed_orientation_rates_against_finite_differences_of_the_rotation() -> None:
    R0 = so3_exp([0.1, 0.2, -0.3])
    reference = StreamingReference([0.0, 0.0, 0.0], LIMITS, R0, ANGULAR)
    reference.push(0.0, [0.0, 0.0, 0.0], rotation=so3_exp([0.6, -0.4, 0.2]) @ R0)
    reference.push(0.25, [0.0, 0.0, 0.0], rotation=so3_exp([-0.5, 0.3, 0.4]) @ R0)
    reference.push(0.4, [0.0, 0.0, 0.0], rotation=so3_exp([0.2, 0.2, -0.7]) @ R0)
    orientation = reference.orientation
    assert orientation is not None
    times = np.arange(0.0, 2.5, 1e-4)
    R, omega, omega_dot = orientation.evaluate(times)
    h = times[1] - times[0]
    fd = so3_log(R[2:] @ np.swapaxes(R[:-2], -1, -2)) / (2 * h)
    np.testing.assert_allclose(omega[1:-1], fd, atol=2e-6)  # O(h² ω̈)
    # ω̇ against the difference of ω; at the jerk's switches the central difference errs by
    # up to h |jerk| / 2 (ω̈ jumps there).
    fd_dot = (omega[2:] - omega[:-2]) / (2 * h)
    assert np.abs(omega_dot[1:-1] - fd_dot).max() < 0.5 * h * 40.0 * 1.1 + 1e-6
    # The norm bound on ω: ‖ω‖ ≤ ‖ṙ‖ ≤ √3 × the per-axis bound.
    assert np.linalg.norm(omega, axis=-1).max() <= np.sqrt(3) * 1.0 + 1e-9
    # Continuous across the pushes, and the hot path agrees with evaluate().
    R_fast, omega_fast = orientation.rotation_and_rate(times[::997])
    np.testing.assert_allclose(R_fast, R[::997], atol=1e-14)
    np.testing.assert_allclose(omega_fast, omega[::997], atol=1e-14)
    # The target orientation is reached.
    np.testing.assert_allclose(R[-1], so3_exp([0.2, 0.2, -0.7]) @ R0, atol=1e-9)


# --- closed loop on the planar arm at k = 3 ------------------------------------------------

LINKS = np.ones(4)
PLANAR_BOUNDS = JointBounds.symmetric(
    [0.0, -np.pi / 2, -np.pi / 2, -np.pi / 2],
    [np.pi, np.pi / 2, np.pi / 2, np.pi / 2],
    velocity=4.0,
    acceleration=100.0,
    jerk=5000.0,
)
START = np.array([1.0, 2.0])


@cache
def planar_q0() -> np.ndarray:
    return closest_configuration(PlanarArm(LINKS), START, PLANAR_BOUNDS)


def planar_controller(reference: StreamingReference) -> PredictiveController:
    robot = PlanarArm(LINKS)
    tuning = Tuning(sample_time=1e-3, input_weight=5e-3)
    grid = TimeGrid.growing(1e-3, n_control=4, factor=8.0, tail="viable")
    config = PredictiveConfig.from_tuning(tuning, order=3, grid=grid)
    return PredictiveController(StreamingPositionTask(robot, reference), PLANAR_BOUNDS, config)


def check_joint_bounds(log: RunLog, bounds: JointBounds, tolerance: float = 1e-6) -> None:
    """q, q̇, q̈ at every sample and the jerk Δq̈/T of every sample within the bounds."""
    state = log.state  # (N + 1, n, k)
    for derivative in range(3):
        lo, hi = bounds.of(derivative)
        values = state[:, :, derivative]
        assert (values >= lo - tolerance).all(), derivative
        assert (values <= hi + tolerance).all(), derivative
    lo, hi = bounds.of(3)
    jerk = np.diff(state[:, :, 2], axis=0) / log.sample_time
    assert (jerk >= lo * (1 + 1e-9) - tolerance).all()
    assert (jerk <= hi * (1 + 1e-9) + tolerance).all()


streams = st.tuples(
    st.integers(0, 2**32 - 1),  # seed of the walk
    st.lists(st.floats(0.05, 0.9), min_size=1, max_size=2),  # stamps of the jumps [s]
    st.floats(0.5, 8.0),  # the generator's velocity bound [m/s]
)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(streams)
def test_closed_loop_within_every_joint_bound_on_random_streams(stream) -> None:
    seed, jumps, speed = stream
    rng = np.random.default_rng(seed)
    times = np.arange(0.0, 1.0, 1 / 90)
    walk = np.cumsum(rng.normal(scale=0.01, size=(times.size, 2)), axis=0)
    for stamp in jumps:
        direction = rng.normal(size=2)
        walk[times >= stamp] += rng.uniform(0.05, 0.3) * direction / np.linalg.norm(direction)
    walk[0] = 0.0
    positions = START + np.clip(walk, -0.4, 0.4)
    # Up to 8 m/s, 200 m/s² and 5000 m/s³: faster than the joints allow (task scaling).
    reference = StreamingReference(START, MotionLimits(speed, 25.0 * speed, 600.0 * speed))
    reference.replay(TargetStream(times, positions))
    result = simulate(planar_controller(reference), initial_state(), 1.2)
    check_joint_bounds(result.log, PLANAR_BOUNDS)
    # Every push happened at a logged task time σ, at or after its target's stamp.
    sigma = result.log.task_time
    for push in reference.segment_starts:
        assert np.isclose(sigma, push, rtol=0, atol=1e-12).any()


def initial_state() -> np.ndarray:
    state = np.zeros((4, 3))
    state[:, 0] = planar_q0()
    return state.ravel()


def test_closed_loop_follows_the_generated_reference_and_scales_when_too_fast() -> None:
    times = np.arange(0.0, 1.5, 1 / 90)
    positions = np.tile(START, (times.size, 1))
    positions[times >= 0.1] += [-0.3, 0.3]  # a 42 cm jump
    slow = StreamingReference(START, MotionLimits(0.5, 5.0, 100.0))
    slow.replay(TargetStream(times, positions))
    fast = StreamingReference(START, MotionLimits(20.0, 500.0, 20000.0))
    fast.replay(TargetStream(times, positions))
    for reference, scaled in ((slow, False), (fast, True)):
        result = simulate(planar_controller(reference), initial_state(), 1.5)
        log = result.log
        check_joint_bounds(log, PLANAR_BOUNDS)
        # The end effector (FK written out) against the reference history at σ.
        tip = np.array([planar_fk(q, LINKS) for q in log.positions])
        error = np.linalg.norm(tip - reference.evaluate(log.task_time)[0], axis=1)
        metrics = result.metrics
        np.testing.assert_allclose(metrics["task_error_max"], error.max(), rtol=1e-9)
        target = np.linalg.norm(tip - reference.targets(log.task_time)[0], axis=1)
        np.testing.assert_allclose(metrics["target_error_max"], target.max(), rtol=1e-9)
        np.testing.assert_allclose(
            metrics["target_error_rms"], np.sqrt(np.mean(target**2)), rtol=1e-9
        )
        assert metrics["target_error_max"] > 0.4  # the jump itself
        if scaled:  # the joints cannot follow 20 m/s: the task clock slows down
            assert metrics["time_scaling"]["min"] < 0.9
            assert error.max() < 1e-3
        else:
            assert metrics["time_scaling"]["min"] == 1.0
            assert error.max() < 1e-5
            assert target[-1] < 1e-5  # settled on the target


# --- panda-teleop -----------------------------------------------------------------------------


@pytest.mark.robots
def test_teleop_stream_is_recorded_like_with_jumps_and_a_stop() -> None:
    pytest.importorskip("pinocchio")
    from predik.scenarios.teleop import TELEOP_JUMPS, TELEOP_STOP, teleop_stream

    p0, R0 = np.array([0.3, 0.0, 0.5]), so3_exp([np.pi, 0.0, 0.0])
    stream = teleop_stream(p0, R0)
    again = teleop_stream(p0, R0)
    np.testing.assert_array_equal(stream.positions, again.positions)  # deterministic
    times = stream.times
    assert times.size == 901
    assert times[0] == 0.0
    assert (np.diff(times) > 0).all()
    periods = np.diff(times)
    assert abs(np.median(periods) - 1 / 90) < 1e-3
    assert periods.max() < 1 / 90 + 2e-3
    np.testing.assert_array_equal(stream.positions[0], p0)
    steps = np.linalg.norm(np.diff(stream.positions, axis=0), axis=1)
    for stamp in TELEOP_JUMPS:
        i = int(np.argmax(times >= stamp))
        assert 0.05 - 0.01 <= steps[i - 1] <= 0.10 + 0.01  # the jump, plus one walk step
    ordinary = np.delete(steps, [int(np.argmax(times >= s)) - 1 for s in TELEOP_JUMPS])
    assert ordinary.max() < 0.01  # a smooth walk between the jumps
    still = (times >= TELEOP_STOP[0] + 0.02) & (times < TELEOP_STOP[1])
    assert np.ptp(stream.positions[still], axis=0).max() == 0.0  # the operator holds still
    assert np.abs(stream.positions - p0).max() < 0.12 + 0.10  # the box, plus a jump


@pytest.mark.slow
@pytest.mark.robots
def test_panda_teleop_predictive_k3_exceeds_no_bound_and_pink_beside_it() -> None:
    pytest.importorskip("pinocchio")
    pytest.importorskip("pink")
    from predik import get_builtin

    scenario = get_builtin("panda-teleop")
    assert scenario.comparison_runs == (("predictive", 3), ("pink", 1))
    reference = scenario.task.position
    results = {}
    for kind, order in scenario.comparison_runs:
        result = simulate(scenario.make_controller(kind, order), scenario.initial_state(order))
        hand = scenario.robot.frame_pose(result.log.positions)[0]
        sigma = result.log.task_time
        results[kind] = (result, hand, reference.evaluate(sigma)[0], reference.targets(sigma)[0])
    result, hand, generated, targets = results["predictive"]
    metrics = result.metrics
    assert metrics["levels"]["nominal"] == metrics["cycles"] == 10000
    assert metrics["violation"] == {
        "position": 0.0,
        "velocity": 0.0,
        "acceleration": 0.0,
        "jerk": 0.0,
    }
    check_joint_bounds(result.log, scenario.bounds)
    # The hand follows the generated reference to 1e-7 m: its error against the raw targets
    # is the generator's lag behind them.
    assert np.linalg.norm(hand - generated, axis=1).max() < 1e-7
    lag = np.linalg.norm(generated - targets, axis=1)
    np.testing.assert_allclose(metrics["target_error_rms"], np.sqrt(np.mean(lag**2)), atol=1e-7)
    np.testing.assert_allclose(metrics["target_error_max"], lag.max(), atol=1e-7)
    assert 0.05 < metrics["target_error_max"] <= 0.105  # the largest jump, caught up smoothly
    assert metrics["target_error_rms"] < 0.05
    # pink servoing to the raw targets: no jerk bound, and the jumps show.
    pink, pink_hand, _, pink_targets = results["pink"]
    pm = pink.metrics
    _, jerk_max = scenario.bounds.of(3)
    assert pm["peak"]["jerk"] > 10 * jerk_max.max()
    assert pm["violation"]["jerk"] > 0.0
    assert pm["peak"]["acceleration"] > metrics["peak"]["acceleration"]
    error = np.linalg.norm(pink_hand - pink_targets, axis=1)
    np.testing.assert_allclose(pm["target_error_rms"], np.sqrt(np.mean(error**2)), rtol=1e-9)
