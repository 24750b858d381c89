"""Robots described by URDF (needs the [robots] extra): built-ins, TOML types, the pink baseline.

This module imports Pinocchio, so the tables that name its functions import it on first use:

- the built-in scenarios ``panda-circle`` and ``ur5-line``, in
  :data:`predik.scenarios.builtin._BUILTINS`;
- the TOML robot type ``"urdf"`` (:func:`urdf_robot`) and task type ``"pose"``
  (:func:`pose_task`), in :data:`predik.scenarios.loader._ROBOT_TYPES` and ``_TASK_TYPES``;
- the controller kind ``"pink"`` (:func:`make_pink`: pink's differential IK at velocity level;
  building it raises a clear error when pin-pink is not installed), in
  :data:`predik.scenarios.scenario._CONTROLLERS`.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path as FilePath
from typing import Any, cast

import numpy as np
import pinocchio as pin

from ..collision.avoidance import CollisionAvoidance
from ..collision.scene import CollisionScene
from ..collision.shapes import Sphere
from ..controllers.base import Controller
from ..controllers.pink_ik import PinkController
from ..controllers.predictive import PredictiveConfig
from ..controllers.tuning import Tuning
from ..exceptions import InvalidInputError, ScenarioError
from ..limits.bounds import JointBounds
from ..robots.base import Robot
from ..robots.models import model_info
from ..robots.pinocchio import PinocchioRobot
from ..tasks.orientation import (
    FixedOrientation,
    OrientationReference,
    SlerpOrientation,
    as_rotation,
)
from ..tasks.paths import Circle, Line
from ..tasks.pose import PoseTask
from ..tasks.reference import CartesianReference
from ..tasks.task import PositionTask, Task, check_initial_error
from ..tasks.timing import Trapezoidal
from ..timegrid import TimeGrid
from ..validation import FloatArray, as_float_array, check_keys
from .builtin import OBSTACLE_MARGIN
from .loader import build_path, build_timing, path_keys, text
from .posture import posture_weights
from .scenario import Scenario, assumed_bounds

PANDA_CIRCLE_RADIUS = 0.15  # [m]
PANDA_CIRCLE_DURATION = 4.0  # [s]
UR5_LINE_DISPLACEMENT = (0.0, 0.3, -0.2)  # [m]
UR5_LINE_DURATION = 3.0  # [s]


def panda_circle() -> Scenario:
    """Franka Panda (7 joints, fingers locked) draws a vertical circle, orientation fixed.

    The hand's TCP starts at the Panda's "ready" pose q0 = [0, −π/4, 0, −3π/4, 0, π/2, π/4]
    (at p0 ≈ (0.307, 0, 0.487) m, pointing down) and draws a circle of radius 0.15 m in the
    vertical plane x = p0_x in front of the robot (the y-z plane), centre 0.15 m below p0, once
    in 4 s with a trapezoidal speed (0.5 s acceleration phase, peak 0.27 m/s), keeping its
    orientation. k = 2, 1 kHz, Table 1's 40 prediction instants (0.705 s) and 4 input steps
    ending at 1, 8, 64 and 512 ms (:meth:`TimeGrid.growing`): with Table 1's 30 ms control
    horizon and the zero tail the coast after it runs joint 4 into its limit and 611 of 4000
    cycles must relax the far bounds; steps reaching 512 ms avoid that, and 4 steps track as
    well as 10 with a QP of 28 instead of 70 variables (the numbers: docs/design.md, "Long
    input steps"). The viable tail (:mod:`predik.limits.viability`): every joint can brake to
    rest within its bounds from the end of the control horizon. On this task it gives the zero
    tail's run to the printed digits (no bound is near enough to matter) at the same cost, and
    guarantees what the zero tail only checks for 0.705 s; with Table 1's grid it removes the
    611 relaxed cycles too, but its whole cycle is still 2.2 times longer
    (examples/viable_tail.py). The datasheet's acceleration and jerk limits, position and
    velocity limits from the URDF. The cost is (38)+(41) with q̄ = q0 (the posture pink's
    PostureTask keeps too): with the mid-range q̄ the self-motion toward it drives the joints
    close to the Panda's 2.175 rad/s velocity limit.
    """
    robot = PinocchioRobot.from_model("panda")
    q0 = as_float_array("home", robot_home("panda"), (robot.n_joints,))
    p0, R0 = robot.frame_pose(q0)
    r = PANDA_CIRCLE_RADIUS
    circle = Circle(p0 - [0.0, 0.0, r], r, start_angle=np.pi / 2, basis=[[0, 1, 0], [0, 0, 1]])
    reference = CartesianReference(circle, Trapezoidal(PANDA_CIRCLE_DURATION, 0.5))
    task = PoseTask(robot, reference, FixedOrientation(R0))
    task.check_workspace()
    check_initial_error(task, q0, 1e-9)
    tuning = urdf_tuning(robot, q0)
    return Scenario(
        name="panda-circle",
        description="Franka Panda, circle r = 0.15 m in a vertical plane, orientation fixed, 4 s",
        robot=robot,
        task=task,
        bounds=robot.bounds,
        q0=q0,
        tuning=tuning,
        predictive=PredictiveConfig.from_tuning(
            tuning, order=2, grid=TimeGrid.four_step(1e-3, tail="viable")
        ),
        velocity_rate_limit=True,
        assumed_bounds=assumed_bounds(robot, robot.bounds),
    )


PANDA_OBSTACLE = Sphere(np.array([0.115, 0.288, 0.537]), 0.05, name="ball")
"""The ball of ``panda-obstacle``: beside the forearm where it passes 2.86 s into the circle."""
PANDA_OBSTACLE_REACH = 0.08
"""The broad phase of ``panda-obstacle`` [m]: the margin plus 6 cm (the ball is 14 cm from the
arm at the start, so the first cycles need no distance evaluation)."""


def panda_obstacle() -> Scenario:
    """``panda-circle`` with a ball in the way of the forearm.

    The ball (radius 5 cm) lies where the forearm (``panda_link5``) passes 2.86 s into the
    circle: without distance rows the predictive controller drives the forearm 1.9 cm into it
    (k = 1 and 2), while the hand and fingers stay 11 cm away; at the start it is 14 cm from
    the arm. The bodies are bounding capsules of the URDF's collision meshes, one per link
    (:class:`~predik.collision.urdf.UrdfBodies` with ``shapes="capsules"``: the closed-form
    distances), which contain the meshes, so the meshes keep at least the capsules' clearance;
    margin 2 cm. The elbow can swivel out of the way (the pose task leaves one degree of
    redundancy), within the joints' bounds. Self-collision is not checked here: the capsules
    of links 2 and 5 come within 1.3 cm of each other on this circle (the meshes 7.5 cm), so
    on capsules the margin would stop the circle; self pairs on the meshes are
    ``UrdfBodies(robot)`` with coal, exact but slower (docs/obstacles.md).

    Two settings differ from ``panda-circle``, both because the rows switch on fast near the
    ball: the grid has 10 input steps ending at T, 2T, 4T, … 512T (:meth:`TimeGrid.doubling`;
    on the four-step grid the plan's 7 ms second step changes its velocity at a step boundary
    faster than the next cycle may, and 128 cycles near the ball at k = 1, 22 at k = 2,
    needed their state bounds relaxed), and ``rate_limit`` bounds the jerk at k = 2 (the
    datasheet's).
    """
    from ..collision.urdf import UrdfBodies

    scenario = panda_circle()
    grid = TimeGrid.doubling(1e-3, tail="viable")
    bodies = UrdfBodies(cast(PinocchioRobot, scenario.robot), shapes="capsules")
    reach = PANDA_OBSTACLE_REACH
    scene = CollisionScene(bodies, [PANDA_OBSTACLE], self_collision=False, reach=reach)
    return replace(
        scenario,
        name="panda-obstacle",
        description="Franka Panda's circle with a ball in the way of the forearm",
        predictive=replace(scenario.predictive, grid=grid, rate_limit=True),
        collision=CollisionAvoidance(scene, OBSTACLE_MARGIN, pairs_per_instant=2),
    )


def ur5_line() -> Scenario:
    """UR5 (6 joints) moves its tool flange along a 0.36 m line, position only (redundant by 3).

    From q0 = [0, −π/2, π/2, −π/2, −π/2, 0] the flange origin moves by (0, 0.3, −0.2) m in 3 s
    with a trapezoidal speed (0.5 s acceleration phase); its orientation is free. The joint-range
    term (41) pulls toward q0 (the mid-range of the UR5's ±π joints is its stretched, singular
    configuration). k = 2, 1 kHz, Table 1's horizons with the viable tail (the zero tail's
    run to the printed digits, its cycle 15 % shorter: 48 braking rows at the end of the
    control horizon replace 180 state rows after it, 168 inequality rows instead of 300;
    examples/viable_tail.py); acceleration and jerk bounds are the assumed 15 rad/s² and
    5000 rad/s³ of :mod:`predik.robots.models`.
    """
    robot = PinocchioRobot.from_model("ur5")
    q0 = as_float_array("home", robot_home("ur5"), (robot.n_joints,))
    p0 = robot.position(q0)
    line = Line(p0, p0 + np.asarray(UR5_LINE_DISPLACEMENT))
    task = PositionTask(robot, CartesianReference(line, Trapezoidal(UR5_LINE_DURATION, 0.5)))
    task.check_workspace()
    tuning = urdf_tuning(robot, q0)
    return Scenario(
        name="ur5-line",
        description="UR5, straight line of 0.36 m in 3 s, position only (3 redundant joints)",
        robot=robot,
        task=task,
        bounds=robot.bounds,
        q0=q0,
        tuning=tuning,
        predictive=PredictiveConfig.from_tuning(
            tuning, order=2, grid=TimeGrid.table1(1e-3, tail="viable")
        ),
        velocity_rate_limit=True,
        assumed_bounds=assumed_bounds(robot, robot.bounds),
    )


def robot_home(name: str) -> FloatArray:
    """The nominal configuration of a named model [rad]."""
    return np.asarray(model_info(name).home, dtype=float)


# --- TOML: robot type "urdf" and task type "pose" -------------------------------------------

_URDF_KEYS = (
    "model",
    "urdf",
    "end_effector",
    "frame_type",
    "locked_joints",
    "active_joints",
    "tool_offset",
    "tool_rpy",
    "acceleration",
    "jerk",
    "base_dir",
)


def urdf_robot(table: dict[str, Any]) -> tuple[Robot, JointBounds | None]:
    """``[robot] type = "urdf"``: ``model = "panda"`` or ``urdf = "path.urdf"``, and options.

    Options: ``end_effector`` (required with ``urdf``), ``frame_type`` (to choose among frames
    of one name), ``locked_joints`` or ``active_joints``, ``tool_offset`` [m] and ``tool_rpy``
    [rad] (the TCP in the end-effector frame), ``acceleration`` and ``jerk``.
    """
    where = "[robot] (type 'urdf')"
    check_keys(table, _URDF_KEYS, where)
    if ("model" in table) == ("urdf" in table):
        raise ScenarioError(f"{where} needs exactly one of the keys 'model' and 'urdf'")
    if "locked_joints" in table and "active_joints" in table:
        raise ScenarioError(
            f"{where} gives both 'locked_joints' and 'active_joints'; give one (active_joints "
            "locks every other joint at its neutral position)"
        )
    locked = _locked_joints(table.get("locked_joints"), where)
    active = _active_joints(table.get("active_joints"), where)
    end_effector = table.get("end_effector")
    if end_effector is not None:
        end_effector = text(table, "end_effector", "[robot]")
    frame_type = None if "frame_type" not in table else text(table, "frame_type", "[robot]")
    options: dict[str, Any] = {
        "active_joints": active,
        "frame_type": frame_type,
        "tool_offset": table.get("tool_offset"),
        "tool_rpy": table.get("tool_rpy"),
    }
    if "model" in table:
        robot = PinocchioRobot.from_model(
            text(table, "model", "[robot]"),
            end_effector,
            locked,
            table.get("acceleration"),
            table.get("jerk"),
            **options,
        )
    else:
        if end_effector is None:
            raise ScenarioError(f"{where} with 'urdf' needs the key 'end_effector'")
        given = text(table, "urdf", "[robot]")
        if not given.strip():  # "" would read as the scenario file's folder
            raise ScenarioError(f"{where} urdf must name a URDF file, got {given!r}")
        path = FilePath(given)
        if not path.is_absolute() and "base_dir" in table:
            path = FilePath(str(table["base_dir"])) / path
        robot = PinocchioRobot(
            path,
            end_effector,
            locked or (),
            table.get("acceleration"),
            table.get("jerk"),
            **options,
        )
    return robot, robot.bounds


def _active_joints(value: Any, where: str) -> list[str] | None:
    """``active_joints``: a list of joint names (the others are locked)."""
    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(name, str) for name in value):
        raise ScenarioError(f"{where} active_joints must be a list of joint names, got {value!r}")
    return value


def _locked_joints(value: Any, where: str) -> list[str] | dict[str, Any] | None:
    """``locked_joints``: a list of joint names or a table name = position [rad or m]."""
    if value is None:
        return None
    if not isinstance(value, list | dict) or not all(isinstance(name, str) for name in value):
        raise ScenarioError(
            f"{where} locked_joints must be a list of joint names or a table name = position, "
            f"got {value!r}"
        )
    return value


_POSE_KEYS = ("axes", "rotation_axes", "orientation", "rpy", "orientation_end", "rpy_end")


def _rotation(table: dict[str, Any], matrix_key: str, rpy_key: str) -> FloatArray | None:
    """A rotation given as a 3×3 matrix or as roll-pitch-yaw angles [rad] (R = Rz Ry Rx)."""
    if matrix_key in table and rpy_key in table:
        raise ScenarioError(f"[task] gives both {matrix_key!r} and {rpy_key!r}")
    if matrix_key in table:
        return as_rotation(matrix_key, table[matrix_key])
    if rpy_key in table:
        rpy = as_float_array(rpy_key, table[rpy_key], (3,))
        return np.asarray(pin.rpy.rpyToMatrix(rpy), dtype=float)
    return None


def pose_task(table: dict[str, Any], robot: Robot) -> Task:
    """``[task] type = "pose"``: a 3-D path with a timing law and a fixed or slerped orientation.

    Keys: the path and timing keys of a position task, ``orientation`` (3×3) or ``rpy`` [rad]
    (required), optionally ``orientation_end`` or ``rpy_end`` (slerp with the same timing law),
    ``axes`` and ``rotation_axes``.
    """
    where = "[task] (type 'pose')"
    check_keys(table, (*path_keys(table), *_POSE_KEYS), where)
    if not isinstance(robot, PinocchioRobot):
        raise ScenarioError(f"{where} needs a robot of type 'urdf', got {robot!r}")
    timing = build_timing(table, where)
    reference = CartesianReference(build_path(table, where), timing)
    start = _rotation(table, "orientation", "rpy")
    if start is None:
        raise ScenarioError(f"{where} needs the key 'orientation' (3×3 matrix) or 'rpy' [rad]")
    end = _rotation(table, "orientation_end", "rpy_end")
    orientation: OrientationReference = (
        FixedOrientation(start) if end is None else SlerpOrientation(start, end, timing)
    )
    return _PoseTaskWithStart(
        robot, reference, orientation, table.get("axes"), table.get("rotation_axes")
    )


class _PoseTaskWithStart(PoseTask):
    """A pose task that can find its initial configuration (for TOML files without ``q``)."""

    robot: PinocchioRobot

    def initial_configuration(self, bounds: JointBounds, tolerance: float) -> FloatArray:
        """Inverse kinematics of the start pose within ``bounds``, first from mid-range.

        Args:
            bounds: The scenario's bounds (narrower than the URDF's, maybe).
            tolerance: Largest accepted pose error (m and rad alike): the controllers'
                ``start_tolerance``.

        Raises:
            WorkspaceError: If the start pose is not reached; the message names the pose.
        """
        p0 = self.position.evaluate(0.0)[0]
        R0 = self.orientation.evaluate(0.0)[0]
        return self.robot.inverse_kinematics(
            p0, R0, bounds.mid_range, tolerance, bounds=bounds, restarts=_IK_RESTARTS
        )


_IK_RESTARTS = 20  # further starts of the start pose's inverse kinematics after mid-range


# --- the pink baseline --------------------------------------------------------------------


def make_pink(scenario: Scenario, order: int | None) -> Controller:
    """The pink baseline, at velocity level (``order`` must be 1 or None).

    With ``scenario.collision``, pink's ``SelfCollisionBarrier`` on its obstacles, bodies,
    self-collision pairs and margin (:mod:`predik.controllers.pink_ik`).
    """
    if order not in (None, 1):
        raise InvalidInputError(f"pink is a velocity-level method: order must be 1, got {order!r}")
    if not isinstance(scenario.robot, PinocchioRobot):
        raise InvalidInputError(
            f"the pink baseline needs a URDF robot, scenario {scenario.name!r} has "
            f"{scenario.robot!r}"
        )
    tuning = scenario.tuning
    posture = scenario.q0 if tuning.range_reference is None else tuning.range_reference
    # The scenario's bounds and start tolerance, as every controller of a comparison gets; the
    # rate of the velocity bounded as predik's k = 1 controllers bound it on URDF robots.
    return PinkController(
        scenario.robot,
        scenario.task,
        scenario.bounds,
        tuning.sample_time,
        posture=posture,
        start_tolerance=tuning.start_tolerance,
        acceleration_limit=scenario.velocity_rate_limit,
        collision=scenario.collision,  # its barrier on the same pairs and margin as predik's
    )


def urdf_tuning(robot: PinocchioRobot, q0: FloatArray) -> Tuning:
    """The URDF built-ins' tuning: 1 kHz, λ = 5·10⁻³ (Table 1), q̄ = q0 with range weights.

    See docs/design.md, "The posture".
    """
    return Tuning(
        sample_time=1e-3,
        input_weight=5e-3,
        range_weight=posture_weights(robot, robot.bounds),
        range_reference=q0,
    )
