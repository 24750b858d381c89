"""The local QPs (3)-(4): one-step bounds, one cycle against closed forms, closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from predik.controllers.base import Level
from predik.controllers.local import (
    LocalQPConfig,
    LocalQPController,
    attraction_gains,
    one_step_bounds,
)
from predik.exceptions import InvalidInputError
from predik.limits.bounds import JointBounds
from predik.scenarios import get_builtin
from predik.simulation import IntegratorPlant, simulate
from predik.tasks.paths import Path
from predik.tasks.reference import CartesianReference
from predik.tasks.task import PositionTask
from predik.tasks.timing import Trapezoidal

T = 1e-3


@pytest.fixture(scope="module")
def scenario():
    return get_builtin("paper-planar4")


def bounds2() -> JointBounds:
    return JointBounds.symmetric([-1.0, -1.0], [1.0, 1.0], velocity=2.0, acceleration=50.0)


def test_order_is_validated():
    with pytest.raises(InvalidInputError, match=r"order of the local QP must be 1 .* got 3"):
        LocalQPConfig(order=3)
    with pytest.raises(InvalidInputError, match="input_weight must be a finite positive"):
        LocalQPConfig(input_weight=0.0)


def test_one_step_bounds_acceleration_level_by_hand():
    # Joint 0 near its upper limit moving up; joint 1 at rest in the middle.
    b = bounds2()
    state = np.array([[0.99, 1.5], [0.0, 0.0]])
    lo, hi = one_step_bounds(state, b, 2, T)
    # Position reachable in one step: 2 (q_max - q - T q̇) / T².
    assert hi[0, 0] == pytest.approx(2 * (1.0 - 0.99 - T * 1.5) / T**2)
    assert lo[0, 1] == pytest.approx(2 * (-1.0) / T**2)
    # Braking distance: V_hi = min(2, sqrt(2 * 50 * 0.01)) = 1, so (1 - 1.5) / T.
    assert hi[1, 0] == pytest.approx((1.0 - 1.5) / T)
    assert lo[1, 0] == pytest.approx((-2.0 - 1.5) / T)
    assert hi[1, 1] == pytest.approx(2.0 / T)
    assert (lo <= hi).all()


def test_one_step_bounds_velocity_level_with_rate_limit():
    b = bounds2()
    state = np.array([[0.999], [-0.5]])
    lo, hi = one_step_bounds(state, b, 1, T, previous=np.array([1.0, 0.0]))
    assert hi[0] == pytest.approx([(1.0 - 0.999) / T, 1.5 / T])
    assert lo[0] == pytest.approx([-1.999 / T, -0.5 / T])
    # Rate rows: previous ± T A, then the braking speed sqrt(2 A room) where one step reaches
    # it. Joint 1 cannot slow from 1.0 to sqrt(2 * 50 * 0.001) = 0.32 rad/s in one sample: it
    # brakes at its bound, 1.0 - T * 50.
    assert hi[1, 0] == pytest.approx(1.0 - T * 50)
    assert lo[1, 0] == pytest.approx(1.0 - T * 50)
    assert lo[1, 1] == pytest.approx(max(-T * 50, -np.sqrt(2 * 50 * 0.5)))


def test_unbounded_joint_gives_infinite_rows():
    b = JointBounds.symmetric([-np.inf], [np.inf], velocity=1.0, acceleration=np.inf)
    lo, hi = one_step_bounds(np.array([[0.3, 0.2]]), b, 2, T)
    assert np.isneginf(lo[0, 0])
    assert np.isposinf(hi[0, 0])
    assert hi[1, 0] == pytest.approx((1.0 - 0.2) / T)


def test_one_cycle_matches_closed_form(scenario):
    """Inactive bounds: min ‖u − u_0‖² s.t. Ju = r is u_0 + J⁺(r − J u_0) (least norm)."""
    xi = {1: scenario.initial_state(1), 2: scenario.initial_state(2)}
    xi[2][1::2] = [0.3, -0.2, 0.1, 0.4]  # a moving arm, so that the damping term acts
    for order in (1, 2):
        controller = scenario.make_controller("local-qp", order)
        controller.reset(scenario.initial_state(order))
        state = xi[order].reshape(4, order)
        step = controller.step(xi[order], 0.0)
        J, r = controller.task_row(state, 0.0)
        # The attraction of the module docstring with W = I, λ = 5e-3, q̄ mid-range.
        K_p = 1.0 / np.sqrt(5e-3)
        u_0 = -K_p * (state[:, 0] - scenario.bounds.mid_range)
        if order == 2:
            u_0 -= np.sqrt(2.0 * K_p) * state[:, 1]
        expected = u_0 + np.linalg.pinv(J) @ (r - J @ u_0)
        assert step.level == Level.NOMINAL
        np.testing.assert_allclose(step.command, expected, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(J @ step.command, r, atol=1e-8)


@pytest.mark.parametrize("order", [1, 2])
def test_attraction_gains_are_the_lqr_of_the_predictive_objective(order):
    """K = [K_p, K_d] solves the Riccati equation of ∫‖W(q − q̄)‖² + λ‖q^(k)‖² dt (scipy)."""
    from scipy.linalg import solve_continuous_are

    rng = np.random.default_rng(order)
    n, lam = 3, 5e-3
    W = rng.normal(size=(n, n))
    K_p, K_d = attraction_gains(W, lam, order)
    A = np.zeros((n * order, n * order))
    A[: n * (order - 1), n:] = np.eye(n * (order - 1))  # states (q, q̇, …), u = q^(k)
    B = np.zeros((n * order, n))
    B[-n:] = np.eye(n)
    Q = np.zeros((n * order, n * order))
    Q[:n, :n] = W.T @ W
    P = solve_continuous_are(A, B, Q, lam * np.eye(n))
    K = B.T @ P / lam
    np.testing.assert_allclose(K[:, :n], K_p, rtol=1e-7, atol=1e-9)
    if order == 2:
        np.testing.assert_allclose(K[:, n:], K_d, rtol=1e-7, atol=1e-9)
    else:
        assert not K_d.any()


class _Point(Path):
    """A path that stays at one point: the task holds the end effector still."""

    def __init__(self, point: np.ndarray) -> None:
        self.point = point

    @property
    def dim(self) -> int:
        return self.point.size

    @property
    def length(self) -> float:
        return 0.0

    def evaluate(self, s):
        shape = (*np.shape(s), self.point.size)
        return np.broadcast_to(self.point, shape).copy(), np.zeros(shape), np.zeros(shape)

    def point_and_tangent(self, s):
        return self.evaluate(s)[:2]


@pytest.mark.slow
@pytest.mark.parametrize("order", [1, 2])
def test_null_space_attraction_as_fast_as_the_predictive_controllers(scenario, order):
    """The same objective at a comparable strength: from a posture away from q̄ with the end
    effector held still, ‖q − q̄‖² falls to 1/e of its excess as fast under both controllers
    (measured 48 / 51 ms at k = 1, 0.33 / 0.36 s at k = 2)."""
    from dataclasses import replace

    from scipy.optimize import least_squares

    target = np.array([1.0, 2.0])
    task = PositionTask(scenario.robot, CartesianReference(_Point(target), Trapezoidal(1.5, 0.5)))
    # A start that reaches the target with joint 2 half a radian away from the default start.
    offset = scenario.q0[1] + 0.5
    q0 = least_squares(
        lambda q: np.append(1e3 * (scenario.robot.position(q) - target), q[1] - offset),
        scenario.q0,
        xtol=1e-15,
        ftol=1e-15,
    ).x
    held = replace(scenario, task=task, q0=q0)
    decay = {}
    for kind in ("predictive", "local-qp"):
        result = simulate(held.make_controller(kind, order), held.initial_state(order), 1.5)
        excess = np.sum((result.log.positions - scenario.bounds.mid_range) ** 2, axis=1)
        excess -= excess[-1]
        decay[kind] = result.log.time[np.argmax(excess < excess[0] / np.e)]
    assert decay["local-qp"] == pytest.approx(decay["predictive"], rel=0.2)


def test_clik_gains_of_the_acceleration_level(scenario):
    """r = ẍ_d(t + T/2) − J̇q̇ + 2K ė + K² e with the default K = 100."""
    controller = scenario.make_controller("local-qp", 2)
    task = scenario.task
    q = scenario.q0 + 0.01
    qd = np.array([0.1, -0.2, 0.3, 0.0])
    J, r = controller.task_row(np.stack((q, qd), axis=1), 0.7)
    e = task.error(q, 0.7)
    edot = task.desired_velocity(0.7) - J @ qd
    expected = (
        task.desired_acceleration(0.7005) - task.bias_acceleration(q, qd) + 200 * edot + 1e4 * e
    )
    np.testing.assert_allclose(r, expected, rtol=1e-12)


def test_infeasible_cycle_falls_back_instead_of_crashing(scenario):
    """A task row no command within the bounds meets: soft rows or task penalty, reported."""
    q0 = scenario.q0
    lo, hi = scenario.bounds.of(0)
    pinned = JointBounds(
        np.where(np.arange(4) == 0, q0[0] - 1e-12, lo),
        np.where(np.arange(4) == 0, q0[0] + 1e-12, hi),
        *scenario.bounds.of(1),
        *scenario.bounds.of(2),
        *scenario.bounds.of(3),
    )
    controller = LocalQPController(scenario.task, pinned, LocalQPConfig(order=1))
    controller.reset(q0)
    # At t = 1 s from q0 the CLIK term K e asks for more than 100 m/s, out of reach with
    # |q̇| <= 4 rad/s and joint 1 pinned: the hard QP is infeasible.
    step = controller.step(q0, 1.0)
    assert step.level in (Level.SOFT_STATE, Level.TASK_RELAXED)
    assert step.solves >= 2
    assert np.isfinite(step.command).all()
    assert (np.abs(step.command) <= 4.0).all()


def test_nan_state_gives_braking_fault(scenario):
    controller = scenario.make_controller("local-qp", 2)
    xi0 = scenario.initial_state(2)
    controller.reset(xi0)
    step = controller.step(np.full(8, np.nan), 0.0)
    assert step.level == Level.FAULT
    np.testing.assert_array_equal(step.command, np.zeros(4))


def test_step_before_reset_is_an_error(scenario):
    controller = scenario.make_controller("local-qp", 1)
    with pytest.raises(InvalidInputError, match=r"call reset\(xi0\) before step"):
        controller.step(scenario.initial_state(1), 0.0)


@pytest.mark.slow
def test_velocity_level_closed_loop(scenario):
    """k = 1: tracks the circle to 5e-5 m, position and velocity bounds hold at every sample."""
    controller = scenario.make_controller("local-qp", 1)
    result = simulate(controller, scenario.initial_state(1))
    m = result.metrics
    assert m["task_error_max"] < 5e-5  # measured 4.4e-5 m
    assert m["violation"]["position"] <= 1e-12
    assert m["violation"]["velocity"] == 0.0
    assert m["fallback_cycles"] == 0
    # Independent check of the plant: replaying the commands reproduces the logged states.
    plant = IntegratorPlant(1, 4, T)
    state = scenario.initial_state(1)
    for u in result.log.command[:200]:
        state = plant.advance(state, u)
    np.testing.assert_allclose(state, result.log.state[200].ravel(), atol=1e-12)


@pytest.mark.slow
def test_acceleration_level_closed_loop(scenario):
    """k = 2: tracks to 2e-5 m; velocity and acceleration bounds hold at every sample; the
    position bound is exceeded by at most 2 mrad, only in the reported fallback cycles."""
    controller = scenario.make_controller("local-qp", 2)
    result = simulate(controller, scenario.initial_state(2))
    m, log = result.metrics, result.log
    assert m["task_error_max"] < 2e-5  # measured 1.4e-5 m
    assert m["violation"]["velocity"] == 0.0
    assert m["violation"]["acceleration"] == 0.0
    assert m["violation"]["position"] < 2e-3  # measured 1.03e-3 rad
    assert 0 < m["levels"]["soft_state"] == m["fallback_cycles"] < 100  # measured 40
    q = log.positions
    lo, hi = scenario.bounds.of(0)
    outside = ((q < lo - 1e-9) | (q > hi + 1e-9)).any(axis=1)
    fallback = np.concatenate(([False], log.level > Level.NOMINAL))
    # Every sample outside the position bounds follows a fallback within the last 50 cycles.
    recent = np.convolve(fallback, np.ones(50), mode="full")[: q.shape[0]] > 0
    assert not (outside & ~recent).any()


def test_scenario_options_reach_the_controller(scenario):
    from dataclasses import replace

    from predik.exceptions import ScenarioError

    custom = replace(scenario, options={"local-qp": {"rate_limit": True, "clik_gain": 50.0}})
    controller = custom.make_controller("local-qp", 1)
    assert controller.config.rate_limit
    assert controller.config.clik_gain == 50.0
    assert controller.qp_size() == {"variables": 4, "equalities": 2, "inequalities": 8}
    bad = replace(scenario, options={"local-qp": {"bogus": 1}})
    with pytest.raises(ScenarioError, match="unknown option 'bogus' for controller 'local-qp'"):
        bad.make_controller("local-qp", 1)


# The in-place cycle (LocalQPWorkspace) against the plain build() ---------------------------

QP_ARRAYS = ("H", "g", "A", "lower", "upper", "lb", "ub")


def assert_same_qp(got, expected) -> None:
    # To the rounding of the two evaluation orders (a few ulps): 1e-11 relative, and 1e-15
    # absolute for entries that are a difference of nearly equal terms (a task row's r near 0).
    for name in QP_ARRAYS:
        np.testing.assert_allclose(
            getattr(got, name), getattr(expected, name), rtol=1e-11, atol=1e-15
        )
    assert got.n_eq == expected.n_eq
    np.testing.assert_array_equal(got.soft, expected.soft)


def fast_and_plain(task, bounds, **options) -> tuple[LocalQPController, LocalQPController]:
    """The same local QP written in place (the default) and built by build() every cycle."""
    fast, plain = (
        LocalQPController(task, bounds, LocalQPConfig(**options, workspace=workspace))
        for workspace in (True, False)
    )
    assert fast.workspace is not None
    assert plain.workspace is None
    return fast, plain


@pytest.mark.slow
@pytest.mark.parametrize(("order", "rate_limit"), [(1, False), (2, False), (1, True)])
def test_the_workspace_runs_the_closed_loop_of_build(scenario, order, rate_limit):
    """Whole runs of paper-planar4: the levels of build() every cycle and its commands to 1e-7,
    through the soft fallback cycles of k = 2 and the FAULT cycles of the rate limit. The two
    evaluate the task row in different orders: one rounding apart (the QPs agree to 1e-12 every
    cycle, test below), which a closed loop of 3000 cycles amplifies to 1.3e-8 (measured) at
    k = 2; k = 1 stays within 1e-12."""
    fast, plain = fast_and_plain(scenario.task, scenario.bounds, order=order, rate_limit=rate_limit)
    runs = [simulate(controller, scenario.initial_state(order)) for controller in (fast, plain)]
    np.testing.assert_array_equal(runs[0].log.level, runs[1].log.level)
    tolerance = 1e-12 if order == 1 else 1e-7
    np.testing.assert_allclose(runs[0].log.command, runs[1].log.command, rtol=0, atol=tolerance)
    assert fast.problem is fast.workspace.problem  # the last cycle was written in place
    assert fast.workspace.problem is not plain.problem


@pytest.mark.parametrize(("order", "rate_limit"), [(1, True), (2, False)])
def test_the_workspace_writes_the_qp_of_build_every_cycle(scenario, order, rate_limit):
    """Cycle by cycle the QP written in place is build()'s; a time off the sample grid
    (every 7th cycle here) is built by build() instead, and the next cycle is written again."""
    controller = LocalQPController(
        scenario.task, scenario.bounds, LocalQPConfig(order=order, rate_limit=rate_limit)
    )
    xi = scenario.initial_state(order)
    controller.reset(xi)
    plant = IntegratorPlant(order, 4, T)
    for i in range(300):
        on_grid = i % 7 != 0
        t = i * T if on_grid else (i + 0.25) * T
        expected = controller.build(xi.reshape(4, order), t)  # before step() moves u_prev
        result = controller.step(xi, t)
        assert result.level == Level.NOMINAL
        assert (controller.problem is controller.workspace.problem) == on_grid
        assert_same_qp(controller.problem, expected)
        xi = plant.advance(xi, result.command)


def test_the_workspace_follows_a_replaced_reference(scenario):
    """task.reference = other: the workspace's tables are made again (the old ones would
    serve the old path)."""
    import copy

    from predik.tasks.paths import Circle

    task = copy.copy(scenario.task)
    controller = LocalQPController(task, scenario.bounds, LocalQPConfig(order=2))
    xi = scenario.initial_state(2)
    controller.reset(xi)
    controller.step(xi, 0.0)
    task.reference = CartesianReference(Circle([0.0, 2.0], 1.0, turns=-1.0), Trapezoidal(2.0, 0.4))
    expected = controller.build(xi.reshape(4, 2), 0.5)
    controller.step(xi, 0.5)
    assert controller.problem is controller.workspace.problem
    assert_same_qp(controller.problem, expected)


@pytest.mark.parametrize(("order", "rate_limit"), [(1, True), (2, False)])
def test_the_workspace_with_unbounded_joints(scenario, order, rate_limit):
    """Joint 1 without position bounds, joint 2 without acceleration bounds: the 0·∞ braking
    terms read as no limit (without a warning, which is an error here), as in build()."""
    joints = np.arange(4)
    (q_lo, q_hi), (a_lo, a_hi) = scenario.bounds.of(0), scenario.bounds.of(2)
    bounds = JointBounds(
        np.where(joints == 0, -np.inf, q_lo),
        np.where(joints == 0, np.inf, q_hi),
        *scenario.bounds.of(1),
        np.where(joints == 1, -np.inf, a_lo),
        np.where(joints == 1, np.inf, a_hi),
        *scenario.bounds.of(3),
    )
    fast, plain = fast_and_plain(scenario.task, bounds, order=order, rate_limit=rate_limit)
    xi = scenario.initial_state(order)
    for controller in (fast, plain):
        controller.reset(xi)
    plant = IntegratorPlant(order, 4, T)
    for i in range(200):
        expected = plain.build(xi.reshape(4, order), i * T)
        results = [controller.step(xi, i * T) for controller in (fast, plain)]
        assert fast.problem is fast.workspace.problem
        assert_same_qp(fast.problem, expected)
        np.testing.assert_allclose(results[0].command, results[1].command, rtol=0, atol=1e-12)
        xi = plant.advance(xi, results[1].command)
    # Joint 2 on its upper limit, moving: ∞ · 0 in its braking term toward that limit.
    state = xi.reshape(4, order).copy()
    state[1, 0] = q_hi[1]
    previous = np.zeros(4) if rate_limit else None
    plain._previous = np.zeros(4)
    assert fast.workspace.write(state, 0.2, previous)
    assert_same_qp(fast.workspace.problem, plain.build(state, 0.2))


def test_a_task_that_overrides_its_error_is_built_not_written(scenario):
    """The fused per-cycle methods do not call error(): a subclass that overrides it alone
    is evaluated through it, by build()."""

    class Offset(PositionTask):
        def error(self, q, t):
            return super().error(q, t) + 1e-4

    task = Offset(scenario.robot, scenario.task.reference)
    fast, plain = fast_and_plain(task, scenario.bounds, order=2)
    xi = scenario.initial_state(2)
    for controller in (fast, plain):
        controller.reset(xi)
    results = [controller.step(xi, 0.0) for controller in (fast, plain)]
    assert fast.problem is not fast.workspace.problem
    np.testing.assert_array_equal(results[0].command, results[1].command)


def test_a_braking_speed_out_of_one_step_reach_brakes_at_the_bound():
    """k = 1 with the rate limit: at a limit V_lo = 0 while q̇_prev < −T q̈_max cannot be met in
    one sample; the row asks for the reachable speed closest to it (it was unordered, and the
    cycle a FAULT)."""
    b = bounds2()
    state = np.array([[-0.9999], [0.0]])  # joint 1 next to its lower limit
    previous = np.array([-1.5, 0.0])  # moving down faster than one step of 50 rad/s² undoes
    lo, hi = one_step_bounds(state, b, 1, T, previous=previous)
    reach = -1.5 + T * 50.0
    assert lo[1, 0] == pytest.approx(reach)
    assert hi[1, 0] == pytest.approx(reach)
    assert (lo <= hi).all()


@pytest.mark.slow
def test_rate_limited_velocity_level_has_no_fault_cycles(scenario):
    """The paper's circle at k = 1 with the rate limit: 80 FAULT cycles near t = 2 s before."""
    from dataclasses import replace

    limited = replace(scenario, options={"local-qp": {"rate_limit": True}})
    m = simulate(limited.make_controller("local-qp", 1), limited.initial_state(1)).metrics
    assert m["levels"]["fault"] == 0
    assert m["task_error_max"] < 5e-5  # measured 4.4e-5 m
