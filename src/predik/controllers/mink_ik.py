"""mink (MuJoCo differential IK) as a peer baseline, behind the Controller interface.

Configured as the pink baseline (:mod:`.pink_ik`) and as mink's users run it: one QP per cycle
with a ``FrameTask`` on the end-effector site whose target is the reference pose one sample
ahead, x_d(t + T), gain 1, a ``PostureTask`` toward the scenario's q̄ (or the initial
configuration), mink's ``ConfigurationLimit`` and ``VelocityLimit``, solved by DAQP through
qpsolvers. It runs on the robot's MuJoCo model (:func:`~predik.robots.mujoco.mujoco_model`, the
same as the MuJoCo plant's), whose joint ranges are set to the ``bounds`` given (every
controller of a comparison gets the same). The command is the joint velocity (k = 1); mink has
no acceleration or jerk limit, so the metrics show what it produces as finite differences.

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

from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..limits.bounds import JointBounds
from ..robots.mujoco import END_EFFECTOR_SITE, MujocoModel
from ..tasks.orientation import OrientationReference
from ..tasks.pose import PoseTask
from ..tasks.task import PositionTask, Task, check_initial_error
from ..validation import FloatArray, as_float_array, as_positive_float
from .base import Controller, StepResult, as_initial_state, cycle_time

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

    Raises:
        InvalidInputError: If mink is not installed, the model's joints differ from the
            bounds', or the task is not one of the above.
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

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Check the start (bounds, task error) and set the posture target."""
        t0 = cycle_time(t0, "t0")
        q0 = as_initial_state(xi0, self.bounds, 1)
        check_initial_error(self.task, q0, self.start_tolerance, t0)
        posture = np.zeros(self._model.nq)
        posture[self._mujoco.qpos_index] = q0 if self._posture is None else self._posture
        self._posture_task.set_target(posture)
        self._update(q0)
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
        self._update(state[:, 0])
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
