"""The posture of the joint-range cost (41): q̄ and W as scenario files set them (issue 19).

References: the closed form W_ii = 2 / (q_max − q_min) of the limits written in the URDF, the
LQR gains K_p = W / √λ of a diagonal W (module docstring of predik.controllers.local), and
pink's PostureTask on the same task.
"""

from __future__ import annotations

import numpy as np
import pytest

from predik.costs.terms import range_weights
from predik.exceptions import InvalidInputError, ScenarioError
from predik.limits.bounds import JointBounds
from predik.scenarios import get_builtin, scenario_from_dict

PLANAR = {
    "robot": {"link_lengths": [1.0, 1.0, 1.0]},
    "bounds": {"position_min": [-2.0, -1.0, -1.0], "position_max": [2.0, 2.0, 1.0]},
    "task": {"path": "line", "start": [2.0, 0.5], "end": [1.5, 1.0], "duration": 0.5},
}


def test_range_weights_are_two_over_the_range_and_finite_where_unbounded() -> None:
    inf = np.inf
    bounds = JointBounds.symmetric([-1.0, 0.0, -inf, 0.5, -inf], [2.0, np.pi, 1.0, 0.5, inf], 1.0)
    w = range_weights(bounds)
    # 2/3, 2/π; one side unbounded: a full turn (2/2π); held (range 0): 0; unbounded: 1/π.
    np.testing.assert_allclose(w, [2 / 3, 2 / np.pi, 1 / np.pi, 0.0, 1 / np.pi], rtol=1e-15)
    np.testing.assert_allclose(range_weights(bounds, 2.0)[[2, 4]], [1.0, 1.0])
    with pytest.raises(InvalidInputError, match="unbounded_range must be positive"):
        range_weights(bounds, 0.0)


def test_the_paper_keeps_mid_range_and_identity() -> None:
    scenario = get_builtin("paper-planar4")
    assert scenario.tuning.range_weight is None
    assert scenario.tuning.range_reference is None
    np.testing.assert_array_equal(scenario.range_reference, [np.pi / 2, 0.0, 0.0, 0.0])


def test_a_planar_file_defaults_to_the_papers_posture() -> None:
    scenario = scenario_from_dict(PLANAR)
    np.testing.assert_array_equal(scenario.tuning.weight_matrix(3), np.eye(3))
    np.testing.assert_allclose(scenario.range_reference, [0.0, 0.5, 0.0])


@pytest.mark.parametrize(
    ("value", "expected"),
    [("initial", None), ("mid-range", [0.0, 0.5, 0.0]), ([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])],
)
def test_range_reference_by_name_or_list(value, expected) -> None:
    scenario = scenario_from_dict({**PLANAR, "controller": {"range_reference": value}})
    want = scenario.q0 if expected is None else expected
    np.testing.assert_allclose(scenario.range_reference, want)
    # The predictive cost pulls toward the same q̄ as the tuning (None: the bounds' middle).
    reference = scenario.predictive.cost.terms[0].reference
    np.testing.assert_allclose(scenario.bounds.mid_range if reference is None else reference, want)


def test_range_weight_by_name() -> None:
    scenario = scenario_from_dict({**PLANAR, "controller": {"range_weight": "range"}})
    np.testing.assert_allclose(np.diag(scenario.tuning.weight_matrix(3)), [2 / 4, 2 / 3, 2 / 2])


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("range_reference", "home", r"range_reference must be 'initial' or 'mid-range' or a list"),
        ("range_reference", [0.1, 0.2], r"range_reference must have shape \(3,\), got \(2,\)"),
        ("range_weight", "unit", r"range_weight must be 'range' or 'identity', a number"),
    ],
)
def test_bad_posture_values_are_named(key, value, message) -> None:
    with pytest.raises(ScenarioError, match=r"\[controller\] " + message):
        scenario_from_dict({**PLANAR, "controller": {key: value}})


# --- URDF robots -------------------------------------------------------------------------

pin = pytest.importorskip("pinocchio")

from mini_arm import MINI_Q0, mini_urdf  # noqa: E402
from predik.scenarios.posture import posture_weights  # noqa: E402


def mini_scenario(folder, **controller):
    return scenario_from_dict(
        {
            "robot": {"type": "urdf", "urdf": str(mini_urdf(folder)), "end_effector": "tool"},
            "initial": {"q": MINI_Q0},
            "task": {"relative_to": "start", "path": "line", "end": [0.02, 0.01, -0.01]}
            | {"duration": 0.3},
            "controller": controller,
        }
    )


@pytest.mark.robots
def test_a_urdf_file_defaults_to_q0_and_range_weights(tmp_path) -> None:
    scenario = mini_scenario(tmp_path)
    np.testing.assert_array_equal(scenario.range_reference, MINI_Q0)
    # The URDF's limits: slider [-0.2, 0.3] m, turn continuous (a full turn), elbow [-2, 2],
    # wrist [-1.5, 1.5] rad.
    expected = [2 / 0.5, 1 / np.pi, 2 / 4.0, 2 / 3.0]
    np.testing.assert_allclose(np.diag(scenario.tuning.weight_matrix(4)), expected, rtol=1e-14)
    np.testing.assert_allclose(posture_weights(scenario.robot, scenario.bounds), expected)
    # The local QPs attract toward the same q̄ with the LQR gain of the same W.
    for order in (1, 2):
        local = scenario.make_controller("local-qp", order)
        np.testing.assert_array_equal(local._q_bar, MINI_Q0)
        np.testing.assert_allclose(local.range_gain, np.diag(expected) / np.sqrt(5e-3))
    np.testing.assert_array_equal(scenario.make_controller("pinv")._q_bar, MINI_Q0)


@pytest.mark.robots
def test_mid_range_on_a_urdf_file_is_zero_for_the_continuous_joint(tmp_path) -> None:
    scenario = mini_scenario(tmp_path, range_reference="mid-range", range_weight="identity")
    np.testing.assert_allclose(scenario.range_reference, [0.05, 0.0, 0.0, 0.0])
    assert scenario.tuning.range_weight is None


@pytest.mark.robots
def test_the_urdf_builtins_weigh_by_range_around_q0() -> None:
    for name in ("panda-circle", "ur5-line"):
        scenario = get_builtin(name)
        lo, hi = scenario.robot.model.lowerPositionLimit, scenario.robot.model.upperPositionLimit
        np.testing.assert_allclose(np.diag(scenario.tuning.weight_matrix(lo.size)), 2 / (hi - lo))
        np.testing.assert_array_equal(scenario.range_reference, scenario.q0)


UR10_LINE = [0.1, 0.0, 0.0]  # [m]: the 10 cm line, from the UR home pose


def ur10_line(**controller):
    from predik.robots.models import robots_directory

    urdf = robots_directory() / "ur_description" / "urdf" / "ur10_robot.urdf"
    q0 = [0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0]
    return scenario_from_dict(
        {
            "robot": {"type": "urdf", "urdf": str(urdf), "end_effector": "tool0"},
            "initial": {"q": q0},
            "task": {"relative_to": "start", "path": "line", "end": UR10_LINE, "duration": 2.0},
            "controller": controller,
        }
    )


@pytest.mark.robots
@pytest.mark.slow
def test_ur10_line_moves_as_little_as_pinks_posture_task() -> None:
    pytest.importorskip("pink")
    from predik.simulation import simulate

    def peak(scenario, kind, order):
        result = simulate(scenario.make_controller(kind, order), scenario.initial_state(order))
        assert result.metrics["task_error_max"] < 1e-6
        return result.metrics["peak"]["velocity"]

    default = ur10_line()
    pink = peak(default, "pink", 1)
    predictive = peak(default, "predictive", 2)
    assert predictive <= 1.5 * pink  # 0.116 rad/s vs pink's 0.097 rad/s
    # The paper's posture (mid-range, W = I) swings wrist 1 toward +0.3 rad near its 3.2 rad/s
    # limit: the motion this default removes.
    paper = peak(ur10_line(range_reference="mid-range", range_weight="identity"), "predictive", 2)
    assert paper > 20 * pink
