"""SO(3) maps, orientation references and PoseTask vs scipy's Rotation and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from predik.exceptions import InvalidInputError, WorkspaceError
from predik.tasks import CartesianReference, Circle, Line, Quintic, Trapezoidal
from predik.tasks.orientation import (
    FixedOrientation,
    SlerpOrientation,
    as_rotation,
    so3_exp,
    so3_log,
)


def random_rotvecs(rng: np.random.Generator, count: int, angles=None) -> np.ndarray:
    axes = rng.standard_normal((count, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    if angles is None:
        angles = rng.uniform(0.0, np.pi, count)
    return axes * np.asarray(angles)[:, None]


@pytest.mark.parametrize("angles", [None, [0.0, 1e-12, 1e-7, 1e-3], [1.6, 3.0, np.pi - 1e-9]])
def test_so3_exp_and_log_match_scipy(rng, angles):
    w = random_rotvecs(rng, 40 if angles is None else len(angles), angles)
    R = Rotation.from_rotvec(w).as_matrix()
    np.testing.assert_allclose(so3_exp(w), R, atol=1e-14)
    np.testing.assert_allclose(so3_log(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-9)
    np.testing.assert_allclose(so3_log(so3_exp(w)), w, atol=1e-9)


def test_so3_log_at_exactly_pi_is_a_rotation_by_pi(rng):
    axis = random_rotvecs(rng, 1, [1.0])[0]
    R = Rotation.from_rotvec(np.pi * axis).as_matrix()
    w = so3_log(R)
    assert np.linalg.norm(w) == pytest.approx(np.pi)
    np.testing.assert_allclose(Rotation.from_rotvec(w).as_matrix(), R, atol=1e-12)


def test_as_rotation_rejects_non_rotations():
    with pytest.raises(InvalidInputError, match=r"rotation must be a rotation matrix"):
        as_rotation("rotation", np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InvalidInputError, match=r"rotation must have shape \(3, 3\), got \(2, 2\)"):
        as_rotation("rotation", np.eye(2))


def test_fixed_orientation_is_constant(rng):
    R = Rotation.from_rotvec(random_rotvecs(rng, 1)[0]).as_matrix()
    reference = FixedOrientation(R)
    R_t, w, alpha = reference.evaluate(np.linspace(0.0, 2.0, 5))
    np.testing.assert_allclose(R_t, np.broadcast_to(R, (5, 3, 3)), atol=1e-15)
    assert not w.any()
    assert not alpha.any()


def test_slerp_matches_scipy_and_its_angular_velocity_is_the_derivative(rng):
    R0, R1 = Rotation.from_rotvec(random_rotvecs(rng, 2, [0.7, 2.0])).as_matrix()
    timing = Quintic(2.0)
    reference = SlerpOrientation(R0, R1, timing)
    t = np.linspace(0.05, 1.95, 9)
    R, w, alpha = reference.evaluate(t)
    # scipy's Slerp between the same two keys, at the same progress.
    s = timing(t)[0]
    expected = Slerp([0.0, 1.0], Rotation.from_matrix([R0, R1]))(s).as_matrix()
    np.testing.assert_allclose(R, expected, atol=1e-12)
    h = 1e-5
    R_plus, w_plus, _ = reference.evaluate(t + h)
    R_minus, w_minus, _ = reference.evaluate(t - h)
    rates = Rotation.from_matrix(R_plus @ np.swapaxes(R_minus, 1, 2)).as_rotvec() / (2 * h)
    np.testing.assert_allclose(w, rates, atol=1e-8)
    np.testing.assert_allclose(alpha, (w_plus - w_minus) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(reference.evaluate(0.0)[0], R0, atol=1e-14)
    np.testing.assert_allclose(reference.evaluate(2.0)[0], R1, atol=1e-12)


def test_slerp_rejects_a_half_turn():
    with pytest.raises(InvalidInputError, match="less than π rad"):
        SlerpOrientation(np.eye(3), np.diag([1.0, -1.0, -1.0]), Quintic(1.0))


# --- PoseTask on a Pinocchio robot -----------------------------------------------------------


@pytest.fixture(scope="module")
def panda():
    pytest.importorskip("pinocchio")
    from predik.robots.pinocchio import PinocchioRobot

    return PinocchioRobot.from_model("panda")


HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


def pose_task(panda, orientation, **kwargs):
    from predik.tasks.pose import PoseTask

    p0 = panda.position(HOME)
    line = Line(p0, p0 + np.array([0.0, 0.1, -0.1]))
    return PoseTask(panda, CartesianReference(line, Trapezoidal(1.0, 0.25)), orientation, **kwargs)


@pytest.mark.robots
def test_pose_error_is_the_world_rotation_vector(panda, rng):
    R = panda.frame_pose(HOME)[1]
    w = np.array([0.02, -0.05, 0.03])
    task = pose_task(panda, Rotation.from_rotvec(w).as_matrix() @ R)
    error = task.error(HOME, 0.0)
    np.testing.assert_allclose(error[:3], 0.0, atol=1e-15)
    np.testing.assert_allclose(error[3:], w, atol=1e-14)
    assert task.position_rows == (0, 1, 2)
    assert task.orientation_rows == (3, 4, 5)
    # check_initial_error measures the same error.
    from predik.tasks.task import check_initial_error

    with pytest.raises(WorkspaceError, match="misses the task's start"):
        check_initial_error(task, HOME)


@pytest.mark.robots
def test_pose_jacobian_is_minus_the_error_rate(panda, rng):
    task = pose_task(panda, panda.frame_pose(HOME)[1])
    h = 1e-6
    for _ in range(5):
        q = HOME + 0.3 * rng.standard_normal(7)
        # Orientation reference at the current one: e_ω = 0, where ė_ω = -J_ω q̇ exactly (the
        # position error is affine in p, so ė_p = -J_v q̇ anywhere).
        task_here = pose_task(panda, panda.frame_pose(q)[1])
        v = rng.standard_normal(7)
        e_plus = task_here.error(q + h * v, 0.0)
        e_minus = task_here.error(q - h * v, 0.0)
        rate = (e_plus - e_minus) / (2 * h)
        np.testing.assert_allclose(rate, -task_here.jacobian(q) @ v, atol=1e-7)
    assert task.jacobian(np.stack([HOME, HOME])).shape == (2, 6, 7)


@pytest.mark.robots
def test_pose_references_and_bias(panda, rng):
    R0 = panda.frame_pose(HOME)[1]
    R1 = Rotation.from_rotvec([0.0, 0.0, 0.5]).as_matrix() @ R0
    task = pose_task(panda, SlerpOrientation(R0, R1, Quintic(1.0)))
    t = np.array([0.1, 0.5])
    v = task.desired_velocity(t)
    a = task.desired_acceleration(t)
    np.testing.assert_allclose(v[:, :3], task.position.evaluate(t)[1])
    np.testing.assert_allclose(v[:, 3:], task.orientation.evaluate(t)[1])
    np.testing.assert_allclose(a[:, 3:], task.orientation.evaluate(t)[2])
    qd = rng.standard_normal(7)
    np.testing.assert_allclose(
        task.bias_acceleration(HOME, qd), panda.frame_bias_acceleration(HOME, qd)
    )
    assert task.duration == 1.0


@pytest.mark.robots
def test_axis_selection_keeps_rows(panda):
    task = pose_task(panda, panda.frame_pose(HOME)[1], axes="xz", rotation_axes="z")
    full = pose_task(panda, panda.frame_pose(HOME)[1])
    assert task.dim == 3
    assert task.position_rows == (0, 1)
    assert task.orientation_rows == (2,)
    np.testing.assert_array_equal(task.jacobian(HOME), full.jacobian(HOME)[[0, 2, 5]])
    np.testing.assert_array_equal(task.error(HOME, 0.3), full.error(HOME, 0.3)[[0, 2, 5]])
    position_only = pose_task(panda, np.eye(3), rotation_axes="")
    assert position_only.dim == 3
    assert position_only.orientation_rows == ()
    with pytest.raises(InvalidInputError, match="must not both be empty"):
        pose_task(panda, np.eye(3), axes="", rotation_axes="")
    with pytest.raises(InvalidInputError, match=r"rotation_axes must be distinct letters"):
        pose_task(panda, np.eye(3), rotation_axes="xx")


@pytest.mark.robots
def test_pose_task_input_checks(panda):
    from predik.robots.planar import PlanarArm
    from predik.tasks.pose import PoseTask

    reference = CartesianReference(Line([0.3, 0.0, 0.5], [0.3, 0.1, 0.5]), Quintic(1.0))
    with pytest.raises(InvalidInputError, match="robot must give frame poses"):
        PoseTask(PlanarArm([1.0, 1.0]), reference, np.eye(3))
    planar = CartesianReference(Circle([0.0, 0.0], 0.1), Quintic(1.0))
    with pytest.raises(InvalidInputError, match="position must be a 3-D reference"):
        PoseTask(panda, planar, np.eye(3))
    far = CartesianReference(Line([0.3, 0.0, 0.5], [3.0, 0.0, 0.5]), Quintic(1.0))
    with pytest.raises(WorkspaceError, match="leaves the workspace"):
        PoseTask(panda, far, np.eye(3)).check_workspace()
