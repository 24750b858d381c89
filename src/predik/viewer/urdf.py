"""The drawing of a URDF robot: its meshes and shapes, posed by Pinocchio (``[robots]`` extra).

The URDF's geometry is read by Pinocchio (``buildGeomFromUrdf``) from the full model; the
robot's model may be reduced (locked joints, e.g. the Panda's fingers). Each geometry hangs
from a link frame, and ``buildReducedModel`` keeps every frame (re-attached to the joints left),
so a geometry's world pose is the reduced model's pose of its link frame times its fixed
placement in that frame, whatever positions the locked joints were given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import RobotModelError
from ..robots.pinocchio import PinocchioRobot
from ..validation import FloatArray
from .drawing import Drawing, Part, mesh_part
from .shapes import Box, Cylinder, MeshMaterial, Sphere

_GEOMETRY_TYPES = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}


def urdf_drawing(robot: PinocchioRobot, meshes: str, color: int | None) -> Drawing:
    """The drawing of ``robot`` from its URDF's ``meshes`` (``"visual"`` or ``"collision"``).

    Mesh files named ``package://NAME/...`` are looked for in the folders above the URDF.

    Raises:
        RobotModelError: If Pinocchio cannot read the URDF's geometry (a missing mesh file),
            or a geometry hangs from a frame the robot's model does not have.
    """
    urdf = str(robot.urdf)
    full = pin.buildModelFromUrdf(urdf)
    folders = [str(folder) for folder in Path(urdf).resolve().parents]
    try:
        geometry = pin.buildGeomFromUrdf(full, urdf, _GEOMETRY_TYPES[meshes], package_dirs=folders)
    except ValueError as error:
        raise RobotModelError(
            f"the {meshes} geometry of {urdf!r} does not load: {error}"
        ) from error
    model = robot.model
    parts: list[Part] = []
    frame_ids: list[int] = []
    in_frame: list[FloatArray] = []
    for index, item in enumerate(geometry.geometryObjects):
        frame = full.frames[item.parentFrame]
        if not model.existFrame(frame.name):
            raise RobotModelError(
                f"geometry {item.name!r} of {urdf!r} hangs from frame {frame.name!r}, which the "
                "robot's model does not have"
            )
        part = _part(f"{index:02d}_{item.name}", item, color)
        if part is None:
            continue
        parts.append(part)
        frame_ids.append(int(model.getFrameId(frame.name)))
        # The geometry in its link frame: both placements are relative to the parent joint.
        in_frame.append((frame.placement.inverse() * item.placement).homogeneous)
    offsets = np.array(in_frame)  # (P, 4, 4)
    data = model.createData()

    def poses(q: FloatArray) -> FloatArray:
        out = np.empty((q.shape[0], len(parts), 4, 4))
        # Pinocchio's configurations: (cos θ, sin θ) for continuous joints.
        for f, qf in enumerate(robot.to_configuration(q)):
            pin.forwardKinematics(model, data, qf)
            pin.updateFramePlacements(model, data)
            frames = np.array([data.oMf[i].homogeneous for i in frame_ids])
            out[f] = frames @ offsets
        return out

    return Drawing(tuple(parts), poses, spatial=True)


def _part(name: str, item: Any, color: int | None) -> Part | None:
    """The part of one ``pinocchio.GeometryObject`` (None for a shape MeshCat cannot draw)."""
    mesh_path = getattr(item, "meshPath", "")
    shape: Any = getattr(item, "geometry", None)
    rgb = color if color is not None else _rgb(getattr(item, "meshColor", None))
    material = MeshMaterial(rgb)
    kind = type(shape).__name__
    if mesh_path and Path(mesh_path).is_file():
        scale = np.asarray(getattr(item, "meshScale", np.ones(3)), dtype=float)
        return mesh_part(name, Path(mesh_path), scale, color)
    if kind == "Box":
        half = np.asarray(shape.halfSide, dtype=float)
        return Part(name, Box((2 * half).tolist(), material), np.eye(4))
    if kind == "Cylinder":
        height = 2.0 * float(shape.halfLength)
        # URDF cylinders stand along z, MeshCat's along y.
        upright = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
        return Part(name, Cylinder(height, float(shape.radius), material), upright)
    if kind == "Sphere":
        return Part(name, Sphere(float(shape.radius), material), np.eye(4))
    return None


def _rgb(rgba: object) -> int:
    """``0xRRGGBB`` of an RGBA colour in [0, 1] (grey if none)."""
    if rgba is None:
        return 0xB0B0B0
    values = np.clip(np.asarray(rgba, dtype=float)[:3], 0.0, 1.0)
    r, g, b = (round(255 * float(v)) for v in values)
    return (r << 16) | (g << 8) | b
