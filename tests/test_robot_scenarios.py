"""panda-circle and ur5-line in closed loop: every URDF bound and the datasheet's acceleration
bounds hold, the task is tracked (checked with Pinocchio's own model, not predik's wrapper, and
the path written out here), and the TOML form of a URDF scenario."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from predik.exceptions import ScenarioError, WorkspaceError  # noqa: E402
from predik.robots.models import model_urdf  # noqa: E402
from predik.scenarios import get_builtin, scenario_from_dict  # noqa: E402
from predik.simulation import simulate  # noqa: E402

pytestmark = pytest.mark.robots
HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


def raw_model(name: str, locked: tuple[str, ...] = ()):
    model = pin.buildModelFromUrdf(str(model_urdf(name)))
    if locked:
        model = pin.buildReducedModel(
            model, [model.getJointId(j) for j in locked], pin.neutral(model)
        )
    return model


def raw_pose(model, frame: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    data = model.createData()
    fid = model.getFrameId(frame)
    positions, rotations = [], []
    for qi in q:
        pin.framesForwardKinematics(model, data, qi)
        positions.append(data.oMf[fid].translation.copy())
        rotations.append(data.oMf[fid].rotation.copy())
    return np.array(positions), np.array(rotations)


def trapezoidal(t: np.ndarray, duration: float, ta: float) -> np.ndarray:
    v = 1.0 / (duration - ta)
    a = v / ta
    t = np.clip(t, 0.0, duration)
    return np.where(
        t < ta,
        0.5 * a * t**2,
        np.where(
            t > duration - ta, 1.0 - 0.5 * a * (duration - t) ** 2, 0.5 * a * ta**2 + v * (t - ta)
        ),
    )


def assert_bounds_hold(log, bounds, tol=1e-9):
    q, qd = log.state[:, :, 0], log.state[:, :, 1]
    assert np.all(q >= bounds.position_min - tol)
    assert np.all(q <= bounds.position_max + tol)
    assert np.all(qd >= bounds.velocity_min - tol)
    assert np.all(qd <= bounds.velocity_max + tol)
    assert np.all(log.command >= bounds.acceleration_min - tol)
    assert np.all(log.command <= bounds.acceleration_max + tol)


def test_panda_circle_start():
    scenario = get_builtin("panda-circle")
    assert scenario.robot.n_joints == 7
    assert scenario.task.dim == 6
    assert scenario.order == 2
    assert scenario.sample_time == 1e-3
    np.testing.assert_array_equal(scenario.q0, HOME)
    p0, _ = raw_pose(
        raw_model("panda", ("panda_finger_joint1", "panda_finger_joint2")),
        "panda_hand_tcp",
        HOME[None],
    )
    points = scenario.task.position.sample(401)
    np.testing.assert_allclose(points[0], p0[0], atol=1e-12)
    # A circle of radius 0.15 m in the vertical plane x = p0_x, centred 0.15 m below p0.
    center = p0[0] - [0.0, 0.0, 0.15]
    np.testing.assert_allclose(points[:, 0], p0[0, 0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(points - center, axis=1), 0.15, atol=1e-12)


@pytest.mark.slow
def test_panda_circle_full_run_tracks_within_every_bound():
    scenario = get_builtin("panda-circle")
    result = simulate(scenario.make_controller(), scenario.initial_state())
    log, metrics = result.log, result.metrics
    assert log.cycles_done == 4000
    assert_bounds_hold(log, scenario.bounds)
    # The finite-difference jerk of the k = 2 command keeps the datasheet's bounds too.
    assert metrics["violation"] == {
        "position": 0.0,
        "velocity": 0.0,
        "acceleration": 0.0,
        "jerk": 0.0,
    }
    # Independent check: Pinocchio's model of the URDF and the circle written out here.
    model = raw_model("panda", ("panda_finger_joint1", "panda_finger_joint2"))
    p, R = raw_pose(model, "panda_hand_tcp", log.positions)
    p0, R0 = raw_pose(model, "panda_hand_tcp", HOME[None])
    theta = np.pi / 2 + 2 * np.pi * trapezoidal(log.time, 4.0, 0.5)
    center = p0[0] - [0.0, 0.0, 0.15]
    reference = center + 0.15 * np.stack(
        (np.zeros_like(theta), np.cos(theta), np.sin(theta)), axis=1
    )
    position_error = np.linalg.norm(p - reference, axis=1)
    rotation_error = np.array([np.linalg.norm(pin.log3(R0[0] @ Ri.T)) for Ri in R])
    assert position_error.max() < 1e-4
    assert rotation_error.max() < 1e-3
    assert metrics["task_error_max"] == pytest.approx(position_error.max(), rel=1e-6, abs=1e-12)
    assert metrics["orientation_error_max"] == pytest.approx(rotation_error.max(), abs=1e-12)
    # Cycles where the bounds after the control horizon had to be relaxed (docs/design.md,
    # "Fallbacks"), never one inside it, never a fault.
    assert metrics["levels"]["soft_state"] == 0
    assert metrics["levels"]["fault"] == 0
    assert metrics["levels"]["task_relaxed"] == 0


@pytest.mark.slow
def test_ur5_line_full_run_tracks_within_every_bound():
    scenario = get_builtin("ur5-line")
    assert scenario.robot.n_joints == 6
    assert scenario.task.dim == 3
    result = simulate(scenario.make_controller(), scenario.initial_state())
    log = result.log
    assert log.cycles_done == 3000
    assert_bounds_hold(log, scenario.bounds)
    model = raw_model("ur5")
    p, _ = raw_pose(model, "tool0", log.positions)
    start = p[0]
    reference = start + trapezoidal(log.time, 3.0, 0.5)[:, None] * np.array([0.0, 0.3, -0.2])
    error = np.linalg.norm(p - reference, axis=1)
    assert error.max() < 1e-4
    assert result.metrics["task_error_max"] == pytest.approx(error.max(), rel=1e-6, abs=1e-12)
    # Redundant by 3: the orientation is free and does change.
    _, R = raw_pose(model, "tool0", log.positions[[0, -1]])
    assert np.linalg.norm(pin.log3(R[0].T @ R[1])) > 1e-3


def panda_toml(**task_overrides):
    p0 = [0.306891, 0.0, 0.486882]
    task = {
        "type": "pose",
        "path": "line",
        "start": p0,
        "end": [p0[0], p0[1] + 0.05, p0[2]],
        "timing": "quintic",
        "duration": 0.2,
        "rpy": [np.pi, 0.0, 0.0],
    }
    task.update(task_overrides)
    return {
        "name": "panda-toml",
        "robot": {"type": "urdf", "model": "panda"},
        "task": task,
        "initial": {"q": HOME.tolist()},
    }


def test_toml_pose_task_on_the_panda_runs():
    scenario = scenario_from_dict(panda_toml())
    result = simulate(scenario.make_controller(), scenario.initial_state())
    assert result.metrics["task_error_max"] < 1e-4
    assert result.metrics["orientation_error_max"] < 1e-3
    assert result.metrics["violation"]["acceleration"] == 0.0


def test_toml_urdf_path_and_ik_start(tmp_path):
    urdf = model_urdf("ur5")
    data = {
        "robot": {"type": "urdf", "urdf": str(urdf), "end_effector": "tool0", "acceleration": 5.0},
        "task": {
            "type": "pose",
            "path": "line",
            "start": [0.4, 0.2, 0.4],
            "end": [0.4, 0.3, 0.4],
            "duration": 1.0,
            "orientation": [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        },
    }
    scenario = scenario_from_dict(data)
    np.testing.assert_array_equal(scenario.bounds.acceleration_max, np.full(6, 5.0))
    assert float(np.linalg.norm(scenario.task.error(scenario.q0, 0.0))) < 1e-9


def test_toml_errors_name_the_value():
    data = panda_toml()
    data["robot"]["end_effector"] = "gripper"
    with pytest.raises(ScenarioError, match="end_effector frame 'gripper' is not in"):
        scenario_from_dict(data)
    data = panda_toml()
    data["robot"]["urdf"] = "/nowhere/robot.urdf"
    with pytest.raises(ScenarioError, match="exactly one of the keys 'model' and 'urdf'"):
        scenario_from_dict(data)
    data = {
        "robot": {"type": "urdf", "urdf": "/nowhere/robot.urdf", "end_effector": "tool0"},
        "task": panda_toml()["task"],
    }
    with pytest.raises(ScenarioError, match=r"urdf file '/nowhere/robot\.urdf' does not exist"):
        scenario_from_dict(data)
    with pytest.raises(ScenarioError, match="unknown key 'colour'"):
        scenario_from_dict(panda_toml(colour="red"))
    with pytest.raises(ScenarioError, match="needs the key 'orientation'"):
        scenario_from_dict(
            panda_toml(rpy=None)
            | {"task": {k: v for k, v in panda_toml()["task"].items() if k != "rpy"}}
        )


def test_start_pose_unreachable_from_the_initial_configuration():
    # The task starts 5 cm away from where q0 puts the hand.
    scenario = scenario_from_dict(
        panda_toml(start=[0.35, 0.0, 0.486882], end=[0.35, 0.05, 0.486882])
    )
    with pytest.raises(WorkspaceError, match=r"the initial configuration q0 = \[0\.0, -0\.785398"):
        scenario.make_controller().reset(scenario.initial_state())


def test_start_pose_out_of_reach_is_named():
    data = panda_toml(start=[1.5, 0.0, 0.5], end=[1.5, 0.1, 0.5])
    with pytest.raises(ScenarioError, match=r"it asks for the point \[1\.5, 0\.0, 0\.5\]"):
        scenario_from_dict(data)
