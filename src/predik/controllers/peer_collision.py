"""What the peer baselines (pink, mink) take from a scenario's collision avoidance.

predik's predictive controller keeps the pairs of a
:class:`~predik.collision.avoidance.CollisionAvoidance` at least ``margin`` apart; the peers get
the same obstacles, the same robot bodies (the URDF's collision geometry, meshes as their convex
hulls, as :class:`~predik.collision.urdf.UrdfBodies` reads them), the same self-collision pairs
(those of ``UrdfBodies.self_pairs``: the SRDF's disabled pairs and adjacent links excluded) when
the scene checks self-collision, and the same margin as their minimum distance. Only their own
rate settings differ, each taken from its library:

- pink's ``SelfCollisionBarrier``: gain γ = :data:`PINK_BARRIER_GAIN` (the ḣ ≥ −γ h of a
  control barrier function, from pink's collision examples) and no safe-displacement term
  (:data:`PINK_SAFE_DISPLACEMENT_GAIN`).
- mink's ``CollisionAvoidanceLimit``: its default gain :data:`MINK_COLLISION_GAIN` and a
  detection distance :data:`DETECTION_RANGE` beyond the margin.

Bodies fixed to the world (the Panda's ``panda_link0``) get no obstacle pair: their distance
cannot change, so a row of them is constant (mink drops them too, as welded to the world).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..collision.avoidance import CollisionAvoidance
from ..collision.shapes import Capsule, Obstacle, Sphere
from ..collision.urdf import UrdfBodies
from ..exceptions import InvalidInputError, RobotModelError
from ..robots.pinocchio import PinocchioRobot

PINK_BARRIER_GAIN = 20.0
"""γ [1/s] of pink's barrier rows J_h q̇ ≥ −γ h(q), h = d − d_margin: pink's whole-body collision
example (``examples/barriers/kukas_self_collision.py``, a ``SelfCollisionBarrier``) uses 20. A
rate, so independent of T: per cycle h may shrink by at most the fraction γ T (2 % at 1 kHz)."""

PINK_SAFE_DISPLACEMENT_GAIN = 0.0
"""pink's safe-displacement cost r / (2‖J_h‖²) ‖Δq − Δq_safe‖² is off: the collision barrier's
Δq_safe is zero, so the term would only damp every motion toward rest, at every cycle and far
from any obstacle (with r = 1, pink's default and its example's, it weighs as much as the pose
task), and the comparison would measure that damping rather than the barrier. Measured on
panda-circle with a sphere in the forearm's way (tests/test_peer_collision.py): r = 1 lets the
task error reach 86 mm, r = 0 2.2 mm, both keeping the margin."""

MINK_COLLISION_GAIN = 0.85
"""mink's ``CollisionAvoidanceLimit`` gain (its default): a pair's normal velocity is bounded by
gain · (d − d_margin) / T, so per cycle it may close 85 % of its gap to the margin."""

DETECTION_RANGE = 0.1
"""How far beyond the margin mink's rows start [m]: ``collision_detection_distance`` =
margin + 0.1 m. A link moves at most a few mm per cycle at the bounds (‖J q̇‖ T), so every pair
gets its row long before it can reach the margin; a farther pair's row would be inactive."""


def urdf_bodies(
    collision: CollisionAvoidance, robot: PinocchioRobot | None, peer: str
) -> UrdfBodies:
    """The scene's robot bodies, checked to be the URDF's collision geometry (of ``robot``).

    Raises:
        InvalidInputError: If the scene's bodies are of another kind or another robot.
    """
    if not isinstance(collision, CollisionAvoidance):
        raise InvalidInputError(
            f"collision must be a CollisionAvoidance, got {type(collision).__name__}"
        )
    bodies = collision.scene.bodies
    if not isinstance(bodies, UrdfBodies):
        raise InvalidInputError(
            f"the {peer} baseline avoids collisions with the URDF's collision geometry "
            f"(UrdfBodies), the scene has {bodies!r}"
        )
    if robot is not None and (
        Path(bodies.robot.urdf).resolve() != Path(robot.urdf).resolve()
        or bodies.robot.joint_names != robot.joint_names
    ):
        raise InvalidInputError(
            f"the scene's bodies are those of {bodies.robot!r}, the {peer} baseline runs "
            f"{robot!r}: build UrdfBodies of the same robot"
        )
    return bodies


def body_links(bodies: UrdfBodies) -> tuple[str, ...]:
    """The link (URDF ``<link>``, a MuJoCo body) that carries each of the bodies.

    ``shapes="meshes"``: body i is a ``<collision>`` element, on the link of the URDF's
    collision object of the same name; ``shapes="capsules"``: the bodies are named after their
    links.

    Raises:
        RobotModelError: If a body is neither.
    """
    import pinocchio as pin

    robot = bodies.robot
    model = robot.model
    urdf = Path(robot.urdf).resolve()
    if tuple(bodies.names) and all(
        model.existFrame(name) and model.frames[model.getFrameId(name)].type == pin.FrameType.BODY
        for name in bodies.names
    ):
        return tuple(bodies.names)
    try:
        geometry = pin.buildGeomFromUrdf(
            model,
            str(urdf),
            pin.GeometryType.COLLISION,
            package_dirs=[str(folder) for folder in urdf.parents],
        )
    except ValueError as error:
        raise RobotModelError(f"the collision geometry of {urdf} does not load: {error}") from error
    link_of = {
        str(item.name): str(model.frames[int(item.parentFrame)].name)
        for item in geometry.geometryObjects
    }
    unknown = [name for name in bodies.names if name not in link_of]
    if unknown:
        raise RobotModelError(
            f"bodies {unknown} of the scene are neither links of {robot!r} nor collision "
            f"objects of {urdf}"
        )
    return tuple(link_of[name] for name in bodies.names)


def local_placements(bodies: UrdfBodies, frames: str = "joint") -> tuple[list[int], list[Any]]:
    """Each body's parent joint and its placement (``pinocchio.SE3``) in the joint's frame.

    With ``frames="link"`` the placement is in its link's frame instead (a MuJoCo body's). From
    ``bodies.placements`` at the neutral configuration: the bodies are rigid on their links.
    """
    import pinocchio as pin

    model = bodies.robot.model
    data = model.createData()
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    rotations, positions = bodies.placements(bodies.robot.from_configuration(q))  # (B, 3, 3)
    joints, placements = [], []
    for link, rotation, position in zip(body_links(bodies), rotations, positions, strict=True):
        frame = model.getFrameId(link)
        joint = int(model.frames[frame].parentJoint)
        parent = data.oMf[frame] if frames == "link" else data.oMi[joint]
        joints.append(joint)
        placements.append(parent.inverse() * pin.SE3(np.asarray(rotation), np.asarray(position)))
    return joints, placements


def collision_geometry(bodies: UrdfBodies) -> Any:
    """The robot's bodies as a ``pinocchio.GeometryModel`` (no pairs yet), as ``bodies`` has them.

    Object i is body i of ``bodies``: its coal shape (``bodies.geometries()``: meshes as their
    convex hulls, or the bounding capsules of ``shapes="capsules"``), on its link's parent
    joint, at its placement there (:func:`local_placements`): the same shape in the same place
    as in predik's scene.
    """
    import pinocchio as pin

    geometry = pin.GeometryModel()
    model = bodies.robot.model
    joints, placements = local_placements(bodies)
    for name, link, joint, placement, shape in zip(
        bodies.names, body_links(bodies), joints, placements, bodies.geometries(), strict=True
    ):
        frame = int(model.getFrameId(link))
        geometry.addGeometryObject(pin.GeometryObject(str(name), joint, frame, placement, shape))
    return geometry


def link_shapes(bodies: UrdfBodies) -> list[tuple[str, Obstacle]]:
    """The bodies of ``shapes="capsules"`` as predik shapes in their links' frames.

    For mink's MuJoCo model (:func:`~predik.robots.mujoco.mujoco_model`'s ``body_shapes``),
    whose URDF geoms are the meshes: a coal capsule (radius, half length h, along z of its
    frame (R, p)) is the :class:`~predik.collision.shapes.Capsule` from p − h R e_z to
    p + h R e_z, a coal sphere the :class:`~predik.collision.shapes.Sphere` at p.

    Raises:
        InvalidInputError: If a body is another shape (the meshes' hulls: MuJoCo has them).
    """
    import coal

    _, placements = local_placements(bodies, frames="link")
    shapes: list[tuple[str, Obstacle]] = []
    for link, name, placement, shape in zip(
        body_links(bodies), bodies.names, placements, bodies.geometries(), strict=True
    ):
        centre, axis = np.array(placement.translation), np.array(placement.rotation[:, 2])
        if isinstance(shape, coal.Capsule):
            half = float(shape.halfLength)
            item: Obstacle = Capsule(
                centre - half * axis, centre + half * axis, float(shape.radius), name=name
            )
        elif isinstance(shape, coal.Sphere):
            item = Sphere(centre, float(shape.radius), name=name)
        else:
            raise InvalidInputError(
                f"body {name!r} is a {type(shape).__name__}: MuJoCo takes capsules and spheres "
                "here (meshes are the model's own geoms)"
            )
        shapes.append((link, item))
    return shapes


def mujoco_body_shapes(collision: CollisionAvoidance | None) -> list[tuple[str, Obstacle]]:
    """The robot body geoms mink's model needs for ``collision`` (``mujoco_model(body_shapes=)``).

    None (empty) when the scene's bodies are the URDF's meshes (MuJoCo's own geoms are their convex
    hulls); the bounding capsules (:func:`link_shapes`) when ``shapes="capsules"``.
    """
    if collision is None:
        return []
    bodies = urdf_bodies(collision, None, "mink")
    return link_shapes(bodies) if bodies.shapes == "capsules" else []
