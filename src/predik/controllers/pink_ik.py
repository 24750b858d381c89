"""pink (PyPI ``pin-pink``) differential IK as a peer baseline, behind the Controller interface.

One local QP per cycle, as pink's users run it: a ``FrameTask`` on the end effector whose target
is the reference pose one sample ahead, x_d(t + T) (on a stream of targets,
:mod:`predik.tasks.streaming`, the latest raw target: pink's users servo to it with no
trajectory generator), with gain 1 (the whole error is corrected in one step), a
``PostureTask`` toward the initial configuration (or the scenario's q̄), pink's
``ConfigurationLimit`` and ``VelocityLimit``, solved by DAQP through qpsolvers. The limits are
the ``bounds`` given (a scenario's ``[bounds]``, not the URDF's: every controller of a
comparison gets the same), written into a copy of the model that pink reads them from; with
``acceleration_limit`` pink's ``AccelerationLimit`` (with its braking-distance rows) bounds the
velocity's rate too, as predik's k = 1 controllers do on URDF robots. The command is the joint
velocity (order k = 1): pink has no jerk bound to enforce, so the metrics show the jerks (and,
without ``acceleration_limit``, the accelerations) it produces, as finite differences.

With a scenario's ``collision`` (:class:`~predik.collision.avoidance.CollisionAvoidance`) pink
gets its ``SelfCollisionBarrier`` on the same pairs predik checks (:mod:`.peer_collision`): a
Pinocchio collision model of the scene's bodies (the same coal shapes at the same placements:
the meshes' convex hulls, or the bounding capsules of ``UrdfBodies(shapes="capsules")``) with
every obstacle added as a geometry object fixed to the universe (joint 0), the pairs (moving
body, obstacle) and, when the scene checks self-collision, ``UrdfBodies.self_pairs`` (the SRDF's
disabled pairs and adjacent links excluded). The barrier is h = d − d_min with d_min the margin,
on the ``pairs_per_instant`` nearest pairs (as predik's rows per instant), gain γ =
:data:`~.peer_collision.PINK_BARRIER_GAIN` = 20 /s (pink's whole-body collision example) and no
safe-displacement cost (:data:`~.peer_collision.PINK_SAFE_DISPLACEMENT_GAIN`). A moving
obstacle's geometry placement is set to ``obstacle.placement(t)`` every cycle, and the barrier's
cache is cleared every cycle (pink keeps h and J_h while q stays within ``np.allclose`` of the
last q, which would freeze a moving obstacle in front of a slow arm). A barrier is no hard
guarantee: the rows are linear in Δq about the measured q, one step long, and blind to the
obstacle's own motion; the scenario's ``clearance_min`` reports what pink kept.

pink is optional: :data:`PINK_AVAILABLE` is False when it is not installed, and building
:class:`PinkController` then raises :class:`~predik.exceptions.InvalidInputError` saying how to
install it.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..collision.avoidance import CollisionAvoidance
from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..limits.bounds import JointBounds
from ..robots.pinocchio import PinocchioRobot
from ..tasks.orientation import OrientationReference
from ..tasks.pose import PoseTask
from ..tasks.streaming import StreamingPoseTask, StreamingPositionTask
from ..tasks.task import PositionTask, Task, check_initial_error
from ..validation import FloatArray, as_float_array, as_positive_float
from .base import Controller, StepResult, as_initial_state, cycle_time
from .peer_collision import (
    PINK_BARRIER_GAIN,
    PINK_SAFE_DISPLACEMENT_GAIN,
    body_links,
    collision_geometry,
    urdf_bodies,
)

try:
    import pink
    from pink.barriers import SelfCollisionBarrier
    from pink.exceptions import PinkError
    from pink.limits import AccelerationLimit, ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask, PostureTask

    PINK_AVAILABLE = True
except ImportError:  # pragma: no cover - depends on the installation
    PINK_AVAILABLE = False

PINK_MISSING = (
    "the pink baseline needs the pin-pink package, which is not installed: "
    "pip install 'predik[robots]' (or pip install pin-pink)"
)


PINK_SOLVER_SETTINGS: dict[str, Any] = {"primal_tol": 1e-10}
"""DAQP settings of the pink baseline: pink's QP is in displacements Δq = q̇ T, so DAQP's
default primal tolerance (1e-6) would read as 1e-6 / T on the velocity bounds."""


class PinkController(Controller):
    """pink's differential IK at velocity level (k = 1) on a Pinocchio robot.

    Args:
        robot: The robot (its reduced Pinocchio model is the one pink sees).
        task: A :class:`~predik.tasks.pose.PoseTask` or a 3-D
            :class:`~predik.tasks.task.PositionTask` on ``robot`` with every axis selected (pink
            weighs its errors in the frame's local axes, so a world-axis selection has no
            equivalent).
        bounds: Joint bounds that pink enforces: position (``ConfigurationLimit``), velocity
            (``VelocityLimit``; an asymmetric range as its narrower side, pink's limit being
            symmetric) and with ``acceleration_limit`` acceleration; the metrics and the start
            check use them too.
        sample_time: T [s], the ``dt`` of pink's QP.
        posture: Target of the posture task; default the initial configuration of each run.
        position_cost: FrameTask position cost [cost/m].
        orientation_cost: FrameTask orientation cost [cost/rad] (0 for a position task).
        posture_cost: PostureTask cost [cost/rad].
        solver: qpsolvers backend.
        solver_settings: Settings passed to the backend through ``pink.solve_ik`` (default
            :data:`PINK_SOLVER_SETTINGS` for DAQP: a primal tolerance of 1e-10 on Δq = q̇ T,
            whose default 1e-6 would let q̇ exceed its bound by 1e-6 / T = 10⁻³ rad/s and q̈
            by 1e-6 / T² = 1 rad/s² at 1 kHz).
        start_tolerance: Largest accepted task error at the initial state (m and rad).
        acceleration_limit: Also bound q̈ by ``bounds`` (pink's ``AccelerationLimit``).
        collision: Obstacles (and self-collision pairs) to keep ``collision.margin`` away
            from, with pink's ``SelfCollisionBarrier`` (see the module docstring); its scene's
            bodies must be :class:`~predik.collision.urdf.UrdfBodies` of ``robot``. None: no
            barrier.

    Raises:
        InvalidInputError: If pink is not installed, the task is not one of the above, or
            the collision scene is not on the robot's URDF geometry.
    """

    name = "pink"

    def __init__(
        self,
        robot: PinocchioRobot,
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
        acceleration_limit: bool = False,
        collision: CollisionAvoidance | None = None,
    ) -> None:
        if not PINK_AVAILABLE:
            raise InvalidInputError(PINK_MISSING)
        if not isinstance(robot, PinocchioRobot):
            raise InvalidInputError(
                f"the pink baseline needs a PinocchioRobot, got {type(robot).__name__}"
            )
        self._rotation_of: OrientationReference | None = None
        if isinstance(task, PoseTask) and task.dim == 6 and task.robot is robot:
            self._position_of, self._rotation_of = task.position, task.orientation
        elif isinstance(task, PositionTask) and task.dim == 3 and task.robot is robot:
            self._position_of = task.reference
            orientation_cost = 0.0
        else:
            raise InvalidInputError(
                "the pink baseline tracks a 6-row PoseTask or a 3-row PositionTask on the same "
                f"robot, got {task!r}"
            )
        self.robot, self.task, self.bounds = robot, task, bounds
        self.order = 1
        self.sample_time = as_positive_float("sample_time", sample_time)
        self._posture = (
            None if posture is None else as_float_array("posture", posture, (robot.n_joints,))
        )
        self.solver = solver
        if solver_settings is None:
            solver_settings = dict(PINK_SOLVER_SETTINGS) if solver == "daqp" else {}
        self.solver_settings = dict(solver_settings)
        self._frame_task = FrameTask(
            robot.frame_name,  # unique: a tool offset's TCP frame, or an ambiguous name's alias
            position_cost=as_positive_float("position_cost", position_cost),
            orientation_cost=as_positive_float(
                "orientation_cost", orientation_cost, allow_zero=True
            ),
        )
        self._posture_task = PostureTask(cost=as_positive_float("posture_cost", posture_cost))
        self.start_tolerance = as_positive_float("start_tolerance", start_tolerance)
        self._model = _bounded_model(robot.model, bounds)
        self._limits: list[Any] = [ConfigurationLimit(self._model), VelocityLimit(self._model)]
        self._acceleration: Any = None
        if acceleration_limit:
            self._acceleration = AccelerationLimit(self._model, _symmetric(bounds.of(2)))
            self._limits.append(self._acceleration)
        self._data = self._model.createData()
        self._configuration: Any = None
        self._size = {"variables": robot.n_joints, "equalities": 0, "inequalities": 0}
        self.collision = collision
        self._barriers: list[Any] = []
        self._geometry: Any = None
        self._obstacle_objects: list[int] = []  # geometry object index of each obstacle
        if collision is not None:
            self._geometry, self._obstacle_objects = _collision_model(robot, collision)
            self._barriers.append(
                SelfCollisionBarrier(
                    n_collision_pairs=min(
                        collision.pairs_per_instant, len(self._geometry.collisionPairs)
                    ),
                    gain=PINK_BARRIER_GAIN,
                    safe_displacement_gain=PINK_SAFE_DISPLACEMENT_GAIN,
                    d_min=float(collision.margin),
                )
            )

    def __repr__(self) -> str:
        return f"PinkController(robot={self.robot!r}, solver={self.solver!r})"

    def qp_size(self) -> dict[str, int]:
        """Variables (n), equalities (none) and the inequality rows of pink's limits."""
        return dict(self._size)

    def _place_obstacles(self, t: float) -> None:
        """The obstacles' geometry objects at ``obstacle.placement(t)``; barrier caches cleared."""
        if self.collision is None:
            return
        for obstacle, index in zip(
            self.collision.scene.obstacles, self._obstacle_objects, strict=True
        ):
            rotation, position = obstacle.placement(t)
            self._geometry.geometryObjects[index].placement = pin.SE3(rotation, position)
        for barrier in self._barriers:
            barrier._Barrier__q_cache = None  # pink's cache is keyed on q alone

    def _target(self, t: float) -> Any:
        """The reference pose at t as a ``pinocchio.SE3``.

        On a stream (:mod:`predik.tasks.streaming`) the latest raw target received by t, as
        pink's users servo to it (no trajectory generator between the device and the IK).
        """
        if isinstance(self.task, StreamingPoseTask | StreamingPositionTask):
            position, streamed = self.task.latest_target(t)
            rotation = np.eye(3) if streamed is None else streamed
            return pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))
        position = self._position_of.evaluate(t)[0]
        rotation = np.eye(3) if self._rotation_of is None else self._rotation_of.evaluate(t)[0]
        return pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Check the start (bounds, task error) and set the posture target."""
        t0 = cycle_time(t0, "t0")
        q0 = as_initial_state(xi0, self.bounds, 1)
        check_initial_error(self.task, q0, self.start_tolerance, t0)
        posture = q0 if self._posture is None else self._posture
        # Pinocchio's configurations: (cos θ, sin θ) for a continuous joint.
        self._posture_task.set_target(self.robot.to_configuration(posture))
        if self._acceleration is not None:  # starts at rest
            self._acceleration.set_last_integration(np.zeros(self.n_joints), self.sample_time)
        self._place_obstacles(t0)
        self._configuration = pink.Configuration(
            self._model,
            self._data,
            self.robot.to_configuration(q0),
            copy_data=False,
            collision_model=self._geometry,
        )
        self._frame_task.set_target(self._target(t0 + self.sample_time))
        problem = pink.build_ik(
            self._configuration,
            (self._frame_task, self._posture_task),
            self.sample_time,
            limits=self._limits,
            barriers=self._barriers,
        )
        self._size["inequalities"] = 0 if problem.G is None else int(problem.G.shape[0])
        self._start(t0)

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """Solve pink's ``solve_ik`` toward the reference at t + T; the velocity is the command."""
        start, state = self._begin_cycle(xi, t)
        if state is None or self._configuration is None:
            return self._fault("state measurement contains NaN or inf", start)
        self._place_obstacles(t)
        self._configuration.update(self.robot.to_configuration(state[:, 0]))
        self._frame_task.set_target(self._target(t + self.sample_time))
        try:
            velocity: FloatArray = pink.solve_ik(
                self._configuration,
                (self._frame_task, self._posture_task),
                self.sample_time,
                solver=self.solver,
                limits=self._limits,
                barriers=self._barriers,
                **self.solver_settings,
            )
        except PinkError as error:
            return self._fault(f"pink failed: {error}", start)
        if self._acceleration is not None:
            self._acceleration.set_last_integration(velocity, self.sample_time)
        total = time.perf_counter() - start
        return StepResult(
            command=np.asarray(velocity, dtype=float),
            level=Level.NOMINAL,
            status="optimal",
            iterations=0,
            solves=1,
            build_time=total,
        )

    def _fault(self, reason: str, start: float) -> StepResult:
        """Stop the joints (the velocity-level braking command) and flag the cycle."""
        return self._brake(reason, start, None, solves=1)


_NO_LIMIT = 1e30  # pink reads a limit at or beyond 1e20 as none


def _collision_model(robot: PinocchioRobot, collision: CollisionAvoidance) -> tuple[Any, list[int]]:
    """The robot's collision model with the obstacles and the checked pairs (module docstring).

    Returns the ``pinocchio.GeometryModel`` and the geometry object index of each obstacle.
    """
    bodies = urdf_bodies(collision, robot, "pink")
    geometry = collision_geometry(bodies)
    links = body_links(bodies)
    n_bodies = len(bodies.names)
    obstacles = []
    for index, obstacle in enumerate(collision.scene.obstacles):
        rotation, position = obstacle.placement(0.0)
        item = pin.GeometryObject(
            f"predik_obstacle_{index}", 0, 0, pin.SE3(rotation, position), obstacle.geometry()
        )
        obstacles.append(int(geometry.addGeometryObject(item)))
    moving = [
        b for b, item in enumerate(geometry.geometryObjects) if b < n_bodies and item.parentJoint
    ]
    for body in moving:
        for index in obstacles:
            geometry.addCollisionPair(pin.CollisionPair(body, index))
    if collision.scene.self_collision:
        for first, second in bodies.self_pairs:
            geometry.addCollisionPair(pin.CollisionPair(first, second))
    if len(geometry.collisionPairs) == 0:
        raise InvalidInputError(
            f"no pair of {robot!r}'s moving bodies ({', '.join(links)}) to keep clear: the "
            "scene has no obstacle and no self-collision pair"
        )
    return geometry, obstacles


def _symmetric(limits: tuple[FloatArray, FloatArray]) -> FloatArray:
    """A symmetric limit within ``[lo, hi]``: the narrower side (pink's limits are ±v)."""
    lo, hi = limits
    return np.minimum(np.minimum(-lo, hi), _NO_LIMIT)


def _bounded_model(model: Any, bounds: JointBounds) -> Any:
    """A copy of ``model`` whose position and velocity limits are ``bounds``.

    pink's ``ConfigurationLimit`` and ``VelocityLimit`` read the model's; a joint unbounded in
    ``bounds`` gets a limit pink reads as none. Joints whose configuration is not one number
    (a continuous joint's cos and sin) keep the model's position limits (they have none).
    """
    copy = model.copy()
    lo, hi = bounds.of(0)
    velocity = _symmetric(bounds.of(1))
    for joint in list(copy.joints)[1:]:
        q_index, v_index = int(joint.idx_q), int(joint.idx_v)
        copy.velocityLimit[v_index] = velocity[v_index]
        if int(joint.nq) == 1 and int(joint.nv) == 1:
            copy.lowerPositionLimit[q_index] = max(float(lo[v_index]), -_NO_LIMIT)
            copy.upperPositionLimit[q_index] = min(float(hi[v_index]), _NO_LIMIT)
    return copy
