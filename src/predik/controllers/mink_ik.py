"""mink (MuJoCo differential IK) as a peer baseline, behind the Controller interface.

Configured as the pink baseline (:mod:`.pink_ik`) and as mink's users run it: one QP per cycle
with a ``FrameTask`` on the end-effector site whose target is the reference pose one sample
ahead, x_d(t + T), gain 1, a ``PostureTask`` toward the scenario's q̄ (or the initial
configuration), mink's ``ConfigurationLimit`` and ``VelocityLimit``, solved by DAQP through
qpsolvers. It runs on the robot's MuJoCo model (:func:`~predik.robots.mujoco.mujoco_model`, the
same as the MuJoCo plant's), whose joint ranges are set to the ``bounds`` given (every
controller of a comparison gets the same). The command is the joint velocity (k = 1); mink has
no acceleration or jerk limit, so the metrics show what it produces as finite differences.

With a scenario's ``collision`` (:class:`~predik.collision.avoidance.CollisionAvoidance`) mink
gets its ``CollisionAvoidanceLimit`` on the same pairs predik checks (:mod:`.peer_collision`): the
model must hold the scene's obstacles as mocap geoms (``mujoco_model(robot, obstacles=...)``),
and the limit's geom pairs are (every geom of the robot's links, each obstacle's geom) and, when
the scene checks self-collision, the link pairs of ``UrdfBodies.self_pairs`` (the SRDF's
disabled pairs and adjacent links excluded; mink drops the pairs of welded or parent-child
bodies itself, e.g. the base link and the obstacles). ``minimum_distance_from_collisions`` is
the margin, ``collision_detection_distance`` the margin + :data:`~.peer_collision.DETECTION_RANGE`
(0.1 m), the gain mink's default (:data:`~.peer_collision.MINK_COLLISION_GAIN`, 0.85). MuJoCo
measures the same convex hulls of the collision meshes as predik's scene (``mj_geomDistance``);
with ``UrdfBodies(shapes="capsules")`` the scene's bounding capsules are added to the model as
geoms of their links (``body_shapes=``, :func:`~.peer_collision.mujoco_body_shapes`) and the
pairs are theirs, one geom per body.
A moving obstacle's mocap body is posed at ``obstacle.placement(t)`` in mink's configuration
every cycle before its kinematics run. The limit is one step long and blind to the obstacle's
own motion, so it is no hard guarantee; the scenario's ``clearance_min`` reports what mink kept.

mink is optional (the [mujoco] extra): :data:`MINK_AVAILABLE` is False when it is not
installed, and building :class:`MinkController` then raises
:class:`~predik.exceptions.InvalidInputError` saying how to install it.
"""

from __future__ import annotations

import copy
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..collision.avoidance import CollisionAvoidance
from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..limits.bounds import JointBounds
from ..robots.mujoco import END_EFFECTOR_SITE, MujocoModel
from ..tasks.orientation import OrientationReference
from ..tasks.pose import PoseTask
from ..tasks.task import PositionTask, Task, check_initial_error
from ..validation import FloatArray, as_float_array, as_positive_float
from .base import Controller, StepResult, as_initial_state, cycle_time
from .peer_collision import (
    DETECTION_RANGE,
    MINK_COLLISION_GAIN,
    body_links,
    urdf_bodies,
)

try:
    import mink
    from mink.exceptions import MinkError

    MINK_AVAILABLE = True
except ImportError:  # pragma: no cover - depends on the installation
    MINK_AVAILABLE = False

MINK_MISSING = (
    "the mink baseline needs the mink and mujoco packages, which are not installed: "
    "pip install 'predik[mujoco]'"
)

MINK_SOLVER_SETTINGS: dict[str, Any] = {"primal_tol": 1e-10}
"""DAQP settings of the mink baseline (as pink's: its QP is in displacements Δq = q̇ T)."""


class MinkController(Controller):
    """mink's differential IK at velocity level (k = 1) on a robot's MuJoCo model.

    Args:
        model: The robot's MuJoCo model (its site :data:`END_EFFECTOR_SITE` is the task's frame).
        task: A :class:`~predik.tasks.pose.PoseTask` or a 3-D
            :class:`~predik.tasks.task.PositionTask` with every axis selected, on the robot of
            ``model``.
        bounds: Joint bounds: position (``ConfigurationLimit``, through the model's joint
            ranges) and velocity (``VelocityLimit``; an asymmetric range as its narrower side,
            mink's limit being symmetric); the metrics and the start check use them too.
        sample_time: T [s], the ``dt`` of mink's QP.
        posture: Target of the posture task; default the initial configuration of each run.
        position_cost: FrameTask position cost [cost/m].
        orientation_cost: FrameTask orientation cost [cost/rad] (0 for a position task).
        posture_cost: PostureTask cost [cost/rad].
        solver: qpsolvers backend.
        solver_settings: Settings passed to the backend (default :data:`MINK_SOLVER_SETTINGS`
            for DAQP).
        start_tolerance: Largest accepted task error at the initial state (m and rad).
        collision: Obstacles (and self-collision pairs) to keep ``collision.margin`` away
            from, with mink's ``CollisionAvoidanceLimit`` (see the module docstring); ``model``
            must hold its scene's obstacles (and, for bounding capsules, their geoms), and its
            bodies must be :class:`~predik.collision.urdf.UrdfBodies`. None: no collision
            limit.

    Raises:
        InvalidInputError: If mink is not installed, the model's joints differ from the
            bounds', the task is not one of the above, or the model lacks the scene's
            obstacles or bodies.
    """

    name = "mink"

    def __init__(
        self,
        model: MujocoModel,
        task: Task,
        bounds: JointBounds,
        sample_time: float,
        posture: ArrayLike | None = None,
        position_cost: float = 1.0,
        orientation_cost: float = 1.0,
        posture_cost: float = 1e-3,
        solver: str = "daqp",
        solver_settings: dict[str, Any] | None = None,
        start_tolerance: float = 1e-3,
        collision: CollisionAvoidance | None = None,
    ) -> None:
        if not MINK_AVAILABLE:
            raise InvalidInputError(MINK_MISSING)
        if model.n_joints != bounds.n_joints:
            raise InvalidInputError(
                f"the MuJoCo model has {model.n_joints} joints, the bounds {bounds.n_joints}"
            )
        self._rotation_of: OrientationReference | None = None
        if isinstance(task, PoseTask) and task.dim == 6:
            self._position_of, self._rotation_of = task.position, task.orientation
        elif isinstance(task, PositionTask) and task.dim == 3:
            self._position_of = task.reference
            orientation_cost = 0.0
        else:
            raise InvalidInputError(
                f"the mink baseline tracks a 6-row PoseTask or a 3-row PositionTask, got {task!r}"
            )
        self.task, self.bounds = task, bounds
        self.order = 1
        self.sample_time = as_positive_float("sample_time", sample_time)
        n = bounds.n_joints
        self._posture = None if posture is None else as_float_array("posture", posture, (n,))
        self.solver = solver
        if solver_settings is None:
            solver_settings = dict(MINK_SOLVER_SETTINGS) if solver == "daqp" else {}
        self.solver_settings = dict(solver_settings)
        self.start_tolerance = as_positive_float("start_tolerance", start_tolerance)
        self._mujoco = model
        self._model = _bounded_model(model, bounds)
        self._frame_task = mink.FrameTask(
            END_EFFECTOR_SITE,
            "site",
            position_cost=as_positive_float("position_cost", position_cost),
            orientation_cost=as_positive_float(
                "orientation_cost", orientation_cost, allow_zero=True
            ),
        )
        self._posture_task = mink.PostureTask(
            self._model, cost=as_positive_float("posture_cost", posture_cost)
        )
        lo, hi = bounds.of(1)
        velocity = np.minimum(-lo, hi)
        self._limits = [
            mink.ConfigurationLimit(self._model),
            mink.VelocityLimit(
                self._model,
                {
                    name: float(v)
                    for name, v in zip(model.joint_names, velocity, strict=True)
                    if np.isfinite(v)
                },
            ),
        ]
        self.collision = collision
        if collision is not None:
            self._limits.append(_collision_limit(model, self._model, collision))
        self._configuration = mink.Configuration(self._model)
        self._q = np.zeros(self._model.nq)
        self._size = {"variables": n, "equalities": 0, "inequalities": 0}

    def __repr__(self) -> str:
        return f"MinkController(n_joints={self.n_joints}, solver={self.solver!r})"

    def qp_size(self) -> dict[str, int]:
        """Variables (n), equalities (none) and the inequality rows of mink's limits."""
        return dict(self._size)

    def _target(self, t: float) -> Any:
        """The reference pose at t as a ``mink.SE3``."""
        position = np.asarray(self._position_of.evaluate(t)[0], dtype=float)
        rotation = np.eye(3) if self._rotation_of is None else self._rotation_of.evaluate(t)[0]
        return mink.SE3.from_rotation_and_translation(
            mink.SO3.from_matrix(np.asarray(rotation, dtype=float)), position
        )

    def _update(self, q: FloatArray) -> None:
        """Mink's configuration at predik's q (mapped to MuJoCo's qpos)."""
        self._q[self._mujoco.qpos_index] = q
        self._configuration.update(self._q)

    def _update_at(self, q: FloatArray, t: float) -> None:
        """As :meth:`_update`, the obstacles posed at t first."""
        if self.collision is not None:
            self._mujoco.place_obstacles(self._configuration.data, t)
        self._update(q)

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Check the start (bounds, task error) and set the posture target."""
        t0 = cycle_time(t0, "t0")
        q0 = as_initial_state(xi0, self.bounds, 1)
        check_initial_error(self.task, q0, self.start_tolerance, t0)
        posture = np.zeros(self._model.nq)
        posture[self._mujoco.qpos_index] = q0 if self._posture is None else self._posture
        self._posture_task.set_target(posture)
        self._update_at(q0, t0)
        self._frame_task.set_target(self._target(t0 + self.sample_time))
        problem = mink.build_ik(
            self._configuration,
            (self._frame_task, self._posture_task),
            self.sample_time,
            limits=self._limits,
        )
        self._size["inequalities"] = 0 if problem.G is None else int(problem.G.shape[0])
        self._start(t0)

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """Solve mink's ``solve_ik`` toward the reference at t + T; the velocity is the command."""
        start, state = self._begin_cycle(xi, t)
        if state is None:
            return self._brake("state measurement contains NaN or inf", start, None, solves=1)
        self._update_at(state[:, 0], t)
        self._frame_task.set_target(self._target(t + self.sample_time))
        try:
            velocity = mink.solve_ik(
                self._configuration,
                (self._frame_task, self._posture_task),
                self.sample_time,
                self.solver,
                limits=self._limits,
                **self.solver_settings,
            )
        except MinkError as error:
            return self._brake(f"mink failed: {error}", start, None, solves=1)
        total = time.perf_counter() - start
        return StepResult(
            command=np.asarray(velocity, dtype=float)[self._mujoco.dof_index],
            level=Level.NOMINAL,
            status="optimal",
            iterations=0,
            solves=1,
            build_time=total,
        )


def _collision_limit(model: MujocoModel, bounded: Any, collision: CollisionAvoidance) -> Any:
    """A ``mink.CollisionAvoidanceLimit`` on ``bounded`` for the scene's pairs (see the module).

    Raises:
        InvalidInputError: If ``model`` does not hold the scene's obstacles, or its robot has
            no geom on a link the scene checks.
    """
    obstacles = tuple(collision.scene.obstacles)
    if len(model.obstacles) != len(obstacles) or any(
        a is not b for a, b in zip(model.obstacles, obstacles, strict=False)
    ):
        raise InvalidInputError(
            f"the MuJoCo model holds {len(model.obstacles)} obstacles, the collision scene "
            f"{len(obstacles)} others: build it with mujoco_model(robot, "
            "obstacles=collision.scene.obstacles)"
        )
    bodies = urdf_bodies(collision, None, "mink")
    if bodies.shapes == "capsules":  # the scene's capsules, one geom per body
        if len(model.body_geoms) != len(bodies.names):
            raise InvalidInputError(
                f"the collision scene's {len(bodies.names)} bounding capsules need as many body "
                f"geoms in the MuJoCo model, it has {len(model.body_geoms)}: build it with "
                "mujoco_model(robot, body_shapes=mujoco_body_shapes(collision))"
            )
        groups = [[geom] for geom in model.body_geoms]
    else:  # the URDF's meshes: MuJoCo's geoms of each body's link
        by_link: dict[str, list[int]] = {}
        for geom in model.robot_geoms():
            body = str(model.model.body(model.model.geom_bodyid[geom]).name)
            by_link.setdefault(body, []).append(geom)
        links = body_links(bodies)
        missing = sorted(set(links) - set(by_link))
        if missing:
            raise InvalidInputError(
                f"the MuJoCo model has no geom on links {missing} that the collision scene checks"
            )
        groups = [by_link[link] for link in links]
    robot_geoms = sorted({geom for group in groups for geom in group})
    pairs: list[tuple[list[int], list[int]]] = [
        (robot_geoms, [geom]) for geom in model.obstacle_geoms
    ]
    if collision.scene.self_collision:
        pairs += [(groups[i], groups[j]) for i, j in bodies.self_pairs]
    margin = float(collision.margin)
    return mink.CollisionAvoidanceLimit(
        bounded,
        pairs,
        gain=MINK_COLLISION_GAIN,
        minimum_distance_from_collisions=margin,
        collision_detection_distance=margin + DETECTION_RANGE,
    )


def _bounded_model(model: MujocoModel, bounds: JointBounds) -> Any:
    """A copy of the MuJoCo model whose joint ranges are the position ``bounds``.

    mink's ``ConfigurationLimit`` reads ``jnt_range`` of the limited joints; a joint unbounded
    in ``bounds`` is made unlimited.
    """
    bounded = copy.deepcopy(model.model)
    lo, hi = bounds.of(0)
    for i, name in enumerate(model.joint_names):
        joint = bounded.joint(name)
        finite = bool(np.isfinite(lo[i]) and np.isfinite(hi[i]))
        bounded.jnt_limited[joint.id] = finite
        if finite:
            bounded.jnt_range[joint.id] = [lo[i], hi[i]]
    return bounded
