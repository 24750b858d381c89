"""pink (PyPI ``pin-pink``) differential IK as a peer baseline, behind the Controller interface.

One local QP per cycle, as pink's users run it: a ``FrameTask`` on the end effector whose target
is the reference pose one sample ahead, x_d(t + T), with gain 1 (the whole error is corrected
in one step), a ``PostureTask`` toward the initial configuration, ``ConfigurationLimit`` and
``VelocityLimit`` from the URDF, solved by DAQP through qpsolvers. The command is the joint
velocity (order k = 1): pink has no acceleration or jerk bounds to enforce, so the metrics show
the accelerations it produces (finite differences of the applied velocities).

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

from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..limits.bounds import JointBounds
from ..robots.pinocchio import PinocchioRobot
from ..tasks.orientation import OrientationReference
from ..tasks.pose import PoseTask
from ..tasks.task import PositionTask, Task, check_initial_error
from ..validation import FloatArray, as_float_array, as_positive_float
from .base import Controller, StepResult, as_initial_state, cycle_time

try:
    import pink
    from pink.exceptions import PinkError
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask, PostureTask

    PINK_AVAILABLE = True
except ImportError:  # pragma: no cover - depends on the installation
    PINK_AVAILABLE = False

PINK_MISSING = (
    "the pink baseline needs the pin-pink package, which is not installed: "
    "pip install 'predik[robots]' (or pip install pin-pink)"
)


class PinkController(Controller):
    """pink's differential IK at velocity level (k = 1) on a Pinocchio robot.

    Args:
        robot: The robot (its reduced Pinocchio model is the one pink sees).
        task: A :class:`~predik.tasks.pose.PoseTask` or a 3-D
            :class:`~predik.tasks.task.PositionTask` on ``robot`` with every axis selected (pink
            weighs its errors in the frame's local axes, so a world-axis selection has no
            equivalent).
        bounds: Joint bounds; used for the metrics and the start check. pink enforces its own
            from the model: position (``ConfigurationLimit``) and velocity (``VelocityLimit``).
        sample_time: T [s], the ``dt`` of pink's QP.
        posture: Target of the posture task; default the initial configuration of each run.
        position_cost: FrameTask position cost [cost/m].
        orientation_cost: FrameTask orientation cost [cost/rad] (0 for a position task).
        posture_cost: PostureTask cost [cost/rad].
        solver: qpsolvers backend.

    Raises:
        InvalidInputError: If pink is not installed, or the task is not one of the above.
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
        self._frame_task = FrameTask(
            robot.end_effector,
            position_cost=as_positive_float("position_cost", position_cost),
            orientation_cost=as_positive_float(
                "orientation_cost", orientation_cost, allow_zero=True
            ),
        )
        self._posture_task = PostureTask(cost=as_positive_float("posture_cost", posture_cost))
        self._limits = [ConfigurationLimit(robot.model), VelocityLimit(robot.model)]
        self._data = robot.model.createData()
        self._configuration: Any = None
        self._size = {"variables": robot.n_joints, "equalities": 0, "inequalities": 0}

    def __repr__(self) -> str:
        return f"PinkController(robot={self.robot!r}, solver={self.solver!r})"

    def qp_size(self) -> dict[str, int]:
        """Variables (n), equalities (none) and the inequality rows of pink's limits."""
        return dict(self._size)

    def _target(self, t: float) -> Any:
        """The reference pose at t as a ``pinocchio.SE3``."""
        position = self._position_of.evaluate(t)[0]
        rotation = np.eye(3) if self._rotation_of is None else self._rotation_of.evaluate(t)[0]
        return pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Check the start (bounds, task error) and set the posture target."""
        t0 = cycle_time(t0, "t0")
        q0 = as_initial_state(xi0, self.bounds, 1)
        check_initial_error(self.task, q0)
        self._posture_task.set_target(q0 if self._posture is None else self._posture)
        self._configuration = pink.Configuration(self.robot.model, self._data, q0, copy_data=False)
        self._frame_task.set_target(self._target(t0 + self.sample_time))
        problem = pink.build_ik(
            self._configuration,
            (self._frame_task, self._posture_task),
            self.sample_time,
            limits=self._limits,
        )
        self._size["inequalities"] = 0 if problem.G is None else int(problem.G.shape[0])
        self._start(t0)

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """Solve pink's ``solve_ik`` toward the reference at t + T; the velocity is the command."""
        start, state = self._begin_cycle(xi, t)
        if state is None or self._configuration is None:
            return self._fault("state measurement contains NaN or inf", start)
        self._configuration.update(state[:, 0])
        self._frame_task.set_target(self._target(t + self.sample_time))
        try:
            velocity: FloatArray = pink.solve_ik(
                self._configuration,
                (self._frame_task, self._posture_task),
                self.sample_time,
                solver=self.solver,
                limits=self._limits,
            )
        except PinkError as error:
            return self._fault(f"pink failed: {error}", start)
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
