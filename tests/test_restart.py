"""k = 1 with task scaling: the cycles that cannot wait start again from the measurement.

What the restart of :mod:`predik.controllers.predictive` ("Waiting at k = 1") must guarantee,
on ``planar4-crossing`` at k = 1, whose restarts begin at cycle 563 (measured):

- the in-place controller (the default) and the plain one (``workspace=False``) solve the same
  QPs and send the same commands through a restart stretch, and ``build()`` returns the QP that
  ``step()`` then solves;
- a restarted cycle's QP is the paper's (33) linearised at the measured q0 at every control
  instant, with the task clock set back by the error's first-order time offset: checked
  against the arm's kinematics and the circle written out here;
- a NaN measurement in a stretch faults as elsewhere, ``reset()`` forgets the stretch, the
  restart survives ``relinearize``, k = 2 and k = 1 without task scaling never restart, and
  the task clock never goes back (a streaming task's replay would restart).
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from predik import get_builtin, simulate
from predik.controllers.predictive import PredictiveController
from predik.cycle import Level
from predik.cycle.distance import DistanceRows
from predik.exceptions import InvalidInputError
from predik.qp import QuadraticProgram
from predik.robots.initial import closest_configuration
from predik.scenarios.builtin import OBSTACLE_MARGIN, PLANAR_LINK_RADIUS
from predik.simulation.plant import IntegratorPlant

CYCLES = 800  # 0.8 s: the restarts begin at cycle 563 (measured), 236 restarted cycles
FIRST_RESTART = 563


# -- independent references: the paper's arm, its circle and the disc, written out ------------


def joint_points(q: np.ndarray) -> np.ndarray:
    """Base, joints and tip of the 4-link unit arm, link by link, ``(5, 2)``."""
    points, phi = [np.zeros(2)], 0.0
    for angle in q:
        phi += angle
        points.append(points[-1] + [np.cos(phi), np.sin(phi)])
    return np.array(points)


def jacobian(q: np.ndarray) -> np.ndarray:
    """d tip / d q of the unit arm: joint j moves the tip about joint j, ``(2, 4)``."""
    points = joint_points(q)
    arms = points[-1] - points[:-1]  # joint j to the tip
    return np.array([-arms[:, 1], arms[:, 0]])


def circle(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """x_d and ẋ_d of the circle (centre (0, 2), radius 1, from (1, 2), counter-clockwise) in
    3 s with a trapezoidal speed (0.5 s ramps): the paper's, ``planar4-crossing``'s task."""
    duration, ramp = 3.0, 0.5
    cruise = 1.0 / (duration - ramp)
    accel = cruise / ramp
    t = min(max(sigma, 0.0), duration)
    if t < ramp:
        s, rate = 0.5 * accel * t**2, accel * t
    elif t <= duration - ramp:
        s, rate = 0.5 * accel * ramp**2 + cruise * (t - ramp), cruise
    else:
        s, rate = 1.0 - 0.5 * accel * (duration - t) ** 2, accel * (duration - t)
    angle = 2.0 * np.pi * s
    point = np.array([np.cos(angle), 2.0 + np.sin(angle)])
    return point, 2.0 * np.pi * rate * np.array([-np.sin(angle), np.cos(angle)])


def disc_centre(t: float) -> np.ndarray:
    """The crossing disc: on the circle 30° ahead of the start until 1.2 s, then 0.5 m radially
    outward by 1.5 s."""
    radial = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    return np.array([0.0, 2.0]) + radial * (1.0 + 0.5 * np.clip((t - 1.2) / 0.3, 0.0, 1.0))


def clearance(q: np.ndarray, t: float) -> float:
    """The links' capsules (radius 0.05 m) to the disc (radius 0.1 m) [m]."""
    points, centre = joint_points(q), disc_centre(t)
    gaps = []
    for a, b in itertools.pairwise(points):
        s = np.clip((centre - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        gaps.append(np.linalg.norm(centre - (a + s * (b - a))))
    return float(min(gaps)) - PLANAR_LINK_RADIUS - 0.1


def clock_lead(q0: np.ndarray, sigma: float, sample_time: float) -> float:
    """τ = ẋ_dᵀ e0 / ‖ẋ_d‖², within [0, min(T, σ)]; 0 where the reference stands."""
    point, velocity = circle(sigma)
    speed = float(velocity @ velocity)
    if speed == 0.0:
        return 0.0
    tip = joint_points(q0)[-1]
    lead = float(velocity @ (point - tip)) / speed
    return float(np.clip(lead, 0.0, max(0.0, min(sample_time, sigma))))


# -- the two controllers ----------------------------------------------------------------------


def crossing_pair(**options: Any) -> tuple[Any, PredictiveController, PredictiveController]:
    """``planar4-crossing`` at k = 1: the in-place controller and the plain one (each with its
    own distance rows: the rows keep per-cycle certificates)."""
    scenario = get_builtin("planar4-crossing")
    fast = scenario.make_controller("predictive", 1)
    assert isinstance(fast, PredictiveController)
    avoidance = scenario.collision
    others = tuple(c for c in fast.config.constraints if not isinstance(c, DistanceRows))

    def rows() -> DistanceRows:
        return DistanceRows(
            avoidance.scene, avoidance.margin, avoidance.pairs_per_instant, avoidance.instants
        )

    config = replace(fast.config, constraints=(*others, rows()), **options)
    fast = PredictiveController(scenario.task, scenario.bounds, config)
    plain = PredictiveController(
        scenario.task,
        scenario.bounds,
        replace(config, workspace=False, constraints=(*others, rows())),
    )
    return scenario, fast, plain


def qp_difference(got: QuadraticProgram | None, expected: QuadraticProgram) -> float:
    """Largest difference of two QPs relative to each array's largest finite entry (≥ 1).

    Infinite bounds must agree exactly, and rows unbounded on both sides (ignored by the
    solver: the distance rows of instants with no pair within reach) are not compared: the
    in-place distance rows leave their matrix as it was.
    """
    assert got is not None
    assert got.n_eq == expected.n_eq
    np.testing.assert_array_equal(got.soft, expected.soft)
    used = np.isfinite(expected.lower) | np.isfinite(expected.upper)
    worst = 0.0
    for name in ("H", "g", "A", "lower", "upper", "lb", "ub"):
        a, b = getattr(got, name), getattr(expected, name)
        if name == "A":
            a, b = a[used], b[used]
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b), err_msg=name)
        finite = np.isfinite(b)
        scale = max(1.0, float(np.abs(b[finite]).max(initial=0.0)))
        worst = max(worst, float(np.abs(a[finite] - b[finite]).max(initial=0.0)) / scale)
    return worst


@pytest.fixture(scope="module")
def crossing_run() -> dict[str, Any]:
    """Both controllers side by side for CYCLES samples (the arm follows the in-place one):
    at every cycle that starts restarted, ``build()`` of both before the step and what each
    solved after it; the worst differences."""
    scenario, fast, plain = crossing_pair()
    xi = scenario.initial_state(1)
    T = fast.sample_time
    plant = IntegratorPlant(1, fast.n_joints, T)
    fast.reset(xi)
    plain.reset(xi)
    record: dict[str, Any] = {"restarted": [], "levels": [], "entered": []}
    worst_command = worst_qp = worst_build = worst_rate = 0.0
    for i in range(CYCLES):
        t = i * T
        assert fast._restarted == plain._restarted, i
        was = fast._restarted
        if was:
            built, built_plain = fast.build(xi, t), plain.build(xi, t)
            sigma, scaling = fast.task_clock(t), fast._scaling
        got, reference = fast.step(xi, t), plain.step(xi, t)
        assert got.level == reference.level, (i, got.level, reference.level)
        worst_command = max(worst_command, float(np.abs(got.command - reference.command).max()))
        worst_rate = max(worst_rate, abs(got.time_scaling - reference.time_scaling))
        worst_qp = max(worst_qp, qp_difference(fast.problem, plain.problem))
        if was:  # one solve from the measurement: build() is what step() solved
            worst_build = max(
                worst_build,
                qp_difference(fast.problem, built),
                qp_difference(plain.problem, built_plain),
                qp_difference(built_plain, built),
            )
            record["restarted"].append((i, xi.copy(), sigma, scaling, built))
        elif fast._restarted:
            record["entered"].append(i)
        record["levels"].append(got.level)
        xi = plant.advance(xi, got.command)
    record.update(
        scenario=scenario,
        controller=fast,
        worst_command=worst_command,
        worst_qp=worst_qp,
        worst_build=worst_build,
        worst_rate=worst_rate,
        delays=(fast.delay, plain.delay),
    )
    return record


def test_plain_and_in_place_controllers_agree_through_a_restart_stretch(
    crossing_run: dict[str, Any],
) -> None:
    run = crossing_run
    assert run["entered"] == [FIRST_RESTART]
    assert len(run["restarted"]) == CYCLES - FIRST_RESTART - 1  # the stretch lasts to 1.28 s
    levels = run["levels"]
    assert set(levels) == {Level.NOMINAL, Level.SCALED}
    # Same levels (asserted per cycle), same QPs and commands: 1.7e-10 rad/s and 6.3e-13
    # relative, measured (the QPs are the same to rounding, DAQP's warm and cold solutions
    # of them within 1e-9 as in tests/test_workspace.py).
    assert run["worst_command"] <= 1e-9
    assert run["worst_qp"] <= 1e-9
    assert run["worst_rate"] <= 1e-9
    assert run["delays"][0] == pytest.approx(run["delays"][1], abs=1e-12)


def test_build_returns_the_qp_a_restarted_step_solves(crossing_run: dict[str, Any]) -> None:
    assert len(crossing_run["restarted"]) > 200
    assert crossing_run["worst_build"] <= 1e-9  # measured 6.3e-13


def test_a_restarted_cycle_is_linearised_at_the_measurement_with_the_clock_set_back(
    crossing_run: dict[str, Any],
) -> None:
    """(33) at k = 1 (F_1c = I): the task rows of control instant i are J(q0) u_i = ẋ_d(σ' +
    s b_i) + K e^{-K b_i} (x_d(σ') − f(q0)), with σ' the clock set back onto the tip."""
    controller = crossing_run["controller"]
    T, K = controller.sample_time, controller.config.clik_gain
    ends = controller.model.grid.control_ends
    c, n, m = ends.size, controller.n_joints, 2
    leads = []
    for _, xi, sigma, scaling, problem in crossing_run["restarted"]:
        q0 = xi
        lead = clock_lead(q0, sigma, T)
        leads.append(lead)
        sigma_set = sigma - lead
        A_eq = problem.A[: c * m].reshape(c, m, c, n)
        J = jacobian(q0)
        for i in range(c):
            for j in range(c):
                expected = J if i == j else np.zeros((m, n))
                np.testing.assert_allclose(A_eq[i, :, j], expected, rtol=0.0, atol=1e-12)
        point, _ = circle(sigma_set)
        error = point - joint_points(q0)[-1]
        b_eq = problem.upper[: c * m].reshape(c, m)
        for i, b in enumerate(ends):
            expected = circle(sigma_set + scaling * b)[1] + K * np.exp(-K * b) * error
            np.testing.assert_allclose(b_eq[i], expected, rtol=0.0, atol=1e-9)
        np.testing.assert_array_equal(problem.lower[: c * m], problem.upper[: c * m])
    leads = np.array(leads)
    # The tip is held a few 1e-5 m behind the clock: set back by 1e-7…1e-5 s, within a sample.
    assert (leads >= 0.0).all()
    assert (leads <= T).all()
    assert leads.max() > 0.0


def test_the_clock_lead_is_zero_where_the_reference_stands() -> None:
    """At σ = 0 (the trapezoid starts at rest) and after the circle (it ends at rest) ẋ_d = 0:
    nothing to set back, whatever the error; a finite lead elsewhere is at most a sample."""
    scenario = get_builtin("planar4-crossing")
    controller = scenario.make_controller("predictive", 1)
    assert isinstance(controller, PredictiveController)
    q = scenario.initial_state(1) + 0.3  # 0.3 rad off at every joint: the tip far off the path
    for sigma in (0.0, 3.0, 3.5, 1e6):
        assert circle(sigma)[1] @ circle(sigma)[1] == 0.0
        assert controller._clock_lead(q, sigma) == 0.0
    T = controller.sample_time
    for sigma in (1e-4, 0.3, 1.7, 2.9):
        expected = clock_lead(q, sigma, T)
        assert controller._clock_lead(q, sigma) == pytest.approx(expected, abs=1e-15)
        assert 0.0 <= controller._clock_lead(q, sigma) <= min(T, sigma)
    # The tip on the path 50 ms ahead of the clock: no lead (never negative); 0.4 ms behind
    # it: the clock leads by 0.4 ms to first order.
    ahead = closest_configuration(scenario.robot, circle(1.05)[0], scenario.bounds)
    np.testing.assert_allclose(joint_points(ahead)[-1], circle(1.05)[0], atol=1e-9)
    assert controller._clock_lead(ahead, 1.0) == 0.0
    behind = closest_configuration(scenario.robot, circle(0.9996)[0], scenario.bounds)
    assert controller._clock_lead(behind, 1.0) == pytest.approx(4e-4, rel=1e-3)


def run_to(controller: PredictiveController, scenario: Any, cycles: int) -> np.ndarray:
    """Reset at the initial state and step ``cycles`` samples; the state reached."""
    xi = scenario.initial_state(1)
    controller.reset(xi)
    plant = IntegratorPlant(1, controller.n_joints, controller.sample_time)
    for i in range(cycles):
        xi = plant.advance(xi, controller.step(xi, i * controller.sample_time).command)
    return xi


def nan_in_the_stretch(start: int) -> tuple[list[Level], float]:
    """A NaN measurement at cycle ``start`` (in the restart stretch): the fault checked, then
    200 cycles; their levels and the smallest clearance (both controllers alike)."""
    scenario, fast, plain = crossing_pair()
    T = fast.sample_time
    xi = run_to(fast, scenario, start)
    assert run_to(plain, scenario, start) == pytest.approx(xi, abs=1e-9)
    assert fast._restarted
    assert plain._restarted
    bad = xi.copy()
    bad[2] = np.nan
    t = start * T
    with pytest.raises(InvalidInputError, match="NaN"):
        fast.build(bad, t)
    delay = fast.delay
    got, reference = fast.step(bad, t), plain.step(bad, t)
    assert got.level == reference.level == Level.FAULT
    assert "NaN" in got.status
    assert np.isfinite(got.command).all()
    # Both brake from the last valid state moved ahead by its command (those agree to 1e-10:
    # the braking command, computed per sample, differed by 2.4e-9 with the NumPy distance
    # rows and by 1.2e-8 with the compiled ones, whose rounding differs, measured).
    np.testing.assert_allclose(got.command, reference.command, rtol=0.0, atol=5e-8)
    assert got.time_scaling == 0.0
    assert fast.delay == pytest.approx(delay + T, abs=1e-15)  # the clock stopped
    # The joints brake from the last valid state; then both controllers alike.
    plant = IntegratorPlant(1, fast.n_joints, T)
    xi = plant.advance(xi, got.command)
    levels, nearest = [], np.inf
    for i in range(start + 1, start + 200):
        got, reference = fast.step(xi, i * T), plain.step(xi, i * T)
        assert got.level == reference.level
        np.testing.assert_allclose(got.command, reference.command, rtol=0.0, atol=1e-9)
        levels.append(got.level)
        xi = plant.advance(xi, got.command)
        nearest = min(nearest, clearance(xi, (i + 1) * T))
    return levels, nearest


def test_a_nan_measurement_in_a_restart_stretch_faults_and_the_wait_goes_on() -> None:
    levels, nearest = nan_in_the_stretch(900)
    assert set(levels) <= {Level.NOMINAL, Level.SCALED}
    assert nearest >= OBSTACLE_MARGIN - 1e-9  # measured 0.02 + 8e-9


@pytest.fixture(scope="module")
def nan_early() -> tuple[list[Level], float]:
    return nan_in_the_stretch(FIRST_RESTART + 20)


def test_a_nan_measurement_early_in_a_restart_stretch_does_not_pass_the_disc(
    nan_early: tuple[list[Level], float],
) -> None:
    """The braking sample leaves the tip inside the margin (the stretch's joints chatter at
    ±4 rad/s); every later cycle is soft-state, which slows the task rather than relax the
    rows (with the nominal scaling weights it drove through the disc, -0.149 m)."""
    levels, nearest = nan_early
    assert set(levels) <= {Level.NOMINAL, Level.SCALED, Level.SOFT_STATE}
    assert nearest > OBSTACLE_MARGIN - 2e-3  # measured 0.0184 m (margin 0.02)


@pytest.mark.xfail(
    strict=True,
    reason="known: the braking sample leaves the tip inside the margin, and the path (s >= 0) "
    "keeps it there: the soft-state cycles hold it 1.6-2.6 mm inside until the disc has gone",
)
def test_a_nan_measurement_early_in_a_restart_stretch_keeps_the_margin(
    nan_early: tuple[list[Level], float],
) -> None:
    levels, nearest = nan_early
    assert set(levels) <= {Level.NOMINAL, Level.SCALED}  # measured 199 soft_state cycles
    assert nearest >= OBSTACLE_MARGIN - 1e-9  # measured 0.0184 m


def test_reset_forgets_the_restart_stretch() -> None:
    """After reset() the controller runs as a new one: the same QPs, levels and commands."""
    scenario, used, _ = crossing_pair()
    run_to(used, scenario, FIRST_RESTART + 20)
    assert used._restarted
    fresh = crossing_pair()[1]
    xi = scenario.initial_state(1)
    used.reset(xi)
    fresh.reset(xi)
    assert not used._restarted
    assert used.delay == 0.0
    assert used.task_clock(0.0) == 0.0
    T = used.sample_time
    plant = IntegratorPlant(1, used.n_joints, T)
    for i in range(FIRST_RESTART + 20):
        t = i * T
        assert used._restarted == fresh._restarted, i
        assert qp_difference(used.build(xi, t), fresh.build(xi, t)) == 0.0, i
        got, reference = used.step(xi, t), fresh.step(xi, t)
        assert got.level == reference.level, i
        np.testing.assert_allclose(got.command, reference.command, rtol=0.0, atol=1e-12)
        xi = plant.advance(xi, got.command)
    assert used._restarted


def test_a_restart_survives_relinearize() -> None:
    """With relinearize = 1 a re-linearised pass fell below the scaled level and the stretch
    relaxed the state bounds on 151 cycles (measured, before the fix); a cycle started again
    keeps its rows at q0, and both controllers agree."""
    scenario, fast, plain = crossing_pair(relinearize=1)
    T = fast.sample_time
    xi = scenario.initial_state(1)
    fast.reset(xi)
    plain.reset(xi)
    plant = IntegratorPlant(1, fast.n_joints, T)
    levels, restarted, worst = set(), 0, 0.0
    for i in range(1400):
        got, reference = fast.step(xi, i * T), plain.step(xi, i * T)
        assert got.level == reference.level, i
        worst = max(worst, float(np.abs(got.command - reference.command).max()))
        levels.add(got.level)
        restarted += fast._restarted
        xi = plant.advance(xi, got.command)
        assert clearance(xi, (i + 1) * T) >= OBSTACLE_MARGIN - 1e-9, i
    assert levels == {Level.NOMINAL, Level.SCALED}
    assert restarted > 600  # measured 734
    assert worst <= 1e-9  # measured 1.5e-10


@pytest.mark.parametrize(
    ("order", "task_scaling"), [(2, True), (1, False)], ids=["k2", "k1-no-scaling"]
)
def test_only_k1_with_task_scaling_restarts(order: int, task_scaling: bool) -> None:
    """The runner is never re-linearised at the measurement and the clock lead never asked;
    k = 1 without task scaling falls to soft_state at the disc."""
    scenario = get_builtin("planar4-crossing")
    controller = scenario.make_controller("predictive", order)
    assert isinstance(controller, PredictiveController)
    controller = PredictiveController(
        controller.task, controller.bounds, replace(controller.config, task_scaling=task_scaling)
    )

    def refuse(q: np.ndarray) -> None:
        raise AssertionError("linearize_at called")

    def no_lead(q0: np.ndarray, sigma: float) -> float:
        raise AssertionError("_clock_lead called")

    controller.runner.linearize_at = refuse  # type: ignore[method-assign]
    controller._clock_lead = no_lead  # type: ignore[method-assign]
    result = simulate(controller, scenario.initial_state(order), 0.8)
    assert not controller._restarted
    rates = result.log.time_scaling
    assert (rates >= 0.0).all()
    assert (rates <= 1.0).all()
    levels = result.metrics["levels"]
    assert levels["fault"] == 0
    if not task_scaling:
        assert (rates == 1.0).all()
        assert levels["soft_state"] > 0  # where k = 1 with task scaling starts again


def test_the_task_clock_never_goes_back_through_a_restart_stretch() -> None:
    """The restart sets the clock back onto the end effector, but never before the last
    cycle's σ: a streaming task's replay restarts when its clock goes back (its pushes dropped,
    the reference back at its start), and pushes at the task clock must come in time order.
    On ``planar4-crossing`` the clock went back at 333 cycles by up to 2e-6 s, and by one
    rounding (1e-16 s) where the rate was 0."""
    scenario, fast, _ = crossing_pair()
    observed: list[float] = []
    observe = fast.task.observe

    def record(t: float) -> None:
        observed.append(t)
        observe(t)

    fast.task.observe = record  # type: ignore[method-assign]
    try:
        result = simulate(fast, scenario.initial_state(1), 1.3)
    finally:
        fast.task.observe = observe  # type: ignore[method-assign]
    steps = np.diff(observed)
    assert (steps >= 0.0).all(), steps.min()
    assert (result.log.time_scaling >= 0.0).all()
    assert result.metrics["levels"]["scaled"] > 500
    # While the disc stands on the path the clock stands too (at the tip, 0.375 s).
    standing = np.array(observed)[700:1150]
    assert np.ptp(standing) < 1e-4


def test_a_streamed_replay_waits_before_the_disc_without_restarting() -> None:
    """The crossing's circle streamed at 100 Hz (its samples and velocities, replayed in task
    time): the replay never restarts, the task stays on the path and the margin is kept."""
    pytest.importorskip("ruckig")
    from predik.tasks.streaming import (
        MotionLimits,
        StreamingPositionTask,
        StreamingReference,
        TargetStream,
    )

    scenario = get_builtin("planar4-crossing")
    times = np.arange(0.0, 3.0, 0.01)
    samples = [circle(t) for t in times]
    reference = StreamingReference(circle(0.0)[0], MotionLimits(3.0, 20.0, 2000.0), duration=4.0)
    positions, velocities = (np.array(column) for column in zip(*samples, strict=True))
    reference.replay(TargetStream(times, positions, velocities=velocities))
    restarts = []
    restart = reference.restart

    def count() -> None:
        restarts.append(1)
        restart()

    reference.restart = count  # type: ignore[method-assign]
    streamed = replace(scenario, task=StreamingPositionTask(scenario.robot, reference))
    result = simulate(
        streamed.make_controller("predictive", 1),
        streamed.initial_state(1),
        1.3,
        collision=streamed.collision,
    )
    assert not restarts  # 2 before the clock was kept from going back (by rounding)
    levels = result.metrics["levels"]
    assert levels["soft_state"] == levels["task_relaxed"] == levels["fault"] == 0
    assert result.metrics["task_error_max"] < 1e-3  # measured 1.5e-4; 0.35 m with the restarts
    gaps = [clearance(q, t) for q, t in zip(result.log.positions, result.log.time, strict=False)]
    assert min(gaps) >= OBSTACLE_MARGIN - 1e-9


@pytest.fixture(scope="module")
def panda_blocked() -> dict[str, Any]:
    """``panda-obstacle`` at k = 1 (a pose task) with its ball replaced by one of 3 cm on the
    hand's path (centred on the TCP's reference 0.6 s into the circle) until 1 s, then moved
    0.3 m aside by 1.3 s: the hand must wait."""
    pytest.importorskip("pinocchio")
    from predik.collision import CollisionScene, Sphere, Waypoints
    from predik.collision.avoidance import CollisionAvoidance

    scenario = get_builtin("panda-obstacle")
    on_path = scenario.task.position.evaluate(np.asarray(0.6))[0]
    motion = Waypoints(
        np.array([0.0, 1.0, 1.3]), np.array([on_path, on_path, on_path + np.array([0.3, 0.0, 0.0])])
    )
    ball = Sphere(on_path, 0.03, motion=motion, name="ball")
    old = scenario.collision
    scene = CollisionScene(old.scene.bodies, [ball], self_collision=False, reach=old.scene.reach)
    avoidance = CollisionAvoidance(scene, old.margin, pairs_per_instant=old.pairs_per_instant)
    blocked = replace(scenario, collision=avoidance)
    controller = blocked.make_controller("predictive", 1)
    assert isinstance(controller, PredictiveController)
    restarted = []
    step = controller.step

    def recording(xi: np.ndarray, t: float) -> Any:
        restarted.append(controller._restarted)
        return step(xi, t)

    controller.step = recording  # type: ignore[method-assign]
    result = simulate(controller, blocked.initial_state(1), 1.6, collision=avoidance)
    return {"result": result, "restarted": restarted}


@pytest.mark.robots
def test_a_blocked_pose_task_at_k1_runs_through_its_restarts(panda_blocked: dict[str, Any]) -> None:
    """No exception, every sample run, no fault, and the stretch is entered (k = 1 with task
    scaling on a pose task); the levels tell what the cycles did."""
    result, restarted = panda_blocked["result"], panda_blocked["restarted"]
    assert len(result.log.positions) == 1601
    assert np.isfinite(result.log.positions).all()
    levels = result.metrics["levels"]
    assert levels["fault"] == levels["task_relaxed"] == 0
    assert sum(restarted) > 0  # measured 850
    assert sum(levels.values()) == 1600


@pytest.mark.robots
def test_a_blocked_pose_task_at_k1_waits_before_the_ball(panda_blocked: dict[str, Any]) -> None:
    """The hand waits before the ball until it has gone. The restart's scaled QP has no
    solution in a few cycles (standing still misses the distance row by 5.5e-8 m); there the
    soft-state rung slows down rather than relax the row (ScalingWeights.in_soft_state: with
    the nominal weights 850 soft-state cycles drove the hand through the ball, -0.078 m)."""
    metrics = panda_blocked["result"].metrics
    assert metrics["levels"]["soft_state"] < 30  # measured 15
    assert metrics["clearance_min"] >= OBSTACLE_MARGIN - 1e-6  # measured 0.02 - 1.4e-7
    assert metrics["time_scaling"]["final_delay_s"] > 0.7  # measured 0.762 s
    assert metrics["task_error_max"] < 1e-4  # measured 3.9e-6 m


def test_a_task_relaxed_stretch_neither_restarts_nor_stops_the_clock() -> None:
    """paper-planar4 at k = 1, a joint pushed 0.02 rad beyond its bound after 600 cycles: the
    cycles that lead it back are task-relaxed (the task itself gives way), where there is no
    clock to set back. They run as without the restart, command for command, and the task
    clock goes on (an earlier version froze it there, counting 0.067 s of delay)."""
    scenario = get_builtin("paper-planar4")
    runs = []
    for restarts in (True, False):
        controller = scenario.make_controller("predictive", 1)
        assert isinstance(controller, PredictiveController)
        controller._restarts = restarts
        xi = scenario.initial_state(1)
        controller.reset(xi)
        plant = IntegratorPlant(1, controller.n_joints, controller.sample_time)
        commands, levels = [], []
        for i in range(800):
            if i == 600:
                xi = xi.copy()
                xi[2] = scenario.bounds.position_max[2] + 0.02  # joint 3 beyond its upper bound
            result = controller.step(xi, i * controller.sample_time)
            commands.append(result.command)
            levels.append(result.level)
            xi = plant.advance(xi, result.command)
        runs.append((np.array(commands), levels, controller.delay))
    (commands, levels, delay), (reference, reference_levels, _) = runs
    assert levels.count(Level.TASK_RELAXED) > 30  # measured 70
    assert levels == reference_levels
    np.testing.assert_allclose(commands, reference, rtol=0.0, atol=1e-12)
    assert delay == 0.0
