"""One Tuning, read by every controller factory, with one meaning per name."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from predik import InvalidInputError, ScenarioError
from predik.controllers.local import LocalQPConfig, LocalQPController
from predik.controllers.predictive import PredictiveConfig
from predik.controllers.tuning import Tuning
from predik.scenarios.builtin import get_builtin
from predik.scenarios.loader import scenario_from_dict

PLANAR = {
    "robot": {"type": "planar", "link_lengths": [1.0, 1.0, 1.0, 1.0]},
    "task": {"type": "position", "path": "circle", "center": [0.0, 2.0], "radius": 1.0,
             "duration": 3.0},
}  # fmt: skip


def test_every_factory_reads_the_scenario_tuning() -> None:
    """λ, W, q̄, K, T and the solver reach the predictive controller and both baselines."""
    data = {
        **PLANAR,
        "controller": {
            "input_weight": 2e-2,
            "range_weight": [1.0, 2.0, 3.0, 4.0],
            "clik_gain": 50.0,
            "sample_time": 2e-3,
            "task_penalty": 1e3,
        },
    }
    scenario = scenario_from_dict(data)
    tuning = scenario.tuning
    assert tuning.input_weight == 2e-2
    assert tuning.clik_gain == 50.0
    assert tuning.sample_time == 2e-3
    predictive = scenario.make_controller("predictive")
    local = scenario.make_controller("local-qp", 1)
    pinv = scenario.make_controller("pinv")
    assert predictive.config.clik_gain == local.config.clik_gain == pinv.config.clik_gain == 50.0
    assert predictive.sample_time == local.sample_time == pinv.sample_time == 2e-3
    assert predictive.config.task_penalty == local.config.task_penalty == 1e3
    # The local QP's attraction from W and λ: K_p = (WᵀW)^½ / √λ = W / √λ for a diagonal W.
    assert isinstance(local, LocalQPController)
    np.testing.assert_allclose(local.range_gain, np.diag([1.0, 2.0, 3.0, 4.0]) / np.sqrt(2e-2))


def test_range_weight_means_w_in_the_local_qp_as_in_41() -> None:
    """W = 3 weighs ‖3 (q − q̄)‖², 9 times the identity's: K_p = 3 / √λ (it was read as W²)."""
    scenario = get_builtin("paper-planar4")
    xi = scenario.initial_state(1).reshape(4, 1)
    lam = 5e-3
    qps = [
        LocalQPController(
            scenario.task, scenario.bounds, LocalQPConfig(order=1, range_weight=w, input_weight=lam)
        ).build(xi, 0.0)
        for w in (1.0, 3.0)
    ]
    np.testing.assert_allclose(qps[1].H, qps[0].H)
    np.testing.assert_allclose(qps[1].g, 3.0 * qps[0].g)


def test_the_local_qp_pursues_the_tuning_posture() -> None:
    """q̄ of the tuning (here q0) is the local QP's target: g = 2 K_p (q − q̄) = 0 at q0."""
    scenario = get_builtin("paper-planar4")
    tuning = Tuning(range_reference=scenario.q0)
    local = LocalQPController(
        scenario.task, scenario.bounds, LocalQPConfig.from_tuning(tuning, order=1)
    )
    problem = local.build(scenario.initial_state(1).reshape(4, 1), 0.0)
    np.testing.assert_allclose(problem.g, 0.0, atol=1e-15)


def test_a_predictive_config_that_disagrees_with_the_tuning_is_refused() -> None:
    scenario = get_builtin("paper-planar4")
    with pytest.raises(
        InvalidInputError, match=re.escape("clik_gain = 5.0 differs from the tuning's 100.0")
    ):
        replace(scenario, predictive=replace(scenario.predictive, clik_gain=5.0))
    with pytest.raises(InvalidInputError, match="is a field of the Tuning"):
        PredictiveConfig.from_tuning(Tuning(), solver="osqp")
    with pytest.raises(InvalidInputError, match=re.escape("sample time 0.002 s differs")):
        PredictiveConfig.from_tuning(Tuning(), grid=scenario.predictive.grid.table1(2e-3))


def test_a_bad_range_weight_is_named() -> None:
    data = {**PLANAR, "controller": {"range_weight": [1.0, 2.0]}}
    with pytest.raises(ScenarioError, match=r"range_weight must be a scalar or have shape \(4,\)"):
        scenario_from_dict(data)
