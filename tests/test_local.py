"""The local QPs (3)-(4): one-step bounds, one cycle against closed forms, closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from predik.controllers.base import Level
from predik.controllers.local import LocalQPConfig, LocalQPController, one_step_bounds
from predik.exceptions import InvalidInputError
from predik.limits.bounds import JointBounds
from predik.scenarios import get_builtin
from predik.simulation import IntegratorPlant, simulate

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
    # Rate rows: previous ± T A, then the braking speed sqrt(2 A room).
    assert hi[1, 0] == pytest.approx(min(1.0 + T * 50, np.sqrt(2 * 50 * 0.001)))
    assert lo[1, 1] == pytest.approx(max(-T * 50, -np.sqrt(2 * 50 * 0.5)))


def test_unbounded_joint_gives_infinite_rows():
    b = JointBounds.symmetric([-np.inf], [np.inf], velocity=1.0, acceleration=np.inf)
    lo, hi = one_step_bounds(np.array([[0.3, 0.2]]), b, 2, T)
    assert np.isneginf(lo[0, 0])
    assert np.isposinf(hi[0, 0])
    assert hi[1, 0] == pytest.approx((1.0 - 0.2) / T)


def test_one_cycle_matches_closed_form(scenario):
    """Inactive bounds: min ‖a + βu − q̄‖² + λ‖u‖² s.t. Ju = r has a KKT closed form."""
    for order in (1, 2):
        controller = scenario.make_controller("local-qp", order)
        xi0 = scenario.initial_state(order)
        controller.reset(xi0)
        state = xi0.reshape(4, order)
        step = controller.step(xi0, 0.0)
        J, r = controller.task_row(state, 0.0)
        lam = 5e-3
        beta = T**order / (1 if order == 1 else 2)
        a = state[:, 0] + (T * state[:, 1] if order == 2 else 0.0)
        H = 2 * (beta**2 + lam) * np.eye(4)
        g = 2 * beta * (a - scenario.bounds.mid_range)
        kkt = np.block([[H, J.T], [J, np.zeros((2, 2))]])
        expected = np.linalg.solve(kkt, np.concatenate((-g, r)))[:4]
        assert step.level == Level.NOMINAL
        np.testing.assert_allclose(step.command, expected, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(J @ step.command, r, atol=1e-8)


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
    assert m["task_error_max"] < 5e-5  # measured 4.1e-5 m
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
    assert m["task_error_max"] < 2e-5  # measured 1.5e-5 m
    assert m["violation"]["velocity"] == 0.0
    assert m["violation"]["acceleration"] == 0.0
    assert m["violation"]["position"] < 2e-3  # measured 1.36e-3 rad
    assert 0 < m["levels"]["soft_state"] == m["fallback_cycles"] < 100  # measured 45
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
