"""A robot of predik as a MuJoCo model (the [mujoco] extra): the physics plant's and mink's.

- A :class:`~predik.robots.pinocchio.PinocchioRobot` goes through MuJoCo's URDF compiler: the
  URDF's visual elements are dropped (example-robot-data's visual meshes are COLLADA, which
  MuJoCo does not read), the ``package://`` paths of its collision meshes point into
  example-robot-data (STL and OBJ meshes are kept, others dropped: the inertias come from the
  ``<inertial>`` elements, not the meshes), the locked joints become fixed joints at their
  locked position, and static bodies are kept (``fusestatic="false"``) so that every link is a
  body. A site ``predik_end_effector`` sits on the task's frame (a tool offset included).
- A :class:`~predik.robots.planar.PlanarArm` becomes a generated MJCF (:func:`planar_mjcf`):
  one hinge about z per joint, the arm in the vertical x-y plane with gravity along −y, each
  link a uniform rod of :data:`PLANAR_LINK_DENSITY` kg per metre.

Contacts are disabled: the physics never makes a link touch another or an obstacle (that
would be a different experiment); keeping clear is the controllers' task, measured by the
scenario's clearance. The effort limits τ_max come from the URDF's ``<limit effort>`` (for the
planar arm: :func:`planar_effort_limits`).

Obstacles (``obstacles=``, :mod:`predik.collision.shapes`) are added for mink's
``CollisionAvoidanceLimit``, which measures distances between the model's geoms
(``mj_geomDistance``): each is a mocap body ``predik_obstacle_<i>`` holding one geom of the same
name (sphere, capsule, box or plane for a half-space), posed by :meth:`MujocoModel.place_obstacles`
at ``obstacle.placement(t)``, so a moving obstacle moves without entering the dynamics. A mocap
body is its own weld, so mink keeps every pair of a moving link and an obstacle (a world-body
geom would be welded to the base, and mink would drop the pairs of the first link). The geoms
keep MuJoCo's default ``contype``/``conaffinity`` (mink checks them) and collide with nothing
since contacts are disabled model-wide; the plant's model is built without obstacles. Robot
bodies that are not the URDF's own geometry (``body_shapes=``: predik's bounding capsules of
``UrdfBodies(shapes="capsules")``) are added the same way, as massless hidden geoms of their
links, for mink's pairs to be predik's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from ..collision.shapes import Box, Capsule, HalfSpace, Obstacle, Sphere, rotation_onto_z
from ..exceptions import InvalidInputError, RobotModelError
from ..validation import FloatArray, readonly
from .base import Robot
from .planar import PlanarArm

try:
    import mujoco

    MUJOCO_AVAILABLE = True
except ImportError:  # pragma: no cover - depends on the installation
    MUJOCO_AVAILABLE = False

MUJOCO_MISSING = (
    "the MuJoCo plant needs the mujoco package, which is not installed: "
    "pip install 'predik[mujoco]'"
)

END_EFFECTOR_SITE = "predik_end_effector"
"""The site on the task's frame in every model built here."""

OBSTACLE_PREFIX = "predik_obstacle_"
"""Obstacle i (from 0) is the mocap body and geom ``predik_obstacle_<i>``."""

BODY_PREFIX = "predik_body_"
"""Shape i (from 0) of ``body_shapes`` is the geom ``predik_body_<i>`` on its link's body."""

OBSTACLE_RGBA = (0.85, 0.25, 0.2, 0.5)
"""Colour of the obstacles' geoms (drawn only)."""

PLANAR_LINK_DENSITY = 1.0
"""Mass per length of a planar arm's links [kg/m]: a unit link weighs 1 kg (an aluminium tube
of about 40 mm diameter and 3 mm wall)."""

PLANAR_LINK_RADIUS = 0.02
"""Radius of a planar link's rod [m] (its inertia about its own axis, and its drawing)."""

GRAVITY = 9.81
"""|g| [m/s²]."""

_MESH_SUFFIXES = (".stl", ".obj", ".msh")  # what MuJoCo reads; COLLADA (.dae) it does not
_PACKAGE = "package://example-robot-data/"


def require_mujoco(what: str = "the MuJoCo plant") -> None:
    """Raise :class:`InvalidInputError` naming the extra when MuJoCo is not installed."""
    if not MUJOCO_AVAILABLE:
        raise InvalidInputError(MUJOCO_MISSING.replace("the MuJoCo plant", what))


@dataclass(frozen=True)
class MujocoModel:
    """A compiled MuJoCo model of a predik robot, with the map between their coordinates.

    Attributes:
        model: The ``mujoco.MjModel`` (every joint of it is one of predik's n joints); the
            MuJoCo plant sets its time step and integrator.
        qpos_index: ``model.qpos`` index of each of predik's joints, in the order of q, ``(n,)``.
        dof_index: ``model.qvel`` (and force) index of each joint, ``(n,)``.
        effort_limit: τ_max of each joint [N·m or N], ``(n,)`` (inf: none).
        site: Index of :data:`END_EFFECTOR_SITE`, on the task's frame.
        joint_names: MuJoCo's joint names, in the order of q.
        obstacles: The obstacles added as mocap bodies, in order (empty: none).
        obstacle_geoms: The geom id of each obstacle, ``(len(obstacles),)``.
        body_geoms: The geom id of each of ``mujoco_model``'s ``body_shapes`` (empty: none).
    """

    model: Any
    qpos_index: Any
    dof_index: Any
    effort_limit: FloatArray
    site: int
    joint_names: tuple[str, ...]
    obstacles: tuple[Obstacle, ...] = ()
    obstacle_geoms: tuple[int, ...] = ()
    body_geoms: tuple[int, ...] = ()

    @property
    def n_joints(self) -> int:
        """The number n of joints."""
        return int(self.qpos_index.size)

    def end_effector_pose(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Position [m] ``(3,)`` and rotation ``(3, 3)`` of the end-effector site at q."""
        data = mujoco.MjData(self.model)
        data.qpos[self.qpos_index] = q
        mujoco.mj_kinematics(self.model, data)
        return data.site_xpos[self.site].copy(), data.site_xmat[self.site].reshape(3, 3).copy()

    def robot_geoms(self) -> tuple[int, ...]:
        """The URDF's geoms of the robot's links (not the world's, obstacles' or body shapes')."""
        other = set(self.obstacle_geoms) | set(self.body_geoms)
        return tuple(
            g
            for g in range(self.model.ngeom)
            if int(self.model.geom_bodyid[g]) != 0 and g not in other
        )

    def place_obstacles(self, data: Any, t: float) -> None:
        """Pose the obstacles' mocap bodies in ``data`` at ``obstacle.placement(t)``.

        The kinematics (``mj_kinematics``) must run afterwards for the geoms to follow.
        """
        for obstacle, geom in zip(self.obstacles, self.obstacle_geoms, strict=True):
            rotation, position = obstacle.placement(t)
            mocap = int(self.model.body_mocapid[self.model.geom_bodyid[geom]])
            data.mocap_pos[mocap] = position
            mujoco.mju_mat2Quat(data.mocap_quat[mocap], np.ascontiguousarray(rotation).ravel())


def mujoco_model(
    robot: Robot,
    timestep: float | None = None,
    obstacles: Sequence[Obstacle] = (),
    body_shapes: Sequence[tuple[str, Obstacle]] = (),
) -> MujocoModel:
    """The MuJoCo model of ``robot`` (a URDF robot or a planar arm).

    Args:
        robot: A :class:`~predik.robots.pinocchio.PinocchioRobot` or a
            :class:`~predik.robots.planar.PlanarArm`.
        timestep: MuJoCo's integration step h [s]; default MuJoCo's (2 ms), the plant sets
            its own.
        obstacles: Obstacles to add as mocap bodies (see the module docstring), posed at
            t = 0 in the model (:meth:`MujocoModel.place_obstacles` moves them); default none,
            as the plant's model.
        body_shapes: ``(link, shape)`` pairs: geoms ``predik_body_<i>`` added to the links'
            bodies, each shape given in its link's frame (a robot's bodies as predik's scene
            has them when they are not the URDF's own geometry, e.g. bounding capsules);
            massless, hidden (group 3); default none.

    Raises:
        InvalidInputError: MuJoCo is not installed, the robot is of another kind, or an
            obstacle is not one of predik's shapes.
        RobotModelError: The URDF has a mimic joint that is not locked (MuJoCo's URDF
            compiler ignores mimic laws).
    """
    require_mujoco()
    if isinstance(robot, PlanarArm):
        spec = mujoco.MjSpec.from_string(planar_mjcf(robot))
        names = tuple(f"joint{i + 1}" for i in range(robot.n_joints))
        effort = planar_effort_limits(robot)
    else:
        from .pinocchio import PinocchioRobot  # the [robots] extra

        if not isinstance(robot, PinocchioRobot):
            raise InvalidInputError(
                f"the MuJoCo plant models URDF robots and planar arms, got {robot!r}"
            )
        spec, effort = _urdf_spec(robot)
        names = robot.joint_names
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    if timestep is not None:
        spec.option.timestep = timestep
    obstacles = tuple(obstacles)
    for index, obstacle in enumerate(obstacles):
        _add_obstacle(spec, f"{OBSTACLE_PREFIX}{index}", obstacle)
    body_shapes = tuple(body_shapes)
    for index, (link, shape) in enumerate(body_shapes):
        _add_body_shape(spec, f"{BODY_PREFIX}{index}", link, shape)
    model = spec.compile()
    joints = [model.joint(name) for name in names]
    if model.njnt != len(names):
        raise RobotModelError(
            f"the MuJoCo model of {robot!r} has {model.njnt} joints, predik's {len(names)}"
        )
    return MujocoModel(
        model=model,
        qpos_index=readonly(np.array([int(j.qposadr[0]) for j in joints])),
        dof_index=readonly(np.array([int(j.dofadr[0]) for j in joints])),
        effort_limit=readonly(np.asarray(effort, dtype=float)),
        site=int(model.site(END_EFFECTOR_SITE).id),
        joint_names=tuple(names),
        obstacles=obstacles,
        obstacle_geoms=tuple(
            int(model.geom(f"{OBSTACLE_PREFIX}{i}").id) for i in range(len(obstacles))
        ),
        body_geoms=tuple(int(model.geom(f"{BODY_PREFIX}{i}").id) for i in range(len(body_shapes))),
    )


def _add_obstacle(spec: Any, name: str, obstacle: Obstacle) -> None:
    """Obstacle ``obstacle`` as a mocap body and geom ``name``, posed at its placement at t = 0.

    The body's frame is the obstacle's frame (:meth:`~predik.collision.shapes.Obstacle.placement`,
    the frame of its coal geometry); the geom sits in it as the coal shape does
    (:func:`_set_geom`).
    """
    body = spec.worldbody.add_body()
    body.name, body.mocap = name, True
    rotation, position = obstacle.placement(0.0)
    body.pos = position
    body.quat = _quaternion(rotation)
    geom = body.add_geom()
    geom.name, geom.rgba = name, list(OBSTACLE_RGBA)
    _set_geom(geom, obstacle, np.eye(3), np.zeros(3))


def _set_geom(geom: Any, shape: Obstacle, rotation: FloatArray, position: FloatArray) -> None:
    """Make ``geom`` the shape, its frame at (rotation, position) in the geom's parent body.

    A sphere, a box (MuJoCo's size: half the side lengths) and a capsule along z (size: radius
    and half length) sit at that frame's origin, as coal's shapes do; a half-space is a plane
    through its point with z along its normal (coal's half-space is given in the obstacle's
    frame; MuJoCo's plane bounds the half-space z < 0 of its geom frame).
    """
    local_rotation: FloatArray = np.eye(3)
    local_position: FloatArray = np.zeros(3)
    if isinstance(shape, Sphere):
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.radius, 0.0, 0.0]
    elif isinstance(shape, Capsule):
        half = 0.5 * float(np.linalg.norm(shape.end - shape.start))
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_CAPSULE, [shape.radius, half, 0.0]
    elif isinstance(shape, Box):
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_BOX, 0.5 * np.asarray(shape.size)
    elif isinstance(shape, HalfSpace):
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_PLANE, [0.0, 0.0, 0.05]  # drawn infinite
        local_rotation = rotation_onto_z(np.asarray(shape.normal))
        local_position = np.asarray(shape.point, dtype=float)
    else:
        raise InvalidInputError(
            f"MuJoCo models spheres, capsules, boxes and half-spaces, got {shape!r}"
        )
    rotation = np.asarray(rotation, dtype=float)
    geom.pos = rotation @ local_position + np.asarray(position, dtype=float)
    geom.quat = _quaternion(rotation @ local_rotation)


def _add_body_shape(spec: Any, name: str, link: str, shape: Obstacle) -> None:
    """``shape`` (given in link ``link``'s frame) as geom ``name`` of the link's body."""
    if isinstance(shape, HalfSpace):
        raise InvalidInputError(f"a robot body cannot be a half-space, got {shape!r} on {link!r}")
    body = spec.body(link)
    if body is None:
        raise InvalidInputError(f"the MuJoCo model has no body {link!r} to attach {name!r} to")
    geom = body.add_geom()
    geom.name, geom.rgba, geom.group = name, [0.3, 0.6, 0.9, 0.3], 3  # group 3: hidden
    geom.mass = 0.0  # kinematics only: the link's <inertial> stays its inertia
    rotation, position = shape.placement(0.0)
    _set_geom(geom, shape, rotation, position)


def _quaternion(rotation: FloatArray) -> FloatArray:
    """A rotation matrix as MuJoCo's unit quaternion (w, x, y, z)."""
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, np.ascontiguousarray(rotation, dtype=float).ravel())
    return quaternion


# --- planar arms: a generated MJCF ------------------------------------------------------------


def planar_link_masses(robot: PlanarArm) -> FloatArray:
    """m_j = :data:`PLANAR_LINK_DENSITY` · l_j [kg]."""
    return PLANAR_LINK_DENSITY * np.asarray(robot.link_lengths)


def planar_mjcf(robot: PlanarArm) -> str:
    """The MJCF of a planar arm: rods about z in the x-y plane, gravity along −y.

    Link j (length l_j, mass m_j = ρ l_j) is a uniform rod along its x axis: centre of mass at
    l_j / 2, inertia m_j l_j² / 12 about its y and z axes and m_j r² / 2 about its own axis
    (r = :data:`PLANAR_LINK_RADIUS`). Joint j is a hinge about z at the start of link j, so
    the MuJoCo angle is predik's relative angle q_j; the site :data:`END_EFFECTOR_SITE` is at
    the end of the last link, where predik's f(q) is.
    """
    r = PLANAR_LINK_RADIUS
    lengths = [float(length) for length in robot.link_lengths]
    masses = [float(mass) for mass in planar_link_masses(robot)]
    opening, closing = [], []
    for j, (length, mass) in enumerate(zip(lengths, masses, strict=True)):
        pos = "0 0 0" if j == 0 else f"{lengths[j - 1]!r} 0 0"
        axial, transverse = mass * r * r / 2.0, mass * length * length / 12.0
        opening.append(
            f'<body name="link{j + 1}" pos="{pos}">'
            f'<joint name="joint{j + 1}" type="hinge" axis="0 0 1"/>'
            f'<inertial pos="{length / 2.0!r} 0 0" mass="{mass!r}" '
            f'diaginertia="{axial!r} {transverse!r} {transverse!r}"/>'
            f'<geom type="capsule" fromto="0 0 0 {length!r} 0 0" size="{r!r}" '
            f'rgba="0.3 0.5 0.8 1"/>'
        )
        closing.append("</body>")
    site = f'<site name="{END_EFFECTOR_SITE}" pos="{lengths[-1]!r} 0 0" size="0.03"/>'
    return (
        f'<mujoco model="planar{robot.n_joints}">'
        f'<option gravity="0 {-GRAVITY!r} 0"/>'
        '<visual><global offwidth="1280" offheight="960"/></visual>'
        "<worldbody>"
        '<light pos="0 0 8" dir="0 0 -1"/>'
        + "".join(opening)
        + site
        + "".join(closing)
        + "</worldbody></mujoco>"
    )


def planar_effort_limits(robot: PlanarArm, acceleration: float = 100.0) -> FloatArray:
    """τ_max of a planar arm [N·m]: the stretched horizontal arm at rest, accelerated at q̈_max.

    τ_max = |M(0) q̈_max| + |g(0)| per joint: what accelerating every joint at ``acceleration``
    (the paper's Table 2: 100 rad/s²) from the stretched horizontal arm (the largest inertia
    and gravity load) takes, computed with MuJoCo's mass matrix and bias forces.
    """
    model = mujoco.MjModel.from_xml_string(planar_mjcf(robot))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return np.abs(mass @ np.full(model.nv, acceleration)) + np.abs(data.qfrc_bias)


# --- URDF robots: MuJoCo's URDF compiler ------------------------------------------------------


def _urdf_spec(robot: Any) -> tuple[Any, FloatArray]:
    """The ``MjSpec`` of a PinocchioRobot's URDF (see the module docstring) and τ_max."""
    import pinocchio as pin

    root = ElementTree.parse(robot.urdf).getroot()
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        for collision in link.findall("collision"):
            mesh = collision.find("geometry/mesh")
            if mesh is None:
                continue
            filename = _mesh_path(mesh.attrib.get("filename", ""), robot.urdf)
            if filename is None:
                link.remove(collision)
            else:
                mesh.attrib["filename"] = filename
    active = set(robot.joint_names)
    effort: dict[str, float] = {}
    model = robot.model
    for joint in root.iter("joint"):
        name, kind = joint.attrib["name"], joint.attrib.get("type", "fixed")
        if kind == "fixed":
            continue
        if name in robot.mimic_joints:
            raise RobotModelError(
                f"joint {name!r} of {str(robot.urdf)!r} is a mimic joint: MuJoCo's URDF "
                "compiler has no mimic law; lock it with its master for the MuJoCo plant"
            )
        if name in active:
            limit = joint.find("limit")
            value = float(limit.attrib.get("effort", "inf")) if limit is not None else np.inf
            effort[name] = value if value > 0.0 else np.inf  # effort 0: none given
            continue
        # A locked joint: fixed, its locked position folded into its origin. The child link's
        # placement relative to the parent link's is Pinocchio's in the reduced model.
        child, parent = joint.find("child"), joint.find("parent")
        if child is None or parent is None:
            raise RobotModelError(f"joint {name!r} of {str(robot.urdf)!r} lacks a parent or child")
        placement = _relative_placement(model, parent.attrib["link"], child.attrib["link"])
        joint.attrib["type"] = "fixed"
        for tag in ("limit", "mimic", "axis", "dynamics", "safety_controller", "calibration"):
            for element in joint.findall(tag):
                joint.remove(element)
        origin = joint.find("origin")
        if origin is None:
            origin = ElementTree.SubElement(joint, "origin")
        origin.attrib["xyz"] = " ".join(repr(float(x)) for x in placement.translation)
        rpy = pin.rpy.matrixToRpy(placement.rotation)
        origin.attrib["rpy"] = " ".join(repr(float(x)) for x in rpy)
    extension = ElementTree.SubElement(root, "mujoco")
    ElementTree.SubElement(
        extension, "compiler", fusestatic="false", discardvisual="false", strippath="false"
    )
    spec = mujoco.MjSpec.from_string(ElementTree.tostring(root, encoding="unicode"))
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 960
    body, offset = _site_placement(robot)
    site = spec.body(body).add_site()
    site.name = END_EFFECTOR_SITE
    site.pos = offset.translation
    site.quat = pin.Quaternion(offset.rotation).coeffs()[[3, 0, 1, 2]]  # MuJoCo: w, x, y, z
    site.size = [0.01, 0.01, 0.01]
    light = spec.worldbody.add_light()
    light.pos, light.dir = [0.0, 0.0, 3.0], [0.0, 0.0, -1.0]
    floor = spec.worldbody.add_geom()  # drawn only: contacts are off, a world geom has no mass
    floor.type, floor.size = mujoco.mjtGeom.mjGEOM_PLANE, [1.5, 1.5, 0.01]
    floor.rgba = [0.75, 0.78, 0.8, 1.0]
    return spec, np.array([effort[name] for name in robot.joint_names])


def _mesh_path(filename: str, urdf: Path) -> str | None:
    """A collision mesh's file for MuJoCo: absolute, or None if MuJoCo cannot read its format."""
    if not filename.lower().endswith(_MESH_SUFFIXES):
        return None
    if filename.startswith(_PACKAGE):
        from .models import robots_directory

        return str(robots_directory().parent / filename.removeprefix(_PACKAGE))
    if filename.startswith("package://"):
        return None  # a ROS package predik cannot locate: the inertias do not need it
    path = Path(filename.removeprefix("file://"))
    return str(path if path.is_absolute() else urdf.parent / path)


def _relative_placement(model: Any, parent: str, child: str) -> Any:
    """Placement of link ``child`` in link ``parent`` in Pinocchio's reduced model."""
    frames = {}
    for name in (parent, child):
        if not model.existBodyName(name):
            raise RobotModelError(f"link {name!r} is not in the reduced model")
        frames[name] = model.frames[model.getBodyId(name)]
    if frames[parent].parentJoint != frames[child].parentJoint:
        raise RobotModelError(f"links {parent!r} and {child!r} are not rigidly joined")
    return frames[parent].placement.inverse() * frames[child].placement


def _site_placement(robot: Any) -> tuple[str, Any]:
    """A link (a MuJoCo body) rigid with the task's frame, and the frame's placement in it."""
    import pinocchio as pin

    model = robot.model
    frame = model.frames[robot.frame_id]
    for candidate in model.frames:
        if candidate.type == pin.FrameType.BODY and candidate.parentJoint == frame.parentJoint:
            return str(candidate.name), candidate.placement.inverse() * frame.placement
    raise RobotModelError(f"no link carries the frame {robot.frame_name!r}")  # pragma: no cover
