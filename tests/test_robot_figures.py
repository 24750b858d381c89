"""Figures of real robots: panels named by the URDF's joints with their units, pose errors."""

from __future__ import annotations

import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("matplotlib")

from mini_arm import MINI_Q0, mini_urdf
from predik.plots.comparison import (
    profile_comparison_figure,
    task_error_comparison_figure,
)
from predik.plots.timeseries import (
    joint_figure,
    joint_labels,
    save_run_figures,
    task_error_figure,
)
from predik.scenarios import get_builtin, scenario_from_dict
from predik.simulation import simulate

pytestmark = pytest.mark.robots


@pytest.fixture(scope="module")
def mini_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mini")
    scenario = scenario_from_dict(
        {
            "robot": {"type": "urdf", "urdf": str(mini_urdf(folder)), "end_effector": "tool"},
            "initial": {"q": MINI_Q0},
            "task": {"type": "pose", "relative_to": "start", "frame": "tool", "path": "line"}
            | {"end": [0.0, 0.01, 0.01], "duration": 0.03},
        }
    )
    return scenario, simulate(scenario.make_controller(), scenario.initial_state(), 0.03)


def test_panels_are_named_by_the_urdfs_joints_with_their_units(mini_run) -> None:
    scenario, result = mini_run
    assert joint_labels(scenario.robot, 1) == [
        "q̇ slider [m/s]",
        "q̇ turn [rad/s]",
        "q̇ elbow [rad/s]",
        "q̇ wrist [rad/s]",
    ]
    _, axes = joint_figure(result, scenario, 2)
    assert [ax.get_ylabel() for ax in axes[:, 0]][:2] == ["q̈ slider [m/s²]", "q̈ turn [rad/s²]"]
    runs = [("predictive k=2", "predictive", result.log)]
    _, axes = profile_comparison_figure(runs, scenario.bounds, 0, robot=scenario.robot)
    assert axes[0].get_ylabel() == "q slider [m]"
    # Without a robot (and for the planar arm, which has no joint names): q1 [rad], ….
    _, axes = profile_comparison_figure(runs, scenario.bounds, 0)
    assert axes[0].get_ylabel() == "q1 [rad]"
    assert joint_labels(get_builtin("paper-planar4").robot, 1)[0] == "q̇1 [rad/s]"


def test_a_pose_tasks_error_figures_show_the_orientation_error(mini_run, tmp_path) -> None:
    scenario, result = mini_run
    _, axes = task_error_figure(result, scenario)
    assert [ax.get_ylabel() for ax in axes] == ["position error [m]", "orientation error [rad]"]
    runs = [("predictive k=2", "predictive", result.log)]
    _, axes = task_error_comparison_figure(runs, scenario.task)
    assert axes[1].get_ylabel() == "orientation error [rad]"
    names = [path.name for path in save_run_figures(result, scenario, tmp_path)]
    assert names[-1] == "arm.png"  # the desired and the executed path with the arm
