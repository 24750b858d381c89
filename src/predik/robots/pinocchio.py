r"""Any URDF through Pinocchio: forward kinematics and frame Jacobians, batched over q.

Frame convention (the one of Pinocchio's ``LOCAL_WORLD_ALIGNED``): velocities, Jacobians and
accelerations are those of the end-effector frame's origin, with their coordinates in the world
axes. The 6-row quantities are ordered ``[linear; angular]``:

.. math::
    \begin{bmatrix} \dot p \\ \omega \end{bmatrix} = J(q)\,\dot q, \qquad
    \begin{bmatrix} \ddot p \\ \dot\omega \end{bmatrix} = J(q)\,\ddot q + \dot J(q,\dot q)\,\dot q,

with p [m] the frame origin and ω [rad/s] its angular velocity, both in world coordinates. The
first three rows are the J(q) of (2) for a position task, the bias term that of (4).

The methods accept ``q`` of shape ``(n,)`` or ``(..., n)``. Pinocchio is C++ and scalar in q, so
they loop over the flattened leading axes (the c ≤ ~10 control instants of a cycle) with one
reused ``pinocchio.Data`` (one Pinocchio pass per configuration; timings in
docs/performance.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError, RobotModelError, WorkspaceError
from ..limits.bounds import JointBounds
from ..validation import FloatArray, as_float_array, as_number, readonly
from .initial import EXACT, bounded_step
from .models import GENERIC_ACCELERATION, GENERIC_JERK, model_info, model_urdf

__all__ = ["PinocchioRobot", "RobotModelError"]  # RobotModelError lives in predik.exceptions

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_UNBOUNDED = 1e10  # |limit| beyond this in a URDF means "no limit"


class PinocchioRobot:
    """A fixed-base robot described by a URDF file, with one end-effector frame.

    Args:
        urdf: Path of the URDF file (only the kinematics are read; meshes are not needed).
        end_effector: Name of the end-effector frame (a link or joint name of the URDF).
        locked_joints: Joints to remove from the model, e.g. a gripper's fingers: a sequence of
            names (held at their neutral position, 0 clipped into their range) or a mapping
            ``{name: position}``.
        acceleration: Symmetric acceleration bound q̈_max [rad/s²], scalar or ``(n,)``;
            default :data:`~predik.robots.models.GENERIC_ACCELERATION` (10 rad/s²). URDF has no
            such field.
        jerk: Symmetric jerk bound q⃛_max [rad/s³], scalar or ``(n,)``; default
            :data:`~predik.robots.models.GENERIC_JERK` (5000 rad/s³).
        name: Label used in ``repr`` and messages; default the URDF's robot name.

    Attributes:
        n_joints: Number n of (unlocked) joints.
        position_dim: 3.
        model: The (reduced) ``pinocchio.Model``.
        joint_names: Names of the n joints, in the order of q.
        end_effector: Name of the end-effector frame.
        frame_id: Its index in ``model.frames``.
        bounds: Joint bounds: position and velocity from the URDF, acceleration and jerk as given.
        urdf: Path of the URDF file.

    Raises:
        RobotModelError: If the file does not exist or does not parse, a locked joint or the
            frame is unknown (the message lists the available names), or a joint has a
            configuration space of another size than its velocity (continuous or floating
            joints are not supported).
        InvalidInputError: If the acceleration or jerk bounds have a bad shape or sign.
    """

    position_dim = 3

    def __init__(
        self,
        urdf: str | PathLike[str],
        end_effector: str,
        locked_joints: Sequence[str] | Mapping[str, float] = (),
        acceleration: ArrayLike | None = None,
        jerk: ArrayLike | None = None,
        name: str | None = None,
    ) -> None:
        self.urdf = Path(urdf)
        _check_urdf_file(self.urdf)
        try:
            full = pin.buildModelFromUrdf(str(self.urdf))
        except ValueError as error:
            raise RobotModelError(
                f"urdf file {str(self.urdf)!r} does not parse as a URDF model: {error}"
            ) from error
        self.model = _reduce(full, locked_joints)
        if self.model.nq == 0:
            raise RobotModelError(_no_joint_left(full, self.urdf))
        self.name = name or full.name
        bad = [self.model.names[j] for j in range(1, self.model.njoints) if _nq(self.model, j) != 1]
        if bad:
            raise RobotModelError(
                f"joints {bad} of {str(self.urdf)!r} are not single-axis revolute or prismatic "
                "joints (continuous or floating joints are not supported); lock them or change "
                "the URDF"
            )
        if not self.model.existFrame(end_effector):
            frames = [frame.name for frame in self.model.frames]
            raise RobotModelError(
                f"end_effector frame {end_effector!r} is not in {str(self.urdf)!r}; available "
                f"frames: {', '.join(frames)}"
            )
        self.end_effector = end_effector
        self.frame_id = int(self.model.getFrameId(end_effector))
        self.n_joints = int(self.model.nq)
        self.joint_names = tuple(self.model.names[j] for j in range(1, self.model.njoints))
        self._data = self.model.createData()
        self.bounds = self._bounds(acceleration, jerk)
        self._base, self._reach = _chain_reach(self.model, self.frame_id)
        # supports[j] lists the joints from the universe (0, excluded) to joint j.
        parent = int(self.model.frames[self.frame_id].parentJoint)
        self._chain = tuple(int(j) for j in self.model.supports[parent] if int(j) > 0)

    @classmethod
    def from_model(
        cls,
        name: str,
        end_effector: str | None = None,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        acceleration: ArrayLike | None = None,
        jerk: ArrayLike | None = None,
    ) -> PinocchioRobot:
        """A robot shipped by example-robot-data (``"panda"``, ``"ur5"``), see :mod:`.models`.

        Arguments left at ``None`` take the model's defaults (for the Panda: the hand's TCP
        frame, fingers locked, the datasheet's acceleration and jerk limits).
        """
        info = model_info(name)
        return cls(
            model_urdf(name),
            info.end_effector if end_effector is None else end_effector,
            info.locked_joints if locked_joints is None else locked_joints,
            info.acceleration if acceleration is None else acceleration,
            info.jerk if jerk is None else jerk,
            name=name,
        )

    def __repr__(self) -> str:
        return (
            f"PinocchioRobot({self.name!r}, n_joints={self.n_joints}, "
            f"end_effector={self.end_effector!r})"
        )

    def _bounds(self, acceleration: ArrayLike | None, jerk: ArrayLike | None) -> JointBounds:
        """Position and velocity bounds of the URDF plus the given acceleration and jerk."""
        model = self.model
        lower = np.array(model.lowerPositionLimit, dtype=float)
        upper = np.array(model.upperPositionLimit, dtype=float)
        lower[lower <= -_UNBOUNDED] = -np.inf
        upper[upper >= _UNBOUNDED] = np.inf
        velocity = np.array(model.velocityLimit, dtype=float)
        # A URDF velocity of 0 (or a huge one) means "not given".
        velocity[(velocity <= 0.0) | (velocity >= _UNBOUNDED)] = np.inf
        a = _symmetric(
            "acceleration",
            GENERIC_ACCELERATION if acceleration is None else acceleration,
            self.n_joints,
        )
        j = _symmetric("jerk", GENERIC_JERK if jerk is None else jerk, self.n_joints)
        return JointBounds.symmetric(lower, upper, velocity, a, j)

    def _configurations(self, q: ArrayLike) -> tuple[FloatArray, tuple[int, ...]]:
        """Configurations flattened to ``(N, n)``, and their leading shape."""
        array = np.asarray(q, dtype=float)
        if array.ndim == 0 or array.shape[-1] != self.n_joints:
            raise InvalidInputError(
                f"q must have {self.n_joints} entries in its last axis, got shape {array.shape}"
            )
        return array.reshape(-1, self.n_joints), array.shape[:-1]

    # --- the Robot protocol ---------------------------------------------------------------

    def position(self, q: FloatArray) -> FloatArray:
        """End-effector frame origin in the world [m], shape ``(..., 3)``."""
        return self.frame_pose(q)[0]

    def position_jacobian(self, q: FloatArray) -> FloatArray:
        """∂p/∂q in world coordinates (rows 0-2 of :meth:`frame_jacobian`), ``(..., 3, n)``."""
        return self.frame_jacobian(q)[..., :3, :]

    def position_and_jacobian(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Frame origin [m] ``(..., 3)`` and ∂p/∂q ``(..., 3, n)``, one Pinocchio call each.

        ``computeFrameJacobian`` runs the forward kinematics and updates the frame placement,
        whose translation is the position.
        """
        flat, lead = self._configurations(q)
        model, data, fid = self.model, self._data, self.frame_id
        positions = np.empty((flat.shape[0], 3))
        jacobians = np.empty((flat.shape[0], 3, self.n_joints))
        for i, qi in enumerate(flat):
            jacobians[i] = pin.computeFrameJacobian(model, data, qi, fid, _LWA)[:3]
            positions[i] = data.oMf[fid].translation
        return positions.reshape(*lead, 3), jacobians.reshape(*lead, 3, self.n_joints)

    def position_bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """J̇_p q̇ of (4): the origin's acceleration at q̈ = 0 [m/s²], shape ``(..., 3)``."""
        return self.frame_bias_acceleration(q, qd)[..., :3]

    def workspace_contains(self, points: FloatArray) -> FloatArray:
        """False where a point is farther from the first joint than the chain can reach.

        The reach is the sum of the distances between consecutive joint origins along the chain
        to the end effector, plus the frame's offset and the strokes of prismatic joints: a
        necessary condition only.
        """
        distance = np.linalg.norm(np.asarray(points, dtype=float) - self._base, axis=-1)
        return distance <= self._reach * (1.0 + 1e-9)

    # --- full pose ------------------------------------------------------------------------

    def frame_pose(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Frame position [m] ``(..., 3)`` and rotation matrix ``(..., 3, 3)`` in the world."""
        flat, lead = self._configurations(q)
        model, data, fid = self.model, self._data, self.frame_id
        positions = np.empty((flat.shape[0], 3))
        rotations = np.empty((flat.shape[0], 3, 3))
        for i, qi in enumerate(flat):
            pin.forwardKinematics(model, data, qi)
            placement = pin.updateFramePlacement(model, data, fid)
            positions[i] = placement.translation
            rotations[i] = placement.rotation
        return positions.reshape(*lead, 3), rotations.reshape(*lead, 3, 3)

    def joint_positions(self, q: FloatArray) -> FloatArray:
        """World positions [m] of the base, the joints moving the frame and the frame.

        The points along the chain, in order: the world origin (where the URDF's root link is
        fixed), the origin of every joint that supports the end-effector frame from the root
        outward, and the frame's origin (:meth:`position`). For a serial chain every one of the
        n joints supports the frame; joints of other branches of a tree are left out, so that
        consecutive points are joined by rigid links.

        Args:
            q: Configurations [rad or m], shape ``(n,)`` or ``(..., n)``.

        Returns:
            Positions of shape ``(..., m + 2, 3)``, with m the number of supporting joints
            (m = n for a serial chain).
        """
        flat, lead = self._configurations(q)
        model, data, fid = self.model, self._data, self.frame_id
        chain = self._chain
        out = np.zeros((flat.shape[0], len(chain) + 2, 3))  # row 0: the world origin
        for i, qi in enumerate(flat):
            pin.forwardKinematics(model, data, qi)
            for row, joint in enumerate(chain, start=1):
                out[i, row] = data.oMi[joint].translation
            out[i, -1] = pin.updateFramePlacement(model, data, fid).translation
        return out.reshape(*lead, len(chain) + 2, 3)

    def frame_jacobian(self, q: FloatArray) -> FloatArray:
        """``[J_v; J_ω]`` of the frame in ``LOCAL_WORLD_ALIGNED``, shape ``(..., 6, n)``."""
        flat, lead = self._configurations(q)
        model, data, fid = self.model, self._data, self.frame_id
        out = np.empty((flat.shape[0], 6, self.n_joints))
        for i, qi in enumerate(flat):
            out[i] = pin.computeFrameJacobian(model, data, qi, fid, _LWA)
        return out.reshape(*lead, 6, self.n_joints)

    def frame_bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """``J̇ q̇ = [p̈; ω̇]`` at q̈ = 0, world coordinates, shape ``(..., 6)``.

        The linear part is the classical acceleration of the origin (not the spatial one).
        """
        flat, lead = self._configurations(q)
        velocities = np.asarray(qd, dtype=float).reshape(-1, self.n_joints)
        if velocities.shape != flat.shape:
            raise InvalidInputError(f"qd must have the shape of q {flat.shape}, got {np.shape(qd)}")
        model, data, fid = self.model, self._data, self.frame_id
        zero = np.zeros(self.n_joints)
        out = np.empty((flat.shape[0], 6))
        for i, (qi, vi) in enumerate(zip(flat, velocities, strict=True)):
            pin.forwardKinematics(model, data, qi, vi, zero)
            out[i] = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        return out.reshape(*lead, 6)

    def inverse_kinematics(
        self,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        guess: ArrayLike | None = None,
        tolerance: float = 1e-10,
        max_iterations: int = 200,
        bounds: JointBounds | None = None,
        restarts: int = 0,
    ) -> FloatArray:
        """A configuration within the position bounds that puts the frame at a given pose.

        Damped Gauss-Newton on ``[p_d - p; log(R_d Rᵀ)]`` from ``guess``, within the joint range
        (a joint that a step would push through a bound is held there,
        :func:`~predik.robots.initial.bounded_step`); if that fails, from ``restarts`` seeded
        starts spread over the range (narrow bounds can stall the steps from one start).

        Args:
            position: p_d [m], shape ``(3,)``.
            rotation: R_d, shape ``(3, 3)``; ``None`` for a position-only target.
            guess: Starting configuration; default the middle of the joint range.
            tolerance: Largest accepted error norm (m and rad).
            max_iterations: Gauss-Newton steps per start.
            bounds: The bounds whose position range is kept; default :attr:`bounds`.
            restarts: Further starts when ``guess`` fails.

        Raises:
            WorkspaceError: If no start reaches the pose; the message names the pose and the
                smallest remaining error.
        """
        target = as_float_array("position", position, (3,))
        R_d = None if rotation is None else as_float_array("rotation", rotation, (3, 3))
        bounds = self.bounds if bounds is None else bounds
        lo, hi = bounds.position_min, bounds.position_max
        first = (
            bounds.mid_range.copy()
            if guess is None
            else as_float_array("guess", guess, (self.n_joints,))
        )
        # Uniform starts in the range, ±π about the first start where a joint is unbounded.
        low, high = (
            np.where(np.isfinite(lo), lo, first - np.pi),
            np.where(np.isfinite(hi), hi, first + np.pi),
        )
        rng = np.random.default_rng(0)
        # Aim at the pose itself; accept the closest start within the tolerance.
        goal = min(tolerance, EXACT)
        best, smallest = first, np.inf
        for start in [first] + [rng.uniform(low, high) for _ in range(restarts)]:
            q, norm = self._gauss_newton(target, R_d, start, lo, hi, max_iterations, goal)
            if norm <= goal:
                return q
            if norm < smallest:
                best, smallest = q, norm
        if smallest <= tolerance:
            return best
        starts = f"from {restarts + 1} starts" if restarts else f"from the guess {first.tolist()}"
        raise WorkspaceError(
            f"no configuration of {self!r} within its joint range reaches the pose "
            f"position={np.round(target, 6).tolist()}"
            + ("" if R_d is None else f", rotation={np.round(R_d, 6).tolist()}")
            + f" {starts} (smallest remaining error {smallest:.3g}, tolerance {tolerance:g});"
            " widen the joint bounds, change the pose, or give the initial configuration"
        )

    def _gauss_newton(
        self,
        target: FloatArray,
        R_d: FloatArray | None,
        q: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        iterations: int,
        tolerance: float,
    ) -> tuple[FloatArray, float]:
        """Damped Gauss-Newton steps within ``[lo, hi]`` from q: the last q and its error norm."""
        q = np.clip(q, lo, hi)
        for iteration in range(iterations + 1):
            p, R = self.frame_pose(q)
            J = self.frame_jacobian(q)
            if R_d is None:
                e, J = target - p, J[:3]
            else:
                e = np.concatenate((target - p, pin.log3(R_d @ R.T)))
            norm = float(np.linalg.norm(e))
            if norm <= tolerance or iteration == iterations:
                break
            q = np.clip(q + bounded_step(J, e, q, lo, hi, damping=1e-10), lo, hi)
        return q, norm


def _nq(model: Any, joint: int) -> int:
    """The nq of a joint, or -1 if it differs from nv (continuous, spherical, floating)."""
    nq, nv = int(model.joints[joint].nq), int(model.joints[joint].nv)
    return nq if nq == nv else -1


def _reduce(model: Any, locked: Sequence[str] | Mapping[str, float]) -> Any:
    """``buildReducedModel`` with the named joints held at the given (or neutral) positions."""
    if isinstance(locked, str):
        raise InvalidInputError(f"locked_joints must be a list of joint names, got {locked!r}")
    if not locked:
        return model
    positions = dict(locked) if isinstance(locked, Mapping) else dict.fromkeys(locked)
    reference = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    ids = []
    for name, value in positions.items():
        # "universe" (joint 0) is the world, not a joint one can lock.
        if not isinstance(name, str) or not model.existJointName(name) or name == "universe":
            names = [model.names[j] for j in range(1, model.njoints)]
            raise RobotModelError(
                f"locked joint {name!r} is not in the model; available joints: {', '.join(names)}"
            )
        joint = int(model.getJointId(name))
        ids.append(joint)
        if value is not None:
            start, width = model.idx_qs[joint], model.nqs[joint]
            reference[start : start + width] = _locked_position(model, name, value, start)
    return pin.buildReducedModel(model, ids, reference)


def _locked_position(model: Any, name: str, value: Any, start: int) -> float:
    """The position [rad or m] a joint is locked at: a number within its range."""
    position = as_number(f"locked_joints.{name}", value)
    lo, hi = float(model.lowerPositionLimit[start]), float(model.upperPositionLimit[start])
    if not lo <= position <= hi:
        raise InvalidInputError(
            f"locked_joints.{name} = {position!r} lies outside the joint's range [{lo}, {hi}]; "
            "lock it within its range"
        )
    return position


def _check_urdf_file(path: Path) -> None:
    """Raise :class:`RobotModelError` unless ``path`` is a readable regular file.

    ``Path.is_file`` raises instead of answering for a name longer than the file system
    allows (ENAMETOOLONG); a device or a folder (``/dev/null``, ``/``) exists but is no URDF.
    """
    shown = repr(str(path))
    try:
        if path.is_file():
            return
        exists = path.exists()
    except OSError as error:
        raise RobotModelError(f"urdf file {shown} cannot be read: {error.strerror}") from error
    if exists:
        raise RobotModelError(
            f"urdf {shown} is not a file (a folder or a device); give a URDF file"
        )
    raise RobotModelError(f"urdf file {shown} does not exist")


def _no_joint_left(full: Any, urdf: Path) -> str:
    """Why a reduced model has no joint left: the URDF has none, or every one is locked."""
    names = [full.names[j] for j in range(1, full.njoints)]
    if not names:
        return (
            f"no movable joint left: {str(urdf)!r} has no revolute or prismatic joint (only "
            "fixed ones), so there is nothing to control; give a URDF with movable joints"
        )
    return (
        f"no movable joint left: locked_joints locks every joint of {str(urdf)!r} "
        f"({', '.join(names)}); leave at least one joint free"
    )


def _symmetric(name: str, value: ArrayLike, n: int) -> FloatArray:
    """A positive bound, scalar broadcast to ``(n,)``."""
    array = as_float_array(name, value, allow_inf=True)
    if array.ndim == 0:
        array = np.full(n, float(array))
    array = as_float_array(name, array, (n,), allow_inf=True)
    if (array <= 0.0).any():
        i = int(np.argmax(array <= 0.0))
        raise InvalidInputError(
            f"{name} bounds must be positive, got {float(array[i])!r} for joint {i + 1}"
            + (" (a joint that can never move)" if array[i] == 0.0 else "")
        )
    return array


def _chain_reach(model: Any, frame_id: int) -> tuple[FloatArray, float]:
    """Origin of the chain's first joint [m] and an upper bound of the distance to the frame."""
    frame = model.frames[frame_id]
    joint = int(frame.parentJoint)
    reach = float(np.linalg.norm(frame.placement.translation))
    base = np.zeros(3)
    while joint > 0:
        placement = model.jointPlacements[joint]
        if "P" in model.joints[joint].shortname().replace("JointModel", ""):
            start = model.idx_qs[joint]
            stroke = max(abs(model.lowerPositionLimit[start]), abs(model.upperPositionLimit[start]))
            reach += float(stroke) if np.isfinite(stroke) and stroke < _UNBOUNDED else np.inf
        parent = int(model.parents[joint])
        if parent == 0:
            base = np.array(placement.translation, dtype=float)
        else:
            reach += float(np.linalg.norm(placement.translation))
        joint = parent
    return readonly(base), reach
