"""PinocchioRobot: kinematics vs independent references (UR5 DH tables, finite differences on
SE(3)), bounds vs the URDF text, locked joints, workspace, inverse kinematics, bad input."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
from scipy.spatial.transform import Rotation  # noqa: E402

from predik.exceptions import InvalidInputError, WorkspaceError  # noqa: E402
from predik.robots.models import MODELS, model_names, model_urdf, robots_directory  # noqa: E402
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
    with pytest.raises(
        InvalidInputError,
        match=r"unknown robot model 'kuka'; known models: a1, .*panda, .*ur10, .*xarm7, z1 ",
    ):
        PinocchioRobot.from_model("kuka")


def test_wrong_configuration_shape(panda):
    with pytest.raises(InvalidInputError, match=r"q must have 7 entries .*got shape \(6,\)"):
        panda.position(np.zeros(6))


# --- continuous and mimic joints, frames, tool offsets, active joints, named models -----------

DATA = Path(__file__).parent / "data"
PRC = DATA / "prc_arm.urdf"  # prismatic lift, continuous turn, two revolute joints
MIMIC = DATA / "mimic_arm.urdf"  # coupled = 0.5 elbow + 0.1; finger_b = -finger_a
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def hand_configuration(model, values: dict[str, float]) -> np.ndarray:
    """Pinocchio's configuration written by hand: (cos θ, sin θ) where a joint has nq = 2."""
    configuration = np.zeros(model.nq)
    for j in range(1, model.njoints):
        start, width = model.idx_qs[j], model.nqs[j]
        value = values[model.names[j]]
        if width == 2:
            configuration[start : start + 2] = np.cos(value), np.sin(value)
        else:
            configuration[start] = value
    return configuration


def pinocchio_frame(model, frame: int, configuration: np.ndarray):
    """Pinocchio's own placement and LOCAL_WORLD_ALIGNED Jacobian of a frame."""
    data = model.createData()
    J = pin.computeFrameJacobian(model, data, configuration, frame, LWA)
    return data.oMf[frame].translation.copy(), data.oMf[frame].rotation.copy(), J


def finite_difference_jacobian(robot: PinocchioRobot, q: np.ndarray, h: float = 1e-6):
    """[∂p/∂q; ω per unit q] by central differences of the frame pose."""
    reference = np.empty((6, robot.n_joints))
    for i in range(robot.n_joints):
        step = np.zeros(robot.n_joints)
        step[i] = h
        p_plus, R_plus = robot.frame_pose(q + step)
        p_minus, R_minus = robot.frame_pose(q - step)
        reference[:3, i] = (p_plus - p_minus) / (2 * h)
        reference[3:, i] = Rotation.from_matrix(R_plus @ R_minus.T).as_rotvec() / (2 * h)
    return reference


@pytest.mark.parametrize("theta", [0.3, 2.9, -3.5, 7.0])
def test_continuous_joint_is_an_angle_written_as_cos_and_sin(theta):
    robot = PinocchioRobot(PRC, "tool")
    assert robot.joint_types == ("prismatic", "continuous", "revolute", "revolute")
    raw = pin.buildModelFromUrdf(str(PRC))
    assert robot.n_joints == 4
    assert raw.nq == 5  # the turn's cos and sin
    q = np.array([0.05, theta, 0.4, -0.7])
    values = dict(zip(robot.joint_names, q, strict=True))
    p, R, J = pinocchio_frame(raw, raw.getFrameId("tool"), hand_configuration(raw, values))
    p_robot, R_robot = robot.frame_pose(q)
    np.testing.assert_allclose(p_robot, p, atol=1e-14)
    np.testing.assert_allclose(R_robot, R, atol=1e-14)
    np.testing.assert_allclose(robot.frame_jacobian(q), J, atol=1e-14)
    np.testing.assert_allclose(
        robot.frame_jacobian(q), finite_difference_jacobian(robot, q), atol=1e-8
    )
    # The angle comes back in (-π, π]: the same point of the circle.
    back = robot.from_configuration(robot.to_configuration(q))
    np.testing.assert_allclose(np.cos(back - q), 1.0, atol=1e-15)
    np.testing.assert_allclose(back[[0, 2, 3]], q[[0, 2, 3]], atol=0)


def test_continuous_joints_are_unbounded_and_their_velocity_from_the_urdf():
    robot = PinocchioRobot(PRC, "tool")
    np.testing.assert_array_equal(robot.bounds.position_min, [-0.2, -np.inf, -2.0, -2.5])
    np.testing.assert_array_equal(robot.bounds.position_max, [0.3, np.inf, 2.0, 2.5])
    np.testing.assert_array_equal(robot.bounds.velocity_max, [0.5, 2.0, 1.5, 1.5])
    assert np.isfinite(robot.bounds.mid_range).all()  # 0 for the unbounded turn: no NaN


def test_a_locked_continuous_joint_keeps_its_angle(rng):
    # The Kinova: its joints 1, 4 and 6 are continuous; locking joint 1 at 0.5 rad
    # wrote 0.5 into both its cos and its sin slot.
    path = robots_directory() / "kinova_description/robots/kinova.urdf"
    raw = pin.buildModelFromUrdf(str(path))
    robot = PinocchioRobot(path, "j2s6s200_end_effector", {"j2s6s200_joint_1": 0.5})
    assert robot.joint_types == ("revolute", "revolute", "continuous", "revolute", "continuous")
    frame = raw.getFrameId("j2s6s200_end_effector")
    for q in rng.uniform(-3.0, 3.0, (5, robot.n_joints)):
        q = np.clip(q, robot.bounds.position_min, robot.bounds.position_max)
        values = {"j2s6s200_joint_1": 0.5, **dict(zip(robot.joint_names, q, strict=True))}
        p, R, J = pinocchio_frame(raw, frame, hand_configuration(raw, values))
        np.testing.assert_allclose(robot.position(q), p, atol=1e-14)
        np.testing.assert_allclose(robot.frame_pose(q)[1], R, atol=1e-14)
        np.testing.assert_allclose(robot.frame_jacobian(q), J[:, 1:], atol=1e-14)


def test_a_locked_prismatic_joint_and_any_locked_continuous_angle():
    robot = PinocchioRobot(PRC, "tool", {"lift": 0.12, "turn": -2.5})
    raw = pin.buildModelFromUrdf(str(PRC))
    q = np.array([0.3, -0.9])
    values = {"lift": 0.12, "turn": -2.5, "shoulder": 0.3, "elbow": -0.9}
    p, _, J = pinocchio_frame(raw, raw.getFrameId("tool"), hand_configuration(raw, values))
    np.testing.assert_allclose(robot.position(q), p, atol=1e-14)
    np.testing.assert_allclose(robot.frame_jacobian(q), J[:, 2:], atol=1e-14)
    with pytest.raises(InvalidInputError, match=r"locked_joints.lift = 0.5 lies outside"):
        PinocchioRobot(PRC, "tool", {"lift": 0.5})


@pytest.mark.parametrize("path", [PRC, MIMIC])
def test_bias_acceleration_of_continuous_and_mimic_joints(path, rng):
    robot = PinocchioRobot(path, "tool")
    h = 1e-6
    for _ in range(4):
        q = np.clip(rng.uniform(-2.0, 2.0, robot.n_joints), *robot.bounds.of(0))
        qd = rng.uniform(-1.0, 1.0, robot.n_joints)
        reference = (robot.frame_jacobian(q + h * qd) - robot.frame_jacobian(q - h * qd)) @ qd
        np.testing.assert_allclose(
            robot.frame_bias_acceleration(q, qd), reference / (2 * h), atol=1e-7
        )


def test_mimic_joints_follow_their_law(rng):
    robot = PinocchioRobot(MIMIC, "tool")
    assert robot.joint_names == ("yaw", "shoulder", "elbow", "roll", "finger_a_joint")
    assert robot.mimic_joints == {
        "coupled": ("elbow", 0.5, 0.1),
        "finger_b_joint": ("finger_a_joint", -1.0, 0.0),
    }
    raw = pin.buildModelFromUrdf(str(MIMIC))  # every joint independent
    frame = raw.getFrameId("tool")
    column = {raw.names[j]: raw.idx_vs[j] for j in range(1, raw.njoints)}
    for q in rng.uniform(-1.0, 1.0, (5, 5)) * [2.0, 1.5, 1.0, 2.0, 0.02] + [0, 0, 0, 0, 0.02]:
        values = dict(zip(robot.joint_names, q, strict=True))
        values["coupled"] = 0.5 * values["elbow"] + 0.1
        values["finger_b_joint"] = -values["finger_a_joint"]
        p, R, J = pinocchio_frame(raw, frame, hand_configuration(raw, values))
        # The chain rule: the master's column carries the mimic's, times the multiplier.
        expected = J[:, [column[name] for name in robot.joint_names]]
        expected[:, 2] += 0.5 * J[:, column["coupled"]]
        np.testing.assert_allclose(robot.position(q), p, atol=1e-14)
        np.testing.assert_allclose(robot.frame_pose(q)[1], R, atol=1e-14)
        np.testing.assert_allclose(robot.frame_jacobian(q), expected, atol=1e-14)
        np.testing.assert_allclose(
            robot.frame_jacobian(q), finite_difference_jacobian(robot, q), atol=1e-8
        )


def test_a_mimic_joints_limits_bound_its_master():
    robot = PinocchioRobot(MIMIC, "tool")
    # coupled = 0.5 elbow + 0.1 in [-0.5, 0.6]: elbow in [-1.2, 1.0] (its own: [-2, 2]);
    # |coupled'| <= 0.5: |elbow'| <= 1.0 (its own: 1.5). finger_b = -finger_a changes nothing.
    np.testing.assert_allclose(robot.bounds.position_min, [-2.8, -2.0, -1.2, -3.0, 0.0])
    np.testing.assert_allclose(robot.bounds.position_max, [2.8, 2.0, 1.0, 3.0, 0.04])
    np.testing.assert_allclose(robot.bounds.velocity_max, [1.5, 1.5, 1.0, 2.0, 0.1])


def test_locking_a_master_locks_its_mimic_joints():
    raw = pin.buildModelFromUrdf(str(MIMIC))
    robot = PinocchioRobot(MIMIC, "tool", {"elbow": 0.4, "finger_a_joint": 0.01})
    assert robot.joint_names == ("yaw", "shoulder", "roll")
    assert robot.mimic_joints == {}
    q = np.array([0.3, -0.2, 1.1])
    values = {"yaw": 0.3, "shoulder": -0.2, "roll": 1.1, "elbow": 0.4, "coupled": 0.3}
    values |= {"finger_a_joint": 0.01, "finger_b_joint": -0.01}
    p, _, J = pinocchio_frame(raw, raw.getFrameId("tool"), hand_configuration(raw, values))
    np.testing.assert_allclose(robot.position(q), p, atol=1e-14)
    np.testing.assert_allclose(robot.frame_jacobian(q), J[:, [0, 1, 4]], atol=1e-14)
    # A mimic position given with its master's is accepted when it obeys the law.
    PinocchioRobot(MIMIC, "tool", {"elbow": 0.4, "coupled": 0.3})


def test_a_mimic_joint_cannot_be_locked_alone():
    with pytest.raises(
        RobotModelError,
        match=r"locked joint 'coupled' mimics 'elbow' \(coupled = 0.5 · elbow \+ 0.1\): lock "
        r"'elbow' instead",
    ):
        PinocchioRobot(MIMIC, "tool", ["coupled"])
    with pytest.raises(
        InvalidInputError,
        match=r"locked_joints.coupled = 0.2 breaks the mimic law coupled = 0.5 · elbow \+ 0.1 "
        r"= 0.3",
    ):
        PinocchioRobot(MIMIC, "tool", {"elbow": 0.4, "coupled": 0.2})


def test_without_pinocchios_mimic_models_free_mimic_joints_are_refused(monkeypatch):
    # A Pinocchio before 3.4 has no mimic argument: the mimic joints must be locked with
    # their masters, at the law's position.
    build = pin.buildModelFromUrdf

    def old_build(path, *args, **kwargs):
        if "mimic" in kwargs:
            raise TypeError("buildModelFromUrdf() got an unexpected keyword argument 'mimic'")
        return build(path, *args)

    monkeypatch.setattr(pin, "buildModelFromUrdf", old_build)
    with pytest.raises(
        RobotModelError,
        match=r"cannot build the mimic joints \['coupled', 'finger_b_joint'\] .*TypeError.*lock "
        r"them with their masters \['elbow', 'finger_a_joint'\]",
    ):
        PinocchioRobot(MIMIC, "tool")
    robot = PinocchioRobot(MIMIC, "tool", {"elbow": 0.4, "finger_a_joint": 0.01})
    monkeypatch.undo()
    native = PinocchioRobot(MIMIC, "tool", {"elbow": 0.4, "finger_a_joint": 0.01})
    q = np.array([0.3, -0.2, 1.1])
    np.testing.assert_allclose(robot.position(q), native.position(q), atol=1e-14)


def test_an_ambiguous_frame_name_lists_the_matches():
    path = robots_directory() / "z1_description/urdf/z1.urdf"
    with pytest.raises(
        RobotModelError,
        match=r"end_effector frame 'gripperStator' is ambiguous .*2 frames have that name "
        r"\(fixed_joint frame on joint 'joint6'; body frame on joint 'joint6'\); choose one "
        r"with frame_type = 'body' or 'fixed_joint'",
    ):
        PinocchioRobot(path, "gripperStator")
    raw = pin.buildModelFromUrdf(str(path))
    body = next(
        i for i, f in enumerate(raw.frames) if f.name == "gripperStator" and f.type == pin.BODY
    )
    robot = PinocchioRobot(path, "gripperStator", frame_type="body")
    q = np.array([0.2, 0.5, -0.8, 0.3, 0.4, -0.6, 0.1])
    p, R, J = pinocchio_frame(raw, body, q)
    np.testing.assert_allclose(robot.frame_pose(q)[1], R, atol=1e-14)
    np.testing.assert_allclose(robot.frame_pose(q)[0], p, atol=1e-14)
    np.testing.assert_allclose(robot.frame_jacobian(q), J, atol=1e-14)
    assert robot.frame_name == "gripperStator@body"  # unique, for pink's lookup by name
    assert robot.model.getFrameId(robot.frame_name) == robot.frame_id
    with pytest.raises(InvalidInputError, match=r"frame_type must be one of body, joint, "):
        PinocchioRobot(path, "gripperStator", frame_type="link")
    with pytest.raises(RobotModelError, match=r"'link06' of type 'joint' is not in .*body frame"):
        PinocchioRobot(path, "link06", frame_type="joint")


def test_a_tool_offset_moves_the_task_frame(rng):
    offset, rpy = np.array([0.01, -0.02, 0.1]), np.array([0.1, -0.2, 0.3])
    robot = PinocchioRobot.from_model("ur5", tool_offset=offset, tool_rpy=rpy)
    plain = PinocchioRobot.from_model("ur5")
    assert robot.frame_name == "tool0_tool"
    # Pinocchio's own model with the frame added by hand.
    raw = pin.buildModelFromUrdf(str(model_urdf("ur5")))
    parent = raw.frames[raw.getFrameId("tool0")]
    tcp = pin.SE3(Rotation.from_euler("xyz", rpy).as_matrix(), offset)
    frame = raw.addFrame(
        pin.Frame("tcp", parent.parentJoint, parent.placement * tcp, pin.FrameType.OP_FRAME)
    )
    for q in random_configurations(robot, rng, 5):
        p, R, J = pinocchio_frame(raw, frame, q)
        np.testing.assert_allclose(robot.frame_pose(q)[0], p, atol=1e-14)
        np.testing.assert_allclose(robot.frame_pose(q)[1], R, atol=1e-14)
        np.testing.assert_allclose(robot.frame_jacobian(q), J, atol=1e-14)
        # The rigid transport of the flange's pose and velocity: p + R r, v - [R r]× ω.
        p0, R0 = plain.frame_pose(q)
        r = R0 @ offset
        np.testing.assert_allclose(robot.position(q), p0 + r, atol=1e-14)
        J0 = plain.frame_jacobian(q)
        np.testing.assert_allclose(
            robot.position_jacobian(q), J0[:3] - np.cross(r, J0[3:], axis=0), atol=1e-14
        )
    with pytest.raises(InvalidInputError, match=r"tool_offset must have shape \(3,\)"):
        PinocchioRobot.from_model("ur5", tool_offset=[0.0, 0.1])


def test_active_joints_lock_the_others():
    baxter = PinocchioRobot.from_model("baxter")  # the right arm's seven joints
    assert baxter.joint_names == tuple(
        f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    )
    arm = PinocchioRobot(PRC, "tool", active_joints=["shoulder", "elbow"])
    locked = PinocchioRobot(PRC, "tool", ["lift", "turn"])
    assert arm.joint_names == locked.joint_names == ("shoulder", "elbow")
    np.testing.assert_array_equal(arm.position([0.2, 0.3]), locked.position([0.2, 0.3]))
    with pytest.raises(RobotModelError, match=r"active joints \['wrist'\] are not in the model"):
        PinocchioRobot(PRC, "tool", active_joints=["elbow", "wrist"])
    with pytest.raises(InvalidInputError, match="give either active_joints or locked_joints"):
        PinocchioRobot(PRC, "tool", ["lift"], active_joints=["elbow"])
    with pytest.raises(InvalidInputError, match="active_joints is empty"):
        PinocchioRobot(PRC, "tool", active_joints=[])


def test_every_shipped_urdf_has_a_model_name():
    names = model_names()
    root = robots_directory()
    files = {model_urdf(name).resolve() for name in names}
    unnamed = [path for path in root.glob("*/*/*.urdf") if path.resolve() not in files]
    # A file whose name a loader name takes (iris.urdf: "iris" is iris_simple.urdf) is
    # reached by its path under the robots folder.
    assert sorted(path.name for path in unnamed) == ["iris.urdf", "ur3.urdf"]
    for path in unnamed:
        relative = path.relative_to(root).as_posix()
        assert model_urdf(relative).resolve() == path.resolve()
    for name, path in {"ur10": "ur10_robot.urdf", "talos_arm": "talos_left_arm.urdf"}.items():
        assert model_urdf(name).name == path
    assert {"xarm7", "z1", "so101", "kinova", "tiago", "baxter"} <= set(names)
    with pytest.raises(RobotModelError, match=r"model 'go2' has no default end-effector frame"):
        PinocchioRobot.from_model("go2")


def test_ik_accepts_a_reached_pose_within_the_start_tolerance():
    # Near the UR10's wrist singularity Gauss-Newton stalls at 1.65e-9 m/rad: a 1e-10
    # tolerance refused this reachable pose, which the controllers' 1e-3 start check accepts.
    robot = PinocchioRobot.from_model("ur10")
    q = np.array([-0.030034119793573066, 0.08849080369009377, 0.12647573592468275])
    q = np.concatenate((q, [0.19279547417156317, 1e-07, -0.25874979009257404]))
    p, R = robot.frame_pose(q)
    with pytest.raises(WorkspaceError, match=r"smallest remaining error 1.6\de-09, tol"):
        robot.inverse_kinematics(p, R, tolerance=1e-10, restarts=2)
    found = robot.inverse_kinematics(p, R, restarts=2)
    p_found, R_found = robot.frame_pose(found)
    assert np.linalg.norm(p_found - p) < 1e-8
    assert np.linalg.norm(pin.log3(R_found @ R.T)) < 1e-8


def test_a_single_joint_robot_has_a_one_column_jacobian():
    # eigenpy hands a 6×1 Jacobian back as a vector: the shapes stay (..., 6, 1).
    robot = PinocchioRobot(PRC, "tool", active_joints=["elbow"])
    q = np.array([0.3])
    assert robot.frame_jacobian(q).shape == (6, 1)
    assert robot.position_and_jacobian(np.zeros((2, 1)))[1].shape == (2, 3, 1)
    np.testing.assert_allclose(
        robot.frame_jacobian(q), finite_difference_jacobian(robot, q), atol=1e-8
    )


@pytest.mark.parametrize(
    ("name", "n_joints"),
    [
        ("panda", 7),
        ("ur3", 6),
        ("ur10", 6),
        ("z1", 6),
        ("xarm7", 7),
        ("kinova", 6),
        ("so101", 5),
        ("talos_arm", 6),
        ("baxter", 7),
        ("tiago", 8),
        ("tiago_no_hand", 8),
    ],
)
def test_every_model_with_defaults_loads_them(name, n_joints):
    robot = PinocchioRobot.from_model(name)
    assert robot.n_joints == n_joints
    info = MODELS[name]
    assert robot.end_effector == info.end_effector
    assert set(info.active_joints) <= set(robot.joint_names)
    assert not set(info.locked_joints) & set(robot.joint_names)


def test_an_unknown_frame_of_a_big_model_lists_its_links():
    with pytest.raises(
        RobotModelError, match=r"available links \(body frames\): base_footprint, "
    ) as caught:
        PinocchioRobot.from_model("tiago", "hand")
    message = str(caught.value)
    assert "arm_tool_link" in message
    assert "arm_tool_joint" not in message  # joint frames left out: links only
    assert "`predik robot " in message
