"""Bad input gets an exception whose exact message names the parameter and the value."""

from __future__ import annotations

import re

import numpy as np
import pytest

from predik import (
    InvalidInputError,
    JointBounds,
    PredictionModel,
    PredictiveConfig,
    PredikError,
    TimeGrid,
)
from predik.scenarios import get_builtin
from predik.simulation import IntegratorPlant


def exact(message: str) -> str:
    return "^" + re.escape(message) + "$"


def test_invalid_input_is_a_predik_value_error() -> None:
    assert issubclass(InvalidInputError, PredikError)
    assert issubclass(InvalidInputError, ValueError)


# Shape mismatches -------------------------------------------------------------------------


def test_bounds_shape_mismatch() -> None:
    with pytest.raises(
        InvalidInputError, match=exact("bounds.velocity_max must have shape (4,), got (3,)")
    ):
        JointBounds(
            np.zeros(4), np.ones(4), -np.ones(4), np.ones(3), -np.ones(4), np.ones(4),
            -np.ones(4), np.ones(4),
        )  # fmt: skip


def test_symmetric_bounds_shape_mismatch() -> None:
    with pytest.raises(InvalidInputError, match=exact("velocity must have shape (4,), got (2,)")):
        JointBounds.symmetric(np.zeros(4), np.ones(4), velocity=[1.0, 2.0])


def test_model_state_and_input_shapes() -> None:
    model = PredictionModel(2, 3, TimeGrid.table1())
    with pytest.raises(InvalidInputError, match=exact("xi0 must have shape (6,), got (5,)")):
        model.predict(np.zeros(5), np.zeros(30), 0)
    with pytest.raises(InvalidInputError, match=exact("u must have shape (30,), got (3, 10)")):
        model.predict(np.zeros(6), np.zeros((3, 10)), 0)
    with pytest.raises(
        InvalidInputError, match=exact("derivative must be in 0..2 for order 2, got 3")
    ):
        model.L(3)


def test_plant_command_shape() -> None:
    plant = IntegratorPlant(2, 4, 1e-3)
    with pytest.raises(InvalidInputError, match=exact("command must have shape (4,), got (3,)")):
        plant.advance(np.zeros(8), np.zeros(3))


def test_bad_order_and_joint_count() -> None:
    with pytest.raises(InvalidInputError, match=exact("order must be 1, 2 or 3, got 4")):
        PredictionModel(4, 2, TimeGrid.table1())
    with pytest.raises(InvalidInputError, match=exact("n_joints must be >= 1, got 0")):
        PredictionModel(1, 0, TimeGrid.table1())
    with pytest.raises(InvalidInputError, match=exact("order must be 1, 2 or 3, got 0")):
        PredictiveConfig(order=0)


# NaN ---------------------------------------------------------------------------------------


def test_nan_in_state() -> None:
    model = PredictionModel(2, 2, TimeGrid.table1())
    with pytest.raises(InvalidInputError, match=exact("xi0 contains NaN at index (2,)")):
        model.predict([0.0, 0.0, np.nan, 0.0], np.zeros(20), 1)


def test_nan_in_bounds() -> None:
    with pytest.raises(InvalidInputError, match=exact("position_max contains NaN at index (1,)")):
        JointBounds.symmetric([0.0, 0.0], [1.0, np.nan], velocity=1.0)
    with pytest.raises(
        InvalidInputError, match=exact("bounds.jerk_min contains NaN at index (0,)")
    ):
        JointBounds([0.0], [1.0], [-1.0], [1.0], [-1.0], [1.0], [np.nan], [1.0])


def test_nan_initial_state() -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive")
    xi0 = scenario.initial_state()
    xi0[3] = np.nan
    with pytest.raises(InvalidInputError, match=exact("initial state contains NaN at index (3,)")):
        controller.reset(xi0)


def test_inf_not_allowed_where_finite_is_needed() -> None:
    with pytest.raises(
        InvalidInputError, match=exact("prediction_times must be finite, got inf at index (1,)")
    ):
        TimeGrid(1e-3, [1e-3], [1e-3, np.inf])


# min > max -----------------------------------------------------------------------------------


def test_position_min_above_max() -> None:
    with pytest.raises(
        InvalidInputError,
        match=exact("joint 2: position_min = 2.0 exceeds position_max = 1.0"),
    ):
        JointBounds.symmetric([0.0, 2.0], [1.0, 1.0], velocity=1.0)


def test_velocity_min_above_max() -> None:
    with pytest.raises(
        InvalidInputError,
        match=exact("joint 1: velocity_min = 1.0 exceeds velocity_max = -1.0"),
    ):
        JointBounds.symmetric([0.0], [1.0], velocity=-1.0)


def test_derivative_bounds_must_contain_zero() -> None:
    with pytest.raises(
        InvalidInputError,
        match=exact(
            "bounds on acceleration must contain 0 (to allow rest), got joint 2: [1.0, 2.0]"
        ),
    ):
        JointBounds(
            [0.0, 0.0], [1.0, 1.0], [-1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [1.0, 2.0],
            [-1.0, -1.0], [1.0, 1.0],
        )  # fmt: skip


# Initial state outside bounds -------------------------------------------------------------


def test_initial_position_outside_bounds() -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive", order=1)
    q = scenario.q0.copy()
    q[0] = -0.5
    with pytest.raises(
        InvalidInputError,
        match=exact(
            "initial position of joint 1 is -0.5 rad, outside its bounds [0.0, 3.141592653589793]"
        ),
    ):
        controller.reset(q)


def test_initial_velocity_outside_bounds() -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive", order=2)
    xi0 = scenario.initial_state(2)
    xi0[3] = 4.5  # joint 2's velocity
    with pytest.raises(
        InvalidInputError,
        match=exact("initial velocity of joint 2 is 4.5 rad/s, outside its bounds [-4.0, 4.0]"),
    ):
        controller.reset(xi0)


def test_check_state_directly() -> None:
    bounds = JointBounds.symmetric([0.0, 0.0], [1.0, 1.0], velocity=1.0, acceleration=2.0)
    bounds.check_state([0.5, 0.0, 1.0, 1.0], order=2)  # on the velocity bound: accepted
    with pytest.raises(
        InvalidInputError,
        match=exact("initial position of joint 2 is 1.5 rad, outside its bounds [0.0, 1.0]"),
    ):
        bounds.check_state([0.5, 0.0, 1.5, 0.0], order=2)
    with pytest.raises(
        InvalidInputError, match=exact("initial state must have shape (4,), got (3,)")
    ):
        bounds.check_state([0.5, 0.0, 1.0], order=2)


# Non-increasing time grid -------------------------------------------------------------------


def test_non_increasing_grid() -> None:
    with pytest.raises(
        InvalidInputError,
        match=exact(
            "prediction_times must be strictly increasing, got prediction_times[2] = 0.002 "
            ">= prediction_times[3] = 0.0015"
        ),
    ):
        TimeGrid(1e-3, [1e-3], [1e-3, 1.5e-3, 2e-3, 1.5e-3])


def test_non_increasing_step_starts() -> None:
    with pytest.raises(
        InvalidInputError,
        match=exact("step_starts must be strictly increasing, got step_starts[1] = 0.001 "
                    ">= step_starts[2] = 0.001"),
    ):  # fmt: skip
        TimeGrid.from_step_starts([0.0, 1e-3, 1e-3], [1e-3], 1e-3)


def test_negative_prediction_instant_for_at() -> None:
    model = PredictionModel(1, 1, TimeGrid.table1())
    with pytest.raises(InvalidInputError, match=exact("times must be non-negative, got -0.1")):
        model.at([-0.1, 0.2], 0)


def test_control_steps_beyond_the_prediction_horizon_are_refused() -> None:
    from predik import TimeGrid

    with pytest.raises(InvalidInputError, match=r"control_ends\[-1\] = 0\.5 s lies beyond"):
        TimeGrid(1e-3, [1e-3, 0.5], [1e-3, 0.2])


def test_a_cost_that_leaves_inputs_free_is_refused() -> None:
    from predik import InputEffort, PredictiveConfig, PredictiveController, get_builtin

    scenario = get_builtin("paper-planar4")
    with pytest.raises(InvalidInputError, match="positive definite Hessian"):
        PredictiveController(
            scenario.task, scenario.bounds, PredictiveConfig(cost=InputEffort(0.0))
        )


# The cycle's time ------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["predictive", "local-qp", "pinv"])
@pytest.mark.parametrize("bad", ["0.1", None, True, [0.1], np.nan, np.inf])
def test_a_time_that_is_not_a_finite_number_is_refused(kind: str, bad: object) -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller(kind, 1)
    xi0 = scenario.initial_state(1)
    controller.reset(xi0)
    with pytest.raises(InvalidInputError, match=r"t must be (a number of seconds|finite), got"):
        controller.step(xi0, bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"t0 must be (a number of seconds|finite), got"):
        controller.reset(xi0, bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", ["predictive", "local-qp", "pinv"])
def test_time_must_not_go_backwards_without_reset(kind: str) -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller(kind, 1)
    xi0 = scenario.initial_state(1)
    controller.reset(xi0)
    controller.step(xi0, 0.002)
    controller.step(xi0, 0.002)  # the same instant again: a repeated cycle, accepted
    with pytest.raises(InvalidInputError, match=r"t = 0.001 s is before the last cycle's"):
        controller.step(xi0, 0.001)
    controller.reset(xi0)  # a new run starts over
    controller.step(xi0, 0.0)


def test_build_refuses_a_time_that_is_not_a_number() -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive", 2)
    xi0 = scenario.initial_state(2)
    with pytest.raises(InvalidInputError, match=r"call reset\(xi0\) before build\(\)"):
        controller.build(xi0, 0.0)
    controller.reset(xi0)
    with pytest.raises(InvalidInputError, match=r"t must be a number of seconds, got '0\.1'"):
        controller.build(xi0, "0.1")  # type: ignore[arg-type]
