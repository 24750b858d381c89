r"""The robot's collision bodies: their coal geometries, placements and point Jacobians.

A distance d(q) between a robot body and another object changes with q through the body's
witness point p: :math:`\nabla d = -J_p(q)^T n` with n the unit normal from the body to the
other object (and :math:`J_{p_2}^T n - J_{p_1}^T n` between two robot bodies), which is what
:class:`CollisionBodies` must give.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..robots.planar import PlanarArm
from ..validation import FloatArray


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
        radii = np.broadcast_to(np.asarray(radius, dtype=float), (n,)).copy()
        if not (np.isfinite(radii).all() and (radii > 0.0).all()):
            raise InvalidInputError(f"link radii must be positive [m], got {radius!r}")
        self.robot, self.radii, self.n_joints = robot, radii, n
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
        """Base, joints and end effector in 3-D (z = 0), ``(..., n + 1, 3)``."""
        planar = self.robot.joint_positions(np.asarray(q, dtype=float))
        return np.concatenate((planar, np.zeros((*planar.shape[:-1], 1))), axis=-1)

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

    def point_jacobian(self, q: FloatArray, body: int, point: FloatArray) -> FloatArray:
        """Joint l ≤ body turns the point about z at its origin o_l: ẑ × (p − o_l)."""
        origins = self._joints(q)[: body + 1]  # (body + 1, 3)
        lever = np.asarray(point, dtype=float) - origins
        jacobian = np.zeros((3, self.n_joints))
        jacobian[0, : body + 1] = -lever[:, 1]
        jacobian[1, : body + 1] = lever[:, 0]
        return jacobian
