"""How a robot is drawn: its parts as MeshCat objects, and where each part is at each sample.

A :class:`Drawing` is a tuple of :class:`Part` (a MeshCat object and the fixed transform that
places it in its part's frame) and :meth:`Drawing.poses`, the world pose of every part's frame
for a batch of configurations. Three kinds:

- a URDF robot (:class:`~predik.robots.pinocchio.PinocchioRobot`): the URDF's visual meshes
  (COLLADA, STL or OBJ, inlined into the page; COLLADA keeps its materials) or its collision
  meshes, and its primitive shapes (box, cylinder, sphere), posed by Pinocchio;
- any robot with ``joint_positions(q)`` (the planar arm): a cylinder per link between
  consecutive joints, a sphere per joint;
- any other :class:`~predik.robots.base.Robot`: a sphere at the end effector.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InvalidInputError
from ..robots.base import Robot
from ..validation import FloatArray
from .shapes import Box, Cylinder, MeshFileObject, MeshMaterial, SceneObject, Sphere

LINK_RADIUS = 0.03  # [m] of a planar arm's unit link; scaled with the arm's size
DEFAULT_COLOR = 0xE07B00  # the planar arm's links: orange, distinct from the grey background


@dataclass(frozen=True)
class Part:
    """One rigid part of a drawing.

    Attributes:
        name: Its name in the scene tree (unique within the drawing).
        shape: The MeshCat object.
        offset: Transform of the object in the part's frame, ``(4, 4)`` (mesh scale, a
            cylinder's axis).
    """

    name: str
    shape: SceneObject
    offset: FloatArray


@dataclass(frozen=True)
class Drawing:
    """A robot's parts and their poses.

    Attributes:
        parts: The parts.
        pose_function: ``poses(q)``: configurations ``(F, n)`` to world poses ``(F, P, 4, 4)``
            of the P parts' frames.
        spatial: Whether the robot moves in 3-D (False: a planar arm in the x-y plane).
    """

    parts: tuple[Part, ...]
    pose_function: Callable[[FloatArray], FloatArray]
    spatial: bool

    def poses(self, q: FloatArray) -> FloatArray:
        """World poses of the parts' frames, ``(F, P, 4, 4)``, for configurations ``(F, n)``."""
        return self.pose_function(np.atleast_2d(np.asarray(q, dtype=float)))


def robot_drawing(robot: Robot, meshes: str = "visual", color: int | None = None) -> Drawing:
    """The drawing of ``robot`` (see the module docstring for the kinds).

    Args:
        robot: Any robot of predik.
        meshes: For a URDF robot, ``"visual"`` or ``"collision"`` meshes (the collision ones
            are coarse and small: a comparison page draws one robot per controller with them).
        color: RGB colour (``0xRRGGBB``) of every part; None: the meshes' own materials (URDF
            visual meshes) or orange.

    Raises:
        InvalidInputError: If ``meshes`` is neither ``"visual"`` nor ``"collision"``.
    """
    if meshes not in ("visual", "collision"):
        raise InvalidInputError(f'meshes must be "visual" or "collision", got {meshes!r}')
    module = sys.modules.get("predik.robots.pinocchio")  # imported only if a URDF robot exists
    if module is not None and isinstance(robot, module.PinocchioRobot):
        from .urdf import urdf_drawing  # imports Pinocchio

        return urdf_drawing(robot, meshes, color)
    if callable(getattr(robot, "joint_positions", None)):
        return _stick_drawing(robot, DEFAULT_COLOR if color is None else color)
    return _point_drawing(robot, DEFAULT_COLOR if color is None else color)


def points_3d(points: FloatArray) -> FloatArray:
    """Positions ``(..., 2)`` or ``(..., 3)`` as 3-D points (a plane's z = 0)."""
    points = np.asarray(points, dtype=float)
    if points.shape[-1] == 3:
        return points
    return np.concatenate((points, np.zeros((*points.shape[:-1], 1))), axis=-1)


def _stick_drawing(robot: Any, color: int) -> Drawing:
    """Cylinders between consecutive ``joint_positions``, spheres at the joints."""
    q0 = np.zeros(robot.n_joints)
    chain = points_3d(robot.joint_positions(q0))  # (m, 3): base, joints, end effector
    lengths = np.linalg.norm(np.diff(chain, axis=0), axis=-1)
    radius = LINK_RADIUS * max(float(lengths.mean()), 1e-3)
    material = MeshMaterial(color)
    joint_material = MeshMaterial(0x333333)
    parts = [Part("base", Box([4 * radius, 4 * radius, 2 * radius], material), np.eye(4))]
    # A MeshCat cylinder stands along its y axis: turn it onto the part frame's z axis.
    upright = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    for i, length in enumerate(lengths):
        parts.append(Part(f"link{i + 1}", Cylinder(float(length), radius, material), upright))
    for i in range(len(lengths)):
        parts.append(Part(f"joint{i + 1}", Sphere(1.4 * radius, joint_material), np.eye(4)))
    parts.append(Part("end_effector", Sphere(1.2 * radius, joint_material), np.eye(4)))
    n_links = len(lengths)

    def poses(q: FloatArray) -> FloatArray:
        points = points_3d(robot.joint_positions(q))  # (F, m, 3)
        frames = q.shape[0]
        out = np.tile(np.eye(4), (frames, len(parts), 1, 1))
        out[:, 0, :3, 3] = points[:, 0]
        start, end = points[:, :-1], points[:, 1:]
        out[:, 1 : 1 + n_links, :3, :3] = _rotations_to(end - start)
        out[:, 1 : 1 + n_links, :3, 3] = 0.5 * (start + end)
        out[:, 1 + n_links : 1 + 2 * n_links, :3, 3] = points[:, :-1]
        out[:, -1, :3, 3] = points[:, -1]
        return out

    spatial = int(getattr(robot, "position_dim", 3)) == 3
    return Drawing(tuple(parts), poses, spatial)


def _point_drawing(robot: Robot, color: int) -> Drawing:
    """A sphere at the end effector (a robot that tells nothing more of its shape)."""
    reach = float(np.linalg.norm(robot.position(np.zeros(robot.n_joints))))
    part = Part("end_effector", Sphere(max(0.03 * reach, 0.01), MeshMaterial(color)), np.eye(4))

    def poses(q: FloatArray) -> FloatArray:
        out = np.tile(np.eye(4), (q.shape[0], 1, 1, 1))
        out[:, 0, :3, 3] = points_3d(robot.position(q))
        return out

    return Drawing((part,), poses, robot.position_dim == 3)


def _rotations_to(directions: FloatArray) -> FloatArray:
    """Rotations ``(..., 3, 3)`` that turn the z axis onto each direction ``(..., 3)``.

    Rodrigues' formula about z × d; a direction along −z gets the half turn about x.
    """
    d = directions / np.maximum(np.linalg.norm(directions, axis=-1, keepdims=True), 1e-12)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    # R = I + [v]× + [v]×² / (1 + c), v = z × d = (−y, x, 0), c = z · d
    c = z
    k = 1.0 / np.maximum(1.0 + c, 1e-12)
    R = np.empty((*d.shape[:-1], 3, 3))
    R[..., 0, 0] = 1.0 - k * x * x
    R[..., 0, 1] = -k * x * y
    R[..., 0, 2] = x
    R[..., 1, 0] = -k * x * y
    R[..., 1, 1] = 1.0 - k * y * y
    R[..., 1, 2] = y
    R[..., 2, 0] = -x
    R[..., 2, 1] = -y
    R[..., 2, 2] = c
    flipped = c < -1.0 + 1e-9
    R[flipped] = np.diag([1.0, -1.0, -1.0])
    return R


def mesh_part(name: str, path: Path, scale: FloatArray, color: int | None) -> Part:
    """A part drawn by a mesh file (its bytes inlined), scaled by ``scale`` ``(3,)``."""
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in ("dae", "stl", "obj"):
        raise InvalidInputError(
            f"mesh {str(path)!r}: MeshCat draws .dae, .stl and .obj meshes, not .{suffix}"
        )
    offset = np.diag([*np.asarray(scale, dtype=float), 1.0])
    return Part(name, MeshFileObject(path.read_bytes(), suffix, color), offset)
