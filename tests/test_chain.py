"""The batched joint chain against Pinocchio's ``computeJointJacobians``, joint by joint."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from predik import compiled  # noqa: E402
from predik.exceptions import RobotModelError  # noqa: E402
from predik.robots.chain import JointChain  # noqa: E402
from predik.robots.pinocchio import PinocchioRobot  # noqa: E402

DATA = Path(__file__).parent / "data"


def _pinocchio_configuration(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration of angles q: (cos, sin) for the unbounded (RUB) joints."""
    configuration = np.empty(model.nq)
    for j in range(1, model.njoints):
        start, column = model.joints[j].idx_q, model.joints[j].idx_v
        if model.joints[j].nq == 2:
            configuration[start : start + 2] = np.cos(q[column]), np.sin(q[column])
        else:
            configuration[start] = q[column]
    return configuration


def _assert_matches_pinocchio(model, configurations: np.ndarray) -> None:
    """Both paths of the frames (compiled where numba is installed, NumPy) and the joints'
    world axes and origins (the compiled kernel's inputs) against Pinocchio."""
    kernels = [False, True] if compiled.AVAILABLE else [False]
    for kernel in kernels:
        chain = JointChain(model, compiled=kernel)
        assert chain.compiled == kernel
        frames = chain.frames(configurations)
        jacobians = chain.world_jacobians(frames)
        axes, origins = chain.motions(frames)
        data = model.createData()
        for q, placed, jacobian, turns, about in zip(
            configurations, frames, jacobians, axes, origins, strict=True
        ):
            pin.computeJointJacobians(model, data, _pinocchio_configuration(model, q))
            expected = np.array([data.oMi[j].homogeneous for j in range(model.njoints)])
            np.testing.assert_allclose(placed, expected, atol=1e-13)
            np.testing.assert_allclose(jacobian, data.J, atol=1e-13)
            for j in range(1, model.njoints):
                # data.J's column: (v, ω) of the joint's unit motion at the world origin;
                # a revolute joint's ω is its axis, and v = o × ω places it at its origin.
                column = model.joints[j].idx_v
                v, w = data.J[:3, column], data.J[3:, column]
                if chain.revolute[column]:
                    np.testing.assert_allclose(turns[column], w, atol=1e-13)
                    np.testing.assert_allclose(v, np.cross(about[column], w), atol=1e-12)
                    np.testing.assert_allclose(about[column], data.oMi[j].translation)
                else:
                    np.testing.assert_allclose(turns[column], v, atol=1e-13)
                    np.testing.assert_allclose(w, 0.0, atol=1e-13)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_the_chain_equals_pinocchio_on_shipped_robots(name: str) -> None:
    """Every joint's placement and the world Jacobian at random configurations, batched."""
    robot = PinocchioRobot.from_model(name)
    rng = np.random.default_rng(7)
    _assert_matches_pinocchio(robot.model, rng.uniform(-3.0, 3.0, size=(9, robot.n_joints)))


def test_the_chain_equals_pinocchio_with_prismatic_and_continuous_joints() -> None:
    """prc_arm: a prismatic lift, a continuous turn, two revolute joints."""
    robot = PinocchioRobot(DATA / "prc_arm.urdf", "tool")
    rng = np.random.default_rng(8)
    configurations = rng.uniform(-3.0, 3.0, size=(6, robot.n_joints))
    _assert_matches_pinocchio(robot.model, configurations)
    # the continuous joint's angle beyond ±π: the same placements as its wrapped angle
    chain = JointChain(robot.model)
    turned = configurations.copy()
    turned[:, 1] += 2.0 * np.pi
    np.testing.assert_allclose(chain.frames(turned), chain.frames(configurations), atol=1e-12)


def test_the_chain_equals_pinocchio_on_a_tree_with_unaligned_axes() -> None:
    """Two branches from one joint, axes neither x, y nor z, one of them prismatic."""
    model = pin.Model()
    rng = np.random.default_rng(9)

    def placement() -> object:
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))

    def axis() -> np.ndarray:
        a = rng.normal(size=3)
        return a / np.linalg.norm(a)

    root = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis()), placement(), "root")
    left = model.addJoint(root, pin.JointModelRY(), placement(), "left")
    model.addJoint(left, pin.JointModelPrismaticUnaligned(axis()), placement(), "slide")
    right = model.addJoint(root, pin.JointModelRUBX(), placement(), "right")
    model.addJoint(right, pin.JointModelRevoluteUnaligned(axis()), placement(), "tip")
    _assert_matches_pinocchio(model, rng.uniform(-3.0, 3.0, size=(5, model.nv)))


def test_a_mimic_joint_is_refused_with_its_name() -> None:
    robot = PinocchioRobot(DATA / "mimic_arm.urdf", "tool")
    with pytest.raises(RobotModelError, match="not a single-axis joint of its own"):
        JointChain(robot.model)


@pytest.mark.parametrize("shapes", ["capsules", "meshes"])
def test_urdf_bodies_give_the_same_numbers_batched_and_one_by_one(shapes: str) -> None:
    """From BATCHED_FROM configurations on the bodies use the chain: their placements, axes
    and Jacobians equal those of Pinocchio, configuration by configuration."""
    pytest.importorskip("coal")
    from predik.collision.urdf import BATCHED_FROM, UrdfBodies

    bodies = UrdfBodies(PinocchioRobot.from_model("panda"), shapes=shapes)
    rng = np.random.default_rng(10)
    configurations = rng.uniform(-2.0, 2.0, size=(BATCHED_FROM + 2, bodies.n_joints))
    count = len(bodies.names)
    index = np.arange(count)
    points = rng.normal(size=(len(configurations), count, 3))
    normals = points / np.linalg.norm(points, axis=-1, keepdims=True)
    batched = (
        bodies.placements(configurations),
        bodies.point_jacobians(configurations, index, points),
        bodies.normal_jacobians(configurations, index, points, normals),
    )
    for i, q in enumerate(configurations):
        single = q[None]
        rotations, positions = bodies.placements(single)
        np.testing.assert_allclose(batched[0][0][i], rotations[0], atol=1e-13)
        np.testing.assert_allclose(batched[0][1][i], positions[0], atol=1e-13)
        jacobians = bodies.point_jacobians(single, index, points[i : i + 1])
        np.testing.assert_allclose(batched[1][i], jacobians[0], atol=1e-13)
        rows = bodies.normal_jacobians(single, index, points[i : i + 1], normals[i : i + 1])
        np.testing.assert_allclose(batched[2][i], rows[0], atol=1e-13)
        if shapes == "capsules":
            start, end = bodies.axes(single)
            np.testing.assert_allclose(bodies.axes(configurations)[0][i], start[0], atol=1e-13)
            np.testing.assert_allclose(bodies.axes(configurations)[1][i], end[0], atol=1e-13)
