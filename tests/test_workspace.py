"""The cycle workspace against the pure builder, over whole closed-loop runs.

Two controllers run the same loop: one in place (:class:`CycleWorkspace`, the default), one on
the plain builder with a stateless solve (``workspace=False``). At every cycle, before stepping,
the in-place controller's ``build()`` (the pure, allocating builder, fed with its current
prediction) gives the QP that its ``step()`` must then solve: the workspace's QP must equal it
to 1e-9, the plain controller's QP too, and both controllers must send the same commands at
the same levels. The arm follows the in-place controller's commands.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import paper_setup
from predik.controllers.predictive import PredictiveConfig, PredictiveController
from predik.cycle import Level
from predik.qp import QuadraticProgram
from predik.scenarios.builtin import get_builtin
from predik.simulation.plant import IntegratorPlant
from predik.tasks.task import Task

pytestmark = pytest.mark.slow


def assert_same_qp(got: QuadraticProgram | None, expected: QuadraticProgram) -> None:
    assert got is not None
    assert got.n_eq == expected.n_eq
    np.testing.assert_array_equal(got.soft, expected.soft)
    for name in ("H", "g", "A", "lower", "upper", "lb", "ub"):
        a, b = getattr(got, name), getattr(expected, name)
        scale = max(1.0, float(np.abs(b[np.isfinite(b)]).max(initial=0.0)))
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-9 * scale, err_msg=name)


def closed_loop(
    task: Task,
    bounds: object,
    config: PredictiveConfig,
    xi: np.ndarray,
    cycles: int,
    compare_qp: bool = True,
) -> dict[Level, int]:
    """Run both controllers; assert the module docstring at every cycle; count the levels."""
    fast = PredictiveController(task, bounds, config)  # type: ignore[arg-type]
    plain = PredictiveController(task, bounds, replace(config, workspace=False))  # type: ignore[arg-type]
    n, k, T = fast.n_joints, config.order, config.grid.sample_time
    plant = IntegratorPlant(k, n, T)
    fast.reset(xi)
    plain.reset(xi)
    levels: dict[Level, int] = {}
    worst, scale = 0.0, 1.0
    for i in range(cycles):
        t = i * T
        built = fast.build(xi, t)
        got, reference = fast.step(xi, t), plain.step(xi, t)
        if compare_qp and got.level != Level.FAULT:
            assert_same_qp(fast.problem, built)
            assert_same_qp(plain.problem, built)
        assert got.level == reference.level, i
        worst = max(worst, float(np.abs(got.command - reference.command).max()))
        scale = max(scale, float(np.abs(reference.command).max()))
        levels[got.level] = levels.get(got.level, 0) + 1
        xi = plant.advance(xi, got.command)
    assert worst <= 1e-9 * scale, (worst, scale)
    return levels


@pytest.mark.parametrize(("order", "cycles"), [(1, 3000), (2, 3000), (3, 1000)])
def test_paper_run_in_place_equals_the_builder(order: int, cycles: int) -> None:
    scenario = get_builtin("paper-planar4")
    config = replace(scenario.predictive, order=order)
    levels = closed_loop(
        scenario.task, scenario.bounds, config, scenario.initial_state(order), cycles
    )
    if order == 2:
        assert levels[Level.SOFT_TAIL] > 0  # the soft tail rows were relaxed on some cycles


def test_panda_run_in_place_equals_the_builder() -> None:
    pytest.importorskip("pinocchio")
    scenario = get_builtin("panda-circle")
    config = scenario.predictive
    cycles = round(scenario.task.duration / scenario.sample_time)
    closed_loop(scenario.task, scenario.bounds, config, scenario.initial_state(2), cycles)


def test_scaled_run_in_place_equals_the_builder() -> None:
    """The circle in 0.5 s: task scaling on many cycles (rate < 1, the reference evaluated)."""
    task = paper_setup.circle_task(0.5)
    config = paper_setup.controller(2, task).config
    levels = closed_loop(task, paper_setup.BOUNDS, config, paper_setup.initial_state(2), 1500)
    assert levels.get(Level.SCALED, 0) > 50


@pytest.mark.parametrize("variant", ["relinearize", "rate_limit"])
def test_variants_in_place_equal_the_builder(variant: str) -> None:
    """Re-linearised cycles (the QP solved last is not build()'s: commands compared) and the
    input-rate rows (a second constant term)."""
    scenario = get_builtin("paper-planar4")
    config = replace(scenario.predictive, order=1)
    if variant == "relinearize":
        config = replace(config, relinearize=1)
    else:
        config = replace(config, rate_limit=True)
    closed_loop(
        scenario.task,
        scenario.bounds,
        config,
        scenario.initial_state(1),
        1500,
        compare_qp=variant != "relinearize",
    )
