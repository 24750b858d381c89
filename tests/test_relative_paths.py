"""Task paths and orientations relative to the start pose (``[task] relative_to``, ``frame``).

The reference: the start pose (p0, R0) computed here by Pinocchio's own forward kinematics of
the URDF, and the offsets moved by hand (p0 + d in the world's axes, p0 + R0 d in the tool's).
"""

from __future__ import annotations

import numpy as np
import pytest

from predik.exceptions import ScenarioError
from predik.scenarios import scenario_from_dict

PLANAR_Q0 = [0.3, 0.6, -0.4]


def planar(task: dict, initial: dict | None = None) -> dict:
    return {
        "robot": {"link_lengths": [1.0, 1.0, 1.0]},
        "task": task,
        "initial": {"q": PLANAR_Q0} if initial is None else initial,
    }


def planar_position(q) -> np.ndarray:
    angles = np.cumsum(q)
    return np.array([np.cos(angles).sum(), np.sin(angles).sum()])


def test_a_planar_line_relative_to_the_start() -> None:
    task = {"relative_to": "start", "path": "line", "end": [-0.2, 0.1], "duration": 0.5}
    scenario = scenario_from_dict(planar(task))
    p0 = planar_position(PLANAR_Q0)  # unit links: the closed form
    path = scenario.task.reference.path
    np.testing.assert_allclose(path.start, p0, atol=1e-15)
    np.testing.assert_allclose(path.end, p0 + np.array([-0.2, 0.1]), atol=1e-15)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"relative_to": "here"}, r"\[task\] relative_to must be 'world' or 'start', got 'here'"),
        ({"relative_to": "start", "frame": "base"}, r"frame must be 'world' or 'tool'"),
        ({"frame": "world"}, r"frame applies to relative_to = 'start' only"),
        ({"relative_to": "start", "frame": "tool"}, r"frame = 'tool' needs a robot with an orien"),
        ({"relative_to": "start", "end": [0.1]}, r"\[task\] end must have shape \(2,\)"),
    ],
)
def test_relative_mistakes_are_named(changes, message) -> None:
    task = {"path": "line", "start": [2.0, 0.5], "end": [0.1, 0.0], "duration": 0.5} | changes
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(planar(task))


def test_relative_to_the_start_needs_the_start_configuration() -> None:
    task = {"relative_to": "start", "path": "line", "end": [0.1, 0.0], "duration": 0.5}
    with pytest.raises(ScenarioError, match=r"relative_to = 'start' needs \[initial\] q"):
        scenario_from_dict(planar(task, initial={}))


# --- a URDF robot: the start pose by Pinocchio ---------------------------------------------

pin = pytest.importorskip("pinocchio")

from predik.robots.models import model_urdf  # noqa: E402
from predik.simulation import simulate  # noqa: E402

UR5_Q0 = np.array([0.1, -1.4, 1.6, -1.7, -1.5, 0.3])


def start_pose() -> tuple[np.ndarray, np.ndarray]:
    """p0, R0 of the UR5's tool0 at UR5_Q0, by Pinocchio from the URDF."""
    model = pin.buildModelFromUrdf(str(model_urdf("ur5")))
    data = model.createData()
    pin.forwardKinematics(model, data, UR5_Q0)
    placement = pin.updateFramePlacement(model, data, model.getFrameId("tool0"))
    return np.array(placement.translation), np.array(placement.rotation)


def ur5(task: dict) -> dict:
    return {
        "robot": {"type": "urdf", "model": "ur5"},
        "initial": {"q": UR5_Q0.tolist()},
        "task": {"duration": 0.5} | task,
    }


pytestmark = pytest.mark.robots


@pytest.mark.parametrize("frame", ["world", "tool"])
def test_a_line_relative_to_the_start_in_either_frame(frame) -> None:
    p0, R0 = start_pose()
    d = np.array([0.05, -0.02, 0.03])
    task = {"relative_to": "start", "frame": frame, "path": "line", "end": d.tolist()}
    path = scenario_from_dict(ur5(task)).task.reference.path
    np.testing.assert_allclose(path.start, p0, atol=1e-12)
    np.testing.assert_allclose(path.end, p0 + (d if frame == "world" else R0 @ d), atol=1e-12)


def test_a_circle_and_waypoints_in_the_tool_frame() -> None:
    p0, R0 = start_pose()
    circle = {"path": "circle", "center": [0.0, 0.0, 0.0], "radius": 0.05}
    circle |= {"basis": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "start_angle": 0.0}
    path = scenario_from_dict(
        ur5({"relative_to": "start", "frame": "tool", **circle} | {"center": [-0.05, 0.0, 0.0]})
    ).task.reference.path
    np.testing.assert_allclose(path.center, p0 + R0 @ [-0.05, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(path.basis, R0[:, :2].T, atol=1e-12)  # the tool's x and y axes
    np.testing.assert_allclose(path.evaluate(np.array(0.0))[0], p0, atol=1e-12)  # from p0
    points = [[0.0, 0.0, 0.0], [0.0, 0.02, 0.0], [0.01, 0.02, 0.01]]
    task = {"relative_to": "start", "frame": "tool", "path": "waypoints", "points": points}
    path = scenario_from_dict(ur5(task)).task.reference.path
    np.testing.assert_allclose(path.points, p0 + np.array(points) @ R0.T, atol=1e-12)


@pytest.mark.parametrize("frame", ["world", "tool"])
def test_pose_orientations_relative_to_the_start(frame) -> None:
    _, R0 = start_pose()
    rpy, rpy_end = [0.0, 0.0, 0.0], [0.1, -0.2, 0.3]
    task = {"type": "pose", "relative_to": "start", "frame": frame, "path": "line"}
    task |= {"end": [0.0, 0.0, 0.02], "rpy": rpy, "rpy_end": rpy_end}
    scenario = scenario_from_dict(ur5(task))
    orientation = scenario.task.orientation
    R_rel = pin.rpy.rpyToMatrix(np.array(rpy_end))
    R_end = R0 @ R_rel if frame == "tool" else R_rel @ R0
    np.testing.assert_allclose(orientation.evaluate(0.0)[0], R0, atol=1e-12)
    np.testing.assert_allclose(orientation.evaluate(0.5)[0], R_end, atol=1e-12)
    np.testing.assert_array_equal(scenario.q0, UR5_Q0)  # the start is met: q0 itself


def test_a_relative_pose_without_orientation_keeps_the_start_orientation() -> None:
    _, R0 = start_pose()
    task = {"type": "pose", "relative_to": "start", "frame": "tool", "path": "line"}
    scenario = scenario_from_dict(ur5(task | {"end": [0.0, 0.0, 0.02], "duration": 0.3}))
    for t in (0.0, 0.3):
        np.testing.assert_allclose(scenario.task.orientation.evaluate(t)[0], R0, atol=1e-12)
    result = simulate(scenario.make_controller("predictive", 2), scenario.initial_state(2))
    assert result.metrics["task_error_max"] < 1e-6
    assert result.metrics["orientation_error_max"] < 1e-6
    # The tool ends 2 cm along its own z axis, by Pinocchio.
    p0, _ = start_pose()
    model = pin.buildModelFromUrdf(str(model_urdf("ur5")))
    data = model.createData()
    pin.forwardKinematics(model, data, result.log.state[-1, :, 0])
    placement = pin.updateFramePlacement(model, data, model.getFrameId("tool0"))
    np.testing.assert_allclose(placement.translation, p0 + 0.02 * R0[:, 2], atol=1e-6)
