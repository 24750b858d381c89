"""A scenario file's ``[[obstacles]]`` and ``[collision]`` tables, read into collision avoidance.

Each ``[[obstacles]]`` table is one obstacle (docs/scenarios.md, "Obstacles"):

- ``type = "sphere"``: ``center``, ``radius`` (a disc in the plane of a planar arm);
- ``type = "capsule"``: ``start``, ``end``, ``radius``;
- ``type = "box"``: ``center``, ``size`` (side lengths), optional ``rpy`` [rad];
- ``type = "plane"``: ``normal``, ``point`` (everything below the plane is solid);

with optional ``name`` and ``trajectory = {times = […], positions = […]}`` (the reference
point, the centre or a capsule's start, at those times, linear in between). ``[collision]``
sets ``margin`` [m] (0.02), ``self_collision`` (true on URDF robots), ``link_radius`` [m] of a
planar arm's capsules (0.05), ``pairs_per_instant`` (4), ``instants`` [s] (further instants
with rows, :class:`~predik.cycle.distance.DistanceRows`), ``reach`` [m] (the broad phase,
0.5) and ``srdf`` (a URDF robot's disabled pairs).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..collision.avoidance import CollisionAvoidance
from ..collision.bodies import CollisionBodies, PlanarLinks
from ..collision.scene import CollisionScene
from ..collision.shapes import Box, Capsule, HalfSpace, Obstacle, Sphere, Waypoints
from ..exceptions import InvalidInputError, ScenarioError
from ..robots.base import Robot
from ..robots.planar import PlanarArm
from ..tasks.orientation import rpy_matrix
from ..validation import (
    FloatArray,
    as_flag,
    as_float_array,
    as_integer,
    as_number,
    as_table,
    as_text,
    check_keys,
    located,
)

Table = dict[str, Any]

COLLISION_KEYS = (
    "margin",
    "self_collision",
    "link_radius",
    "pairs_per_instant",
    "instants",
    "reach",
    "srdf",
)
_COMMON_KEYS = ("type", "name", "trajectory")


def _vector(table: Table, key: str) -> FloatArray:
    """A point or a direction: 2 or 3 numbers (the shapes check how many)."""
    return as_float_array(key, table[key], (None,))


def _sphere(table: Table, motion: Waypoints | None, name: str) -> Obstacle:
    radius = as_number("radius", table["radius"])
    return Sphere(_vector(table, "center"), radius, motion=motion, name=name)


def _capsule(table: Table, motion: Waypoints | None, name: str) -> Obstacle:
    radius = as_number("radius", table["radius"])
    start, end = _vector(table, "start"), _vector(table, "end")
    return Capsule(start, end, radius, motion=motion, name=name)


def _box(table: Table, motion: Waypoints | None, name: str) -> Obstacle:
    rotation = rpy_matrix(as_float_array("rpy", table.get("rpy", [0.0, 0.0, 0.0]), (3,)))
    centre, size = _vector(table, "center"), _vector(table, "size")
    return Box(centre, size, rotation, motion=motion, name=name)


def _plane(table: Table, motion: Waypoints | None, name: str) -> Obstacle:
    return HalfSpace(_vector(table, "normal"), _vector(table, "point"), motion=motion, name=name)


# type: (required keys, optional keys, builder)
_OBSTACLE_TYPES: dict[str, tuple[tuple[str, ...], tuple[str, ...], Callable[..., Obstacle]]] = {
    "sphere": (("center", "radius"), (), _sphere),
    "capsule": (("start", "end", "radius"), (), _capsule),
    "box": (("center", "size"), ("rpy",), _box),
    "plane": (("normal", "point"), (), _plane),
}


def build_obstacle(table: Any, where: str, planar: bool = True) -> Obstacle:
    """One ``[[obstacles]]`` table as an :class:`~predik.collision.shapes.Obstacle`.

    Args:
        table: The ``[[obstacles]]`` table.
        where: Its place in the file, for messages (``"[[obstacles]] 2"``).
        planar: The robot is a planar arm: points may have 2 coordinates (z = 0). A URDF
            robot's obstacles need 3 (a 2-D point there is a slip, not the plane z = 0).
    """
    with located(where):
        table = as_table("an obstacle", table)
    kind = table.get("type")
    if not isinstance(kind, str) or kind not in _OBSTACLE_TYPES:
        raise ScenarioError(
            f"{where} needs type = one of {', '.join(map(repr, _OBSTACLE_TYPES))}, got {kind!r}"
        )
    required, optional, builder = _OBSTACLE_TYPES[kind]
    check_keys(table, (*_COMMON_KEYS, *required, *optional), f"{where} ({kind})")
    for key in required:
        if key not in table:
            raise ScenarioError(f"{where} (a {kind}) needs the key {key!r}")
    with located(where):
        name = as_text("name", table.get("name", ""))
        motion = _trajectory(table["trajectory"]) if "trajectory" in table else None
        if not planar:
            _require_3d(table, (*required, *optional))
        return builder(table, motion, name)


_POINT_KEYS = ("center", "start", "end", "normal", "point")


def _require_3d(table: Table, keys: tuple[str, ...]) -> None:
    """A URDF robot lives in 3-D: every point, direction and waypoint has 3 coordinates."""
    for key in keys:
        if key in _POINT_KEYS and np.size(table[key]) != 3:
            raise InvalidInputError(
                f"{key} must have 3 coordinates [m] on a URDF robot (2 are for planar arms, "
                f"z = 0), got {table[key]!r}"
            )
    if "trajectory" in table:
        positions = np.asarray(table["trajectory"]["positions"], dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise InvalidInputError(
                "trajectory positions must have 3 coordinates each [m] on a URDF robot, got "
                f"{table['trajectory']['positions']!r}"
            )


def _trajectory(value: Any) -> Waypoints:
    table = as_table("trajectory", value)
    check_keys(table, ("times", "positions"), "the trajectory")
    if "times" not in table or "positions" not in table:
        raise InvalidInputError(
            "a trajectory needs times = [...] [s] and positions = [[...], ...] [m]"
        )
    return Waypoints(
        as_float_array("trajectory times", table["times"], (None,)),
        as_float_array("trajectory positions", table["positions"]),
    )


def build_collision(
    obstacles: Any, table: Table | None, robot: Robot, urdf_path: Path | None = None
) -> CollisionAvoidance | None:
    """The scenario's collision avoidance; None when the file has neither table.

    Args:
        obstacles: The ``[[obstacles]]`` array (None: none).
        table: ``[collision]`` (None when absent; an empty table asks for the defaults, on a
            URDF robot self-collision).
        robot: The scenario's robot: a planar arm (its links as capsules) or a URDF robot (its
            collision geometry).
        urdf_path: Where relative ``srdf`` paths resolve (the scenario file's folder).
    """
    if obstacles is None and table is None:
        return None
    table = {} if table is None else table
    if obstacles is not None and not isinstance(obstacles, list):
        raise ScenarioError("obstacles must be an array of tables: [[obstacles]] ...")
    check_keys(table, COLLISION_KEYS, "[collision]")
    planar = isinstance(robot, PlanarArm)
    placed = [
        build_obstacle(item, f"[[obstacles]] {i + 1}", planar)
        for i, item in enumerate(obstacles or [])
    ]
    where = "[collision]"
    with located(where):
        urdf = not isinstance(robot, PlanarArm)
        self_collision = as_flag("self_collision", table.get("self_collision", urdf))
        bodies = _bodies(robot, table, self_collision, urdf_path)
        instants = as_float_array("instants", table.get("instants", []), (None,))
        scene = CollisionScene(
            bodies,
            placed,
            self_collision=self_collision,
            reach=as_number("reach", table.get("reach", 0.5)),
        )
        avoidance = CollisionAvoidance(
            scene,
            margin=as_number("margin", table.get("margin", 0.02)),
            pairs_per_instant=as_integer("pairs_per_instant", table.get("pairs_per_instant", 4)),
            instants=tuple(float(t) for t in instants),
        )
    if avoidance.pairs_per_instant < 1:
        raise ScenarioError("[collision] pairs_per_instant must be at least 1")
    return avoidance


def _bodies(
    robot: Robot, table: Table, self_collision: bool, base_dir: Path | None
) -> CollisionBodies:
    """A planar arm's links as capsules, or a URDF robot's collision geometry."""
    if isinstance(robot, PlanarArm):
        if "srdf" in table:
            raise ScenarioError("[collision] srdf applies to URDF robots, not to a planar arm")
        radius = as_float_array("link_radius", table.get("link_radius", 0.05))
        if radius.ndim > 1 or radius.size not in (1, robot.n_joints):
            raise ScenarioError(
                f"[collision] link_radius must be one number or a list of {robot.n_joints} "
                f"(one per link) [m], got {table['link_radius']!r}"
            )
        return PlanarLinks(robot, np.broadcast_to(radius, (robot.n_joints,)), self_collision)
    if "link_radius" in table:
        raise ScenarioError(
            "[collision] link_radius applies to planar arms; a URDF robot's bodies are its "
            "collision geometry"
        )
    from ..collision.urdf import UrdfBodies
    from ..robots.pinocchio import PinocchioRobot

    if not isinstance(robot, PinocchioRobot):
        raise ScenarioError(
            f"collision avoidance needs a planar arm or a URDF robot, got {type(robot).__name__}"
        )
    srdf = None
    if "srdf" in table:
        srdf = Path(as_text("srdf", table["srdf"]))
        if not srdf.is_absolute() and base_dir is not None:
            srdf = base_dir / srdf
        if not srdf.is_file():
            raise ScenarioError(f"[collision] srdf: no such file {str(srdf)!r}")
    return UrdfBodies(robot, srdf=srdf)
