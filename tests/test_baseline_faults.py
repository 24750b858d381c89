"""Faults in the baselines: the loop goes on, braking stays within the bounds, NaN kinematics
are flagged (not raised), and a run of faulty cycles brakes from the predicted state."""

from __future__ import annotations

import numpy as np
import pytest

import paper_setup
from predik import Controller, Level, PositionTask
from predik.scenarios import get_builtin
from predik.simulation import IntegratorPlant

SCENARIO = get_builtin("paper-planar4")


def run_with_faults(controller: Controller, cycles: int, faulty: range) -> tuple[np.ndarray, list]:
    """Closed loop on the exact plant; the measured state is NaN during ``faulty``."""
    k, n, T = controller.order, controller.n_joints, controller.sample_time
    plant = IntegratorPlant(k, n, T)
    state = SCENARIO.initial_state(k)
    controller.reset(state)
    states, levels = [state.reshape(n, k)], []
    for i in range(cycles):
        measured = np.full_like(state, np.nan) if i in faulty else state
        result = controller.step(measured, i * T)
        levels.append(result.level)
        state = plant.advance(state, result.command)
        states.append(state.reshape(n, k))
    return np.array(states), levels


@pytest.mark.parametrize(("kind", "order"), [("local-qp", 1), ("local-qp", 2), ("pinv", 1)])
def test_a_run_of_nan_measurements_brakes_to_rest_inside_the_bounds(kind: str, order: int) -> None:
    controller = SCENARIO.make_controller(kind, order)
    states, levels = run_with_faults(controller, 800, range(600, 800))
    assert all(level == Level.FAULT for level in levels[600:])
    bounds = SCENARIO.bounds
    for d in range(order):
        lo, hi = bounds.of(d)
        assert (states[:, :, d] >= lo - 1e-6).all()
        assert (states[:, :, d] <= hi + 1e-6).all()
    if order == 2:  # at rest at the end: the braking started from the predicted velocity
        np.testing.assert_allclose(states[-1, :, 1], 0.0, atol=1e-12)


class NanJacobian(PositionTask):
    """The paper's circle task whose Jacobian is NaN after 0.1 s."""

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        J = super().jacobian(q)
        return np.full_like(J, np.nan) if self.clock > 0.1 else J

    clock = 0.0

    def error(self, q: np.ndarray, t: object) -> np.ndarray:
        self.clock = float(np.max(t))  # type: ignore[arg-type]
        return super().error(q, t)  # type: ignore[arg-type]


@pytest.mark.parametrize(("kind", "order"), [("local-qp", 1), ("local-qp", 2), ("pinv", 1)])
def test_nan_kinematics_is_a_flagged_fault_not_an_exception(kind: str, order: int) -> None:
    task = paper_setup.circle_task(acceleration_time=0.5, task_type=NanJacobian)
    scenario = SCENARIO.__class__(**{**SCENARIO.__dict__, "task": task})
    controller = scenario.make_controller(kind, order)
    controller.reset(scenario.initial_state(order))
    plant = IntegratorPlant(order, 4, 1e-3)
    state = scenario.initial_state(order)
    levels = []
    for i in range(200):
        result = controller.step(state, i * 1e-3)
        levels.append(result.level)
        lo, hi = scenario.bounds.of(order)
        assert (result.command >= lo).all()
        assert (result.command <= hi).all()
        state = plant.advance(state, result.command)
    assert Level.FAULT not in levels[:100]
    assert all(level == Level.FAULT for level in levels[102:])
