"""A URDF robot's collision bodies: the URDF's collision geometry, read by Pinocchio.

Meshes become their convex hulls (coal's GJK/EPA then gives a signed distance, negative when
two bodies overlap; a mesh's triangle soup gives none), primitives stay as they are. The
self-collision pairs are every pair of bodies on different links minus the pairs the robot's
SRDF disables (for the Panda, example-robot-data's ``panda.srdf``: adjacent links and pairs
that never collide) and minus the pairs on adjacent links, which touch at their joint.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import RobotModelError
from ..robots.pinocchio import PinocchioRobot
from ..validation import FloatArray


class UrdfBodies:
    """The collision bodies of a :class:`~predik.robots.pinocchio.PinocchioRobot`.

    Args:
        robot: The robot (its URDF and its reduced model: locked joints are fixed here too).
        srdf: An SRDF whose ``disable_collisions`` pairs are not checked; default the
            ``srdf/*.srdf`` next to the URDF's folder if there is exactly one.
    """

    def __init__(self, robot: PinocchioRobot, srdf: str | Path | None = None) -> None:
        import pinocchio as pin

        self.robot, self.n_joints = robot, robot.n_joints
        urdf = Path(robot.urdf).resolve()
        folders = [str(folder) for folder in urdf.parents]  # where package:// paths resolve
        try:
            geometry = pin.buildGeomFromUrdf(
                robot.model, str(urdf), pin.GeometryType.COLLISION, package_dirs=folders
            )
        except ValueError as error:
            raise RobotModelError(
                f"the collision geometry of {urdf} does not load: {error}"
            ) from error
        if geometry.ngeoms == 0:
            raise RobotModelError(f"{urdf} has no collision geometry to keep clear of obstacles")
        self._pin, self._model, self._data = pin, robot.model, robot.model.createData()
        self._geometry, self._geometry_data = geometry, geometry.createData()
        objects = list(geometry.geometryObjects)
        self.names = tuple(str(item.name) for item in objects)
        self._joint = np.array([int(item.parentJoint) for item in objects])
        self._shapes = [_convex(item.geometry) for item in objects]
        self.srdf = _default_srdf(urdf) if srdf is None else Path(srdf)
        self.self_pairs = self._self_pairs()
        self._jacobians_at = b""  # the q whose joint Jacobians self._data holds

    def __repr__(self) -> str:
        return f"UrdfBodies({self.robot.name!r}, {len(self.names)} bodies)"

    def geometries(self) -> list[Any]:
        """The bodies' coal shapes (meshes as convex hulls)."""
        return list(self._shapes)

    def placements(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World rotations ``(..., B, 3, 3)`` and positions ``(..., B, 3)`` of the bodies."""
        pin = self._pin
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        pins = self.robot.to_configuration(configurations)
        count = len(self.names)
        rotations = np.empty((len(pins), count, 3, 3))
        positions = np.empty((len(pins), count, 3))
        for i, configuration in enumerate(pins):
            pin.updateGeometryPlacements(
                self._model, self._data, self._geometry, self._geometry_data, configuration
            )
            for b, placement in enumerate(self._geometry_data.oMg):
                rotations[i, b], positions[i, b] = placement.rotation, placement.translation
        shape = np.shape(q)[:-1]
        return rotations.reshape(*shape, count, 3, 3), positions.reshape(*shape, count, 3)

    def point_jacobian(self, q: FloatArray, body: int, point: FloatArray) -> FloatArray:
        """∂p/∂q of a point on ``body``: the parent joint's ``J_v − [p − o]× J_ω`` (world axes).

        The joint Jacobians of a configuration are computed once and kept for the next call
        at the same q (a scene asks for several bodies at each configuration).
        """
        pin = self._pin
        joint = int(self._joint[body])
        if joint == 0:  # fixed to the world
            return np.zeros((3, self.n_joints))
        configuration = np.asarray(q, dtype=float)
        key = configuration.tobytes()
        if key != self._jacobians_at:
            pin.computeJointJacobians(
                self._model, self._data, self.robot.to_configuration(configuration)
            )
            self._jacobians_at = key
        jacobian = pin.getJointJacobian(
            self._model, self._data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).reshape(6, self.n_joints)
        lever = np.asarray(point, dtype=float) - self._data.oMi[joint].translation
        return jacobian[:3] - _skew(lever) @ jacobian[3:]

    def _self_pairs(self) -> tuple[tuple[int, int], ...]:
        """Bodies on different, non-adjacent links, minus the SRDF's disabled pairs."""
        parents = self._model.parents
        disabled = _disabled_links(self.srdf) if self.srdf is not None else set()
        link = [
            str(self._model.frames[int(item.parentFrame)].name)
            for item in self._geometry.geometryObjects
        ]
        pairs = []
        for i in range(len(self.names)):
            for j in range(i + 1, len(self.names)):
                a, b = int(self._joint[i]), int(self._joint[j])
                adjacent = a == b or parents[a] == b or parents[b] == a
                if adjacent or frozenset((link[i], link[j])) in disabled:
                    continue
                pairs.append((i, j))
        return tuple(pairs)


def _convex(shape: Any) -> Any:
    """A mesh's convex hull (coal), a primitive as it is."""
    if hasattr(shape, "buildConvexRepresentation"):
        shape.buildConvexRepresentation(False)
        return shape.convex
    return shape


def _skew(w: FloatArray) -> FloatArray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _default_srdf(urdf: Path) -> Path | None:
    """The one ``*.srdf`` under the URDF's package folder, if exactly one."""
    found = sorted(urdf.parents[1].glob("srdf/*.srdf"))
    return found[0] if len(found) == 1 else None


def _disabled_links(srdf: Path) -> set[frozenset[str]]:
    """The ``<disable_collisions link1= link2=/>`` pairs of an SRDF."""
    import xml.etree.ElementTree as ElementTree

    try:
        root = ElementTree.parse(srdf).getroot()
    except (OSError, ElementTree.ParseError) as error:
        raise RobotModelError(f"the SRDF {srdf} does not read: {error}") from error
    return {
        frozenset((item.get("link1", ""), item.get("link2", "")))
        for item in root.iter("disable_collisions")
    }
