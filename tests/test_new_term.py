"""A constraint term written outside predik plugs into the cycle unchanged (docs/architecture.md).

The term keeps the elbow of the paper's arm (the end of link 2) above a height h at every
control instant, linearised at the predicted configurations as the task is in (33):

    y(q̂_i) + ∇y(q̂_i)ᵀ (q(b_i) − q̂_i) ≥ h,   q(b_i) = (L_0c ξ0 + F_0c u)_i.

What a new term needs, and what is tested here:
1. its rows against an independent reference (the elbow height by hand, its gradient by
   finite differences);
2. the workspace equal to the pure builder with the term, over a closed loop;
3. the property it promises, in closed loop (the elbow above h at every sample).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from predik.controllers.predictive import PredictiveController
from predik.cycle import Cycle, CycleRows, Level, RowBlock
from predik.model import PredictionModel
from predik.scenarios.builtin import get_builtin
from predik.simulation import simulate
from test_workspace import closed_loop

pytestmark = pytest.mark.slow


def elbow_height(q: np.ndarray) -> np.ndarray:
    """y of the end of link 2 (unit links): sin q1 + sin(q1 + q2), per configuration."""
    return np.sin(q[..., 0]) + np.sin(q[..., 0] + q[..., 1])


class ElbowAbove(CycleRows):
    """y_elbow(q(b_i)) >= height at every control instant, linearised at q̂_i."""

    def __init__(self, height: float) -> None:
        self.height = height

    def count(self, model: PredictionModel) -> int:
        return model.grid.n_control

    def rows(self, cycle: Cycle, model: PredictionModel) -> RowBlock:
        c, n = model.grid.n_control, model.n_joints
        q_hat = cycle.linearization  # (c, n)
        a, b = q_hat[:, 0], q_hat[:, 0] + q_hat[:, 1]
        gradient = np.zeros((c, n))
        gradient[:, 0] = np.cos(a) + np.cos(b)
        gradient[:, 1] = np.cos(b)
        L0c, F0c = model.at(model.grid.control_ends, 0)
        free = L0c @ cycle.state.T  # (c, n): q(b_i) without input
        # Row i: ∇y_iᵀ (F_0c u)_i >= h − y(q̂_i) + ∇y_iᵀ q̂_i − ∇y_iᵀ free_i.
        A = (F0c[:, :, None] * gradient[:, None, :]).reshape(c, c * n)
        lower = self.height - elbow_height(q_hat) + np.einsum("in,in->i", gradient, q_hat - free)
        return RowBlock(A, lower, np.full(c, np.inf), np.zeros(c, bool))


def test_the_rows_match_the_definition() -> None:
    """For any u, A u − lower + h equals the linearised height: checked against finite
    differences of the height around q̂."""
    scenario = get_builtin("paper-planar4")
    model = PredictionModel(2, 4, scenario.predictive.grid)
    rng = np.random.default_rng(5)
    c = model.grid.n_control
    state = np.column_stack((scenario.q0, rng.normal(0.0, 0.2, 4)))
    q_hat = scenario.q0 + rng.normal(0.0, 0.05, (c, 4))
    cycle = Cycle(state, np.zeros(4), q_hat, 0.0)
    block = ElbowAbove(1.5).rows(cycle, model)
    u = rng.normal(0.0, 1.0, (c, 4))
    L0c, F0c = model.at(model.grid.control_ends, 0)
    q_b = L0c @ state.T + F0c @ u  # q(b_i)
    step = 1e-6
    for i in range(c):
        gradient = np.array(
            [
                (elbow_height(q_hat[i] + step * e) - elbow_height(q_hat[i] - step * e)) / (2 * step)
                for e in np.eye(4)
            ]
        )
        linearised = elbow_height(q_hat[i]) + gradient @ (q_b[i] - q_hat[i])
        got = block.A[i] @ u.ravel() - block.lower[i] + 1.5
        assert got == pytest.approx(linearised, abs=1e-8)


def _height_limit() -> float:
    """20 cm above the lowest elbow of the unconstrained run: a limit that binds."""
    scenario = get_builtin("paper-planar4")
    free = simulate(scenario.make_controller("predictive", 2), scenario.initial_state(2), 3.0)
    return float(elbow_height(free.log.positions).min()) + 0.2


def test_the_workspace_takes_the_new_term_unchanged() -> None:
    scenario = get_builtin("paper-planar4")
    config = replace(scenario.predictive, constraints=(ElbowAbove(_height_limit()),))
    closed_loop(scenario.task, scenario.bounds, config, scenario.initial_state(2), 3000)


def test_the_elbow_stays_above_the_limit_in_closed_loop() -> None:
    scenario = get_builtin("paper-planar4")
    height = _height_limit()
    config = replace(scenario.predictive, constraints=(ElbowAbove(height),))
    controller = PredictiveController(scenario.task, scenario.bounds, config)
    result = simulate(controller, scenario.initial_state(2), 3.0)
    log = result.log
    assert (log.level != Level.FAULT).all()
    lowest = elbow_height(log.positions).min()
    # Linearised at q̂, so exact to second order in q(b_i) − q̂_i: 1 µm is allowed.
    assert lowest >= height - 1e-6
    assert lowest <= height + 0.01  # the limit binds (the free run goes 0.2 m lower)
    # The path is kept: the task slows down where the elbow must wait (task scaling).
    assert result.metrics["task_error_max"] <= 1e-4
