"""PinocchioRobot: kinematics vs independent references (UR5 DH tables, finite differences on
SE(3)), bounds vs the URDF text, locked joints, workspace, inverse kinematics, bad input."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
from scipy.spatial.transform import Rotation  # noqa: E402

from predik.exceptions import InvalidInputError, WorkspaceError  # noqa: E402
from predik.robots.models import MODELS, model_urdf, robots_directory  # noqa: E402
from predik.robots.pinocchio import PinocchioRobot, RobotModelError  # noqa: E402

pytestmark = pytest.mark.robots


@pytest.fixture(scope="module")
def panda() -> PinocchioRobot:
    return PinocchioRobot.from_model("panda")


@pytest.fixture(scope="module")
def ur5() -> PinocchioRobot:
    return PinocchioRobot.from_model("ur5")


def random_configurations(robot: PinocchioRobot, rng: np.random.Generator, count: int):
    lo = np.maximum(robot.bounds.position_min, -np.pi)
    hi = np.minimum(robot.bounds.position_max, np.pi)
    return rng.uniform(lo, hi, (count, robot.n_joints))


def ur5_dh(q: np.ndarray) -> np.ndarray:
    """Universal Robots' published DH table of the UR5, base frame to tool flange."""
    d = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
    a = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
    alpha = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]
    T = np.eye(4)
    for i in range(6):
        ct, st = np.cos(q[i]), np.sin(q[i])
        ca, sa = np.cos(alpha[i]), np.sin(alpha[i])
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a[i] * ct],
                [st, ct * ca, -ct * sa, a[i] * st],
                [0.0, sa, ca, d[i]],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


def urdf_limits(path) -> dict[str, tuple[float, float, float]]:
    """(lower, upper, velocity) of every revolute/prismatic joint, read from the XML."""
    limits = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and limit is not None:
            limits[joint.get("name")] = (
                float(limit.get("lower")),
                float(limit.get("upper")),
                float(limit.get("velocity")),
            )
    return limits


def test_models_are_found_without_network():
    assert robots_directory().is_dir()
    for name in MODELS:
        assert model_urdf(name).is_file()


def test_ur5_forward_kinematics_matches_the_dh_table(ur5, rng):
    # The URDF's "base" frame is base_link turned by π about z (the controller's base frame).
    base = np.diag([-1.0, -1.0, 1.0])
    for q in random_configurations(ur5, rng, 20):
        p, R = ur5.frame_pose(q)
        T = ur5_dh(q)
        np.testing.assert_allclose(base.T @ p, T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(base.T @ R, T[:3, :3], atol=1e-12)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_frame_jacobian_equals_se3_finite_differences(name, rng):
    robot = PinocchioRobot.from_model(name)
    h = 1e-6
    for q in random_configurations(robot, rng, 8):
        J = robot.frame_jacobian(q)
        reference = np.empty((6, robot.n_joints))
        for i in range(robot.n_joints):
            step = np.zeros(robot.n_joints)
            step[i] = h
            p_plus, R_plus = robot.frame_pose(q + step)
            p_minus, R_minus = robot.frame_pose(q - step)
            reference[:3, i] = (p_plus - p_minus) / (2 * h)
            # World-axes rotation vector of the relative rotation (LOCAL_WORLD_ALIGNED).
            reference[3:, i] = Rotation.from_matrix(R_plus @ R_minus.T).as_rotvec() / (2 * h)
        np.testing.assert_allclose(J, reference, atol=1e-8)
        np.testing.assert_allclose(robot.position_jacobian(q), reference[:3], atol=1e-8)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_bias_acceleration_equals_finite_difference_of_jacobian(name, rng):
    robot = PinocchioRobot.from_model(name)
    h = 1e-6
    for q in random_configurations(robot, rng, 5):
        qd = rng.uniform(-1.0, 1.0, robot.n_joints)
        # d/dt (J(q(t)) q̇) at constant q̇ = J̇ q̇.
        reference = (robot.frame_jacobian(q + h * qd) - robot.frame_jacobian(q - h * qd)) @ qd
        reference /= 2 * h
        np.testing.assert_allclose(robot.frame_bias_acceleration(q, qd), reference, atol=1e-7)
        np.testing.assert_allclose(
            robot.position_bias_acceleration(q, qd), reference[:3], atol=1e-7
        )


def test_batched_calls_equal_one_by_one(panda, rng):
    q = random_configurations(panda, rng, 6).reshape(2, 3, 7)
    qd = rng.standard_normal((2, 3, 7))
    p, R = panda.frame_pose(q)
    J = panda.frame_jacobian(q)
    a = panda.frame_bias_acceleration(q, qd)
    assert p.shape == (2, 3, 3)
    assert R.shape == (2, 3, 3, 3)
    assert J.shape == (2, 3, 6, 7)
    assert a.shape == (2, 3, 6)
    for i in range(2):
        for j in range(3):
            pi, Ri = panda.frame_pose(q[i, j])
            np.testing.assert_array_equal(p[i, j], pi)
            np.testing.assert_array_equal(R[i, j], Ri)
            np.testing.assert_array_equal(J[i, j], panda.frame_jacobian(q[i, j]))
            np.testing.assert_array_equal(a[i, j], panda.frame_bias_acceleration(q[i, j], qd[i, j]))
    np.testing.assert_array_equal(panda.position(q), p)


def test_bounds_come_from_the_urdf_and_the_datasheet(panda, ur5):
    for robot, name in ((panda, "panda"), (ur5, "ur5")):
        limits = urdf_limits(model_urdf(name))
        for i, joint in enumerate(robot.joint_names):
            lower, upper, velocity = limits[joint]
            assert robot.bounds.position_min[i] == lower
            assert robot.bounds.position_max[i] == upper
            assert robot.bounds.velocity_max[i] == velocity
            assert robot.bounds.velocity_min[i] == -velocity
    # Franka's datasheet.
    np.testing.assert_array_equal(panda.bounds.acceleration_max, [15, 7.5, 10, 12.5, 15, 20, 20])
    np.testing.assert_array_equal(
        panda.bounds.jerk_max, [7500, 3750, 5000, 6250, 7500, 10000, 10000]
    )
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))


def test_user_bounds_and_generic_defaults():
    path = model_urdf("panda")
    robot = PinocchioRobot(path, "panda_link8", ["panda_finger_joint1", "panda_finger_joint2"])
    np.testing.assert_array_equal(robot.bounds.acceleration_max, np.full(7, 10.0))
    np.testing.assert_array_equal(robot.bounds.jerk_max, np.full(7, 5000.0))
    custom = PinocchioRobot.from_model("panda", acceleration=3.0, jerk=np.arange(1.0, 8.0))
    np.testing.assert_array_equal(custom.bounds.acceleration_min, np.full(7, -3.0))
    np.testing.assert_array_equal(custom.bounds.jerk_max, np.arange(1.0, 8.0))
    with pytest.raises(InvalidInputError, match=r"acceleration bounds must be positive"):
        PinocchioRobot.from_model("panda", acceleration=0.0)
    with pytest.raises(InvalidInputError, match=r"jerk must have shape \(7,\), got \(3,\)"):
        PinocchioRobot.from_model("panda", jerk=[1.0, 2.0, 3.0])


def test_locked_joints_hold_their_position(rng):
    path = model_urdf("panda")
    fingers = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    full = PinocchioRobot(path, "panda_hand_tcp", fingers)
    locked = PinocchioRobot(path, "panda_hand_tcp", {**fingers, "panda_joint7": 0.3})
    assert locked.n_joints == 6
    assert "panda_joint7" not in locked.joint_names
    for q in random_configurations(locked, rng, 5):
        q_full = np.concatenate((q, [0.3]))
        np.testing.assert_allclose(locked.position(q), full.position(q_full), atol=1e-14)
        np.testing.assert_allclose(
            locked.frame_jacobian(q), full.frame_jacobian(q_full)[:, :6], atol=1e-14
        )


def test_workspace_is_a_necessary_condition(panda, rng):
    points = panda.position(random_configurations(panda, rng, 200))
    assert panda.workspace_contains(points).all()
    assert not panda.workspace_contains(np.array([[2.0, 0.0, 0.3], [0.0, 0.0, 1.5]])).any()


def test_inverse_kinematics_reaches_a_reachable_pose(panda, rng):
    q_target = random_configurations(panda, rng, 1)[0] * 0.5 + 0.5 * panda.bounds.mid_range
    p, R = panda.frame_pose(q_target)
    q = panda.inverse_kinematics(p, R, panda.bounds.mid_range)
    p_found, R_found = panda.frame_pose(q)
    np.testing.assert_allclose(p_found, p, atol=1e-9)
    np.testing.assert_allclose(R_found, R, atol=1e-9)
    assert np.all(q >= panda.bounds.position_min)
    assert np.all(q <= panda.bounds.position_max)


def test_inverse_kinematics_names_an_unreachable_pose(panda):
    with pytest.raises(WorkspaceError, match=r"reaches the pose position=\[2\.0, 0\.0, 0\.5\]"):
        panda.inverse_kinematics([2.0, 0.0, 0.5])


def test_missing_urdf_is_named(tmp_path):
    missing = tmp_path / "nothing.urdf"
    with pytest.raises(RobotModelError, match=f"urdf file '{missing}' does not exist"):
        PinocchioRobot(missing, "tool0")


def test_malformed_urdf_is_named(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name=')
    with pytest.raises(RobotModelError, match=f"urdf file '{bad}' does not parse"):
        PinocchioRobot(bad, "tool0")


def test_unknown_frame_lists_the_frames():
    with pytest.raises(RobotModelError, match=r"end_effector frame 'gripper' is not in .*tool0"):
        PinocchioRobot(model_urdf("ur5"), "gripper")


def test_unknown_locked_joint_lists_the_joints():
    with pytest.raises(
        RobotModelError, match=r"locked joint 'finger' is not in the model; .*shoulder_pan_joint"
    ):
        PinocchioRobot(model_urdf("ur5"), "tool0", ["finger"])
    with pytest.raises(InvalidInputError, match="locked_joints must be a list"):
        PinocchioRobot(model_urdf("ur5"), "tool0", "wrist_3_joint")


def test_unknown_model_lists_the_models():
    with pytest.raises(InvalidInputError, match=r"unknown robot model 'kuka'; known models: panda"):
        PinocchioRobot.from_model("kuka")


def test_wrong_configuration_shape(panda):
    with pytest.raises(InvalidInputError, match=r"q must have 7 entries .*got shape \(6,\)"):
        panda.position(np.zeros(6))
