r"""The robot's collision bodies: their coal geometries, placements and point Jacobians.

A distance d(q) between a robot body and another object changes with q through the body's
witness point p: :math:`\nabla d = -J_p(q)^T n` with n the unit normal from the body to the
other object (and :math:`J_{p_2}^T n - J_{p_1}^T n` between two robot bodies), which is what
:class:`CollisionBodies` must give.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike

from .. import compiled as _compiled
from ..exceptions import InvalidInputError
from ..robots.planar import PlanarArm
from ..validation import FloatArray

IntArray = npt.NDArray[np.int_]

_Z = np.array([0.0, 0.0, 1.0])  # a planar arm's joint axis


@runtime_checkable
class CollisionBodies(Protocol):
    """What a scene needs of the robot.

    Attributes:
        n_joints: n.
        names: One name per body.
        self_pairs: Pairs ``(i, j)`` of bodies that may collide with each other.
    """

    n_joints: int
    names: tuple[str, ...]
    self_pairs: tuple[tuple[int, int], ...]

    def geometries(self) -> list[Any]:
        """One coal geometry per body, in the body's frame (fixed over a run)."""
        ...

    def placements(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The B bodies' frames at configurations q ``(..., n)``.

        Returns rotations ``(..., B, 3, 3)`` and positions ``(..., B, 3)``.
        """
        ...

    def point_jacobian(self, q: FloatArray, body: int, point: FloatArray) -> FloatArray:
        """∂p/∂q of a point rigidly attached to ``body``, at ``point`` [m] when at q, ``(3, n)``."""
        ...

    def point_jacobians(self, q: FloatArray, bodies: IntArray, points: FloatArray) -> FloatArray:
        """:meth:`point_jacobian` batched, ``(m, P, 3, n)``.

        Args:
            q: Configurations ``(m, n)``.
            bodies: Body indices ``(m, P)``, or ``(P,)``: the same for every configuration.
            points: World points [m] ``(m, P, 3)``, each attached to its body.
        """
        ...


class PlanarLinks:
    """The links of a planar arm as capsules (in the plane z = 0), joint to joint.

    Args:
        robot: The arm.
        radius: Each link's radius [m], one value or one per link.
        self_collision: Also check the pairs of links two or more apart.
    """

    def __init__(
        self, robot: PlanarArm, radius: ArrayLike = 0.05, self_collision: bool = False
    ) -> None:
        n = robot.n_joints
        given = np.asarray(radius, dtype=float)
        if given.ndim > 1 or given.size not in (1, n):
            raise InvalidInputError(
                f"link radius must be one number or a list of {n} [m], got {radius!r}"
            )
        radii = np.broadcast_to(given, (n,)).copy()
        if not (np.isfinite(radii).all() and (radii > 0.0).all()):
            raise InvalidInputError(f"link radii must be positive [m], got {radius!r}")
        self.robot, self.radii, self.n_joints = robot, radii, n
        self._lengths = np.asarray(robot.link_lengths, dtype=float)
        self._joints_at: tuple[tuple[int, ...], bytes] = ((), b"")
        self._joints_cache: FloatArray = np.zeros((0, 3))
        self.names = tuple(f"link {i + 1}" for i in range(n))
        self.self_pairs = (
            tuple((i, j) for i in range(n) for j in range(i + 2, n)) if self_collision else ()
        )

    def __repr__(self) -> str:
        return f"PlanarLinks({self.robot!r}, radius={self.radii.tolist()})"

    def geometries(self) -> list[Any]:
        """Capsules of the links' lengths and radii."""
        import coal

        return [
            coal.Capsule(float(r), float(length))
            for r, length in zip(self.radii, self.robot.link_lengths, strict=True)
        ]

    def _joints(self, q: FloatArray) -> FloatArray:
        """Base, joints and end effector in 3-D (z = 0), ``(..., n + 1, 3)``.

        The last configurations' result is kept for the next call at the same q (a scene
        asks for the axes and then for the point Jacobians); callers must not write to it.
        """
        configurations = np.asarray(q, dtype=float)
        key = (configurations.shape, configurations.tobytes())
        if key == self._joints_at:
            return self._joints_cache
        if configurations.shape[-1:] != (self.n_joints,):
            raise InvalidInputError(
                f"q must have {self.n_joints} entries in its last axis, got shape "
                f"{configurations.shape}"
            )
        phi = np.add.accumulate(configurations, axis=-1)  # the links' absolute angles
        lengths = self.robot.link_lengths
        joints = np.zeros((*configurations.shape[:-1], self.n_joints + 1, 3))
        joints[..., 1:, 0] = np.add.accumulate(lengths * np.cos(phi), axis=-1)
        joints[..., 1:, 1] = np.add.accumulate(lengths * np.sin(phi), axis=-1)
        self._joints_at, self._joints_cache = key, joints
        return joints

    def axes(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Each link's capsule axis, joint l to joint l + 1 (the fast path's shortcut)."""
        joints = self._joints(q)
        return joints[..., :-1, :], joints[..., 1:, :]

    def placements(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Each capsule's axis (z) along its link, x out of the plane, centred at the midpoint."""
        joints = self._joints(q)  # (..., n + 1, 3)
        steps = joints[..., 1:, :2] - joints[..., :-1, :2]  # (..., n, 2), in the plane
        c, s = np.moveaxis(steps / np.linalg.norm(steps, axis=-1, keepdims=True), -1, 0)
        # Columns x = (0, 0, 1), y = z × x = (s, −c, 0), z = (c, s, 0): right-handed.
        rotations = np.zeros((*c.shape, 3, 3))
        rotations[..., 2, 0] = 1.0
        rotations[..., 0, 1], rotations[..., 1, 1] = s, -c
        rotations[..., 0, 2], rotations[..., 1, 2] = c, s
        return rotations, 0.5 * (joints[..., 1:, :] + joints[..., :-1, :])

    def lever_bounds(self) -> FloatArray:
        """|∂p/∂q_l| per body and joint, ``(B, n)``: links l … b plus link b's radius, l ≤ b.

        A point of link b's capsule is at most that far from joint l's origin, which it turns
        about; joints after b do not move it (0).
        """
        lengths = np.asarray(self.robot.link_lengths, dtype=float)
        reach = np.cumsum(lengths)  # joint 0 to the end of link b
        before = np.concatenate(([0.0], reach[:-1]))  # joint 0 to joint l
        levers = reach[:, None] - before[None, :] + self.radii[:, None]
        return np.where(np.arange(self.n_joints) <= np.arange(self.n_joints)[:, None], levers, 0.0)

    def joint_support(self) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        """Joint l moves link b iff l ≤ b; every joint turns."""
        n = self.n_joints
        return np.tri(n, dtype=bool), np.ones(n, dtype=bool)

    def capsule_motions(
        self, q: FloatArray, compiled: bool = True
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The links' axes and the joints' (z, at each joint), ``(m, n, 3)`` four times.

        ``compiled``: by :func:`predik.compiled.planar_motions` where numba is installed.
        """
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        if compiled and _compiled.AVAILABLE:
            start, end, axes, origins = np.empty((4, *configurations.shape, 3))
            _compiled.planar_motions(
                _compiled.as_argument(configurations), self._lengths, start, end, axes, origins
            )
            return start, end, axes, origins
        first, last = self.axes(configurations)
        return (
            np.ascontiguousarray(first),
            np.ascontiguousarray(last),
            np.ascontiguousarray(np.broadcast_to(_Z, first.shape)),
            np.ascontiguousarray(first),
        )

    def point_jacobian(self, q: FloatArray, body: int, point: FloatArray) -> FloatArray:
        """Joint l ≤ body turns the point about z at its origin o_l: ẑ × (p − o_l)."""
        origins = self._joints(q)[: body + 1]  # (body + 1, 3)
        lever = np.asarray(point, dtype=float) - origins
        jacobian = np.zeros((3, self.n_joints))
        jacobian[0, : body + 1] = -lever[:, 1]
        jacobian[1, : body + 1] = lever[:, 0]
        return jacobian

    def point_jacobians(self, q: FloatArray, bodies: IntArray, points: FloatArray) -> FloatArray:
        """Batched :meth:`point_jacobian`: column l ≤ body is ẑ × (p − o_l), ``(m, P, 3, n)``."""
        origins = self._joints(q)[:, None, :-1]  # (m, 1, n, 3): joint l at o_l
        lever = np.asarray(points, dtype=float)[:, :, None, :] - origins  # (m, P, n, 3)
        moved = np.arange(self.n_joints) <= np.asarray(bodies)[..., None]  # (m or 1, P, n)
        jacobian = np.empty((*lever.shape[:2], 3, self.n_joints))
        np.multiply(lever[..., 1], moved, out=jacobian[:, :, 0])
        np.negative(jacobian[:, :, 0], out=jacobian[:, :, 0])
        np.multiply(lever[..., 0], moved, out=jacobian[:, :, 1])
        jacobian[:, :, 2] = 0.0
        return jacobian

    def normal_jacobians(
        self, q: FloatArray, bodies: IntArray, points: FloatArray, normals: FloatArray
    ) -> FloatArray:
        """``nᵀ J_p`` ``(m, P, n)``: column l ≤ body is n̄ · (p − o_l), n̄ = (n_y, −n_x)."""
        origins = self._joints(q)[:, :-1, :2]  # (m, n, 2)
        normals = np.asarray(normals, dtype=float)
        turned = normals[..., 1::-1] * np.array([1.0, -1.0])  # (m, P, 2): (n_y, −n_x)
        at_point = (turned[..., None, :] @ np.asarray(points)[..., :2, None])[..., 0]  # (m, P, 1)
        product = at_point - turned @ origins.transpose(0, 2, 1)
        return product * (np.arange(self.n_joints) <= np.asarray(bodies)[..., None])
