"""The pseudo-inverse baseline: the Liégeois law against an independent SVD form, saturation."""

from __future__ import annotations

import numpy as np
import pytest

from predik.controllers.base import Level
from predik.controllers.pinv import PseudoInverseConfig, PseudoInverseController
from predik.exceptions import InvalidInputError
from predik.scenarios import get_builtin
from predik.simulation import simulate

T = 1e-3


@pytest.fixture(scope="module")
def scenario():
    return get_builtin("paper-planar4")


def projector_by_svd(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J⁺ and the null-space projector from the SVD, written out independently."""
    U, s, Vt = np.linalg.svd(J)
    J_pinv = Vt[: s.size].T @ np.diag(1 / s) @ U.T
    null = Vt[s.size :].T
    return J_pinv, null @ null.T


def test_liegeois_law_matches_svd_form(scenario):
    controller = scenario.make_controller("pinv", 1)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = scenario.q0 + rng.uniform(-0.2, 0.2, 4)
        t = float(rng.uniform(0, 3))
        J = scenario.task.jacobian(q)
        J_pinv, N = projector_by_svd(J)
        half = np.array([np.pi / 2] * 4)
        centering = -10.0 * (q - scenario.bounds.mid_range) / half**2
        r = scenario.task.desired_velocity(t + T / 2) + 100.0 * scenario.task.error(q, t)
        np.testing.assert_allclose(
            controller.unsaturated(q, t), J_pinv @ r + N @ centering, rtol=1e-9, atol=1e-12
        )
        # The centering acts in the null space only.
        np.testing.assert_allclose(J @ controller.unsaturated(q, t), r, atol=1e-9)


def test_saturation_at_one_step_position_bound(scenario):
    controller = PseudoInverseController(
        scenario.task, scenario.bounds, PseudoInverseConfig(clik_gain=0.0)
    )
    q0 = scenario.q0
    controller.reset(q0)
    # Put joint 2 at 1e-4 rad under its upper limit: the command may not exceed 0.1 rad/s.
    q = q0.copy()
    q[1] = np.pi / 2 - 1e-4
    raw = controller.unsaturated(q, 1.5)
    step = controller.step(q, 1.5)
    v_lo = np.maximum(-4.0, (scenario.bounds.position_min - q) / T)
    v_hi = np.minimum(4.0, (scenario.bounds.position_max - q) / T)
    np.testing.assert_allclose(step.command, np.clip(raw, v_lo, v_hi))
    assert step.level == (Level.TASK_RELAXED if (step.command != raw).any() else Level.NOMINAL)


def test_order_must_be_one(scenario):
    with pytest.raises(InvalidInputError, match="pinv is a velocity-level method: order must be 1"):
        scenario.make_controller("pinv", 2)


def test_nan_state_is_a_fault(scenario):
    controller = scenario.make_controller("pinv", 1)
    controller.reset(scenario.q0)
    step = controller.step(np.full(4, np.nan), 0.0)
    assert step.level == Level.FAULT
    np.testing.assert_array_equal(step.command, np.zeros(4))


@pytest.mark.slow
def test_closed_loop_bounds_hold_and_saturation_deforms_the_task(scenario):
    """Position and velocity bounds hold by saturation; the task is lost while saturated."""
    result = simulate(scenario.make_controller("pinv", 1), scenario.initial_state(1))
    m, log = result.metrics, result.log
    assert m["violation"]["position"] <= 1e-12
    assert m["violation"]["velocity"] == 0.0
    saturated = log.level == Level.TASK_RELAXED
    assert 100 < saturated.sum() < 1000  # measured 391 cycles
    error, _ = scenario.task.error_norms(log.positions, log.time)
    # Before the first saturation it tracks like the local QP (< 5e-5 m) ...
    first = int(np.argmax(saturated))
    assert error[: first + 1].max() < 5e-5
    # ... and saturation deforms the path by centimetres (measured 4.7 cm).
    assert 0.01 < m["task_error_max"] < 0.1
