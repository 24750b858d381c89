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

The URDF's joints map to q one coordinate per degree of freedom: revolute and continuous joints
an angle, prismatic joints a length; a continuous joint's angle is written as Pinocchio's
``(cos θ, sin θ)`` (:meth:`PinocchioRobot.to_configuration`); mimic joints follow their master
and have no coordinate of their own (Pinocchio's mimic models apply the chain rule).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, NamedTuple
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidInputError, RobotModelError, WorkspaceError
from ..limits.bounds import JointBounds, check_position_magnitude
from ..validation import FloatArray, as_float_array, as_number, as_positive_float, readonly
from .initial import EXACT, START_TOLERANCE, bounded_step
from .models import GENERIC_ACCELERATION, GENERIC_JERK, model_info, model_urdf

__all__ = [
    "FRAME_TYPES",
    "Mimic",
    "PinocchioRobot",
    "RobotModelError",
    "frame_type_name",
]  # RobotModelError lives in predik.exceptions

IntArray = NDArray[np.intp]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_UNBOUNDED = 1e10  # |limit| beyond this in a URDF means "no limit"
_MIMIC_TOLERANCE = 1e-12  # [rad or m]: a locked mimic joint's position given with its master's
_LISTED_FRAMES = 40  # an unknown frame's message lists the links only beyond this many frames


class PinocchioRobot:
    """A fixed-base robot described by a URDF file, with one end-effector frame.

    The state q holds one coordinate per degree of freedom, in the order of Pinocchio's
    velocity vector: an angle [rad] for a revolute or a continuous joint, a length [m] for a
    prismatic one. Pinocchio stores a continuous joint (``RevoluteUnbounded``) as
    ``(cos θ, sin θ)``; :meth:`to_configuration` writes that pair, so the controllers
    integrate, bound and linearise the angle θ itself (its Jacobian column is ∂/∂θ). A mimic
    joint (URDF ``<mimic>``: q_mimic = multiplier · q_master + offset) has no entry in q: its
    master's column of the Jacobian includes it (J[:, master] + multiplier · J[:, mimic], the
    chain rule Pinocchio's mimic models apply), and its own position and velocity limits bound
    the master (mapped through the law).

    Args:
        urdf: Path of the URDF file (only the kinematics are read; meshes are not needed).
        end_effector: Name of the end-effector frame (a link or joint name of the URDF).
        locked_joints: Joints to remove from the model, e.g. a gripper's fingers: a sequence of
            names (held at their neutral position, 0 clipped into their range) or a mapping
            ``{name: position}`` [rad or m; an angle for a continuous joint]. Locking a mimic
            joint's master locks its mimic joints too, at the law's position.
        acceleration: Symmetric acceleration bound q̈_max [rad/s² or m/s²], scalar or
            ``(n,)``; default :data:`~predik.robots.models.GENERIC_ACCELERATION` (10). URDF has
            no such field.
        jerk: Symmetric jerk bound q⃛_max [rad/s³ or m/s³], scalar or ``(n,)``; default
            :data:`~predik.robots.models.GENERIC_JERK` (5000).
        name: Label used in ``repr`` and messages; default the URDF's robot name.
        active_joints: The joints to keep, the alternative to ``locked_joints`` (every other
            joint is locked at its neutral position, 0 clipped into its range).
        frame_type: The type of the end-effector frame (``"body"``, ``"joint"``,
            ``"fixed_joint"``, ``"op_frame"`` or ``"sensor"``), to choose among frames of one
            name (a URDF may name a link and a joint alike).
        tool_offset: Position [m] of the tool centre point (TCP) in the end-effector frame's
            coordinates; the task then moves the TCP. Default: the frame's origin.
        tool_rpy: Orientation of the tool frame in the end-effector frame, roll-pitch-yaw
            [rad] (R = Rz Ry Rx); default none.

    Attributes:
        n_joints: Number n of (unlocked, independent) joints: the length of q.
        position_dim: 3.
        model: The (reduced) ``pinocchio.Model``; its configurations are those of
            :meth:`to_configuration`.
        joint_names: Names of the n joints, in the order of q.
        mimic_joints: ``{name: (master, multiplier, offset)}`` of the mimic joints left in the
            model.
        end_effector: Name of the end-effector frame as given.
        frame_name: Name of the frame the tasks move (``end_effector``, or the TCP frame
            ``<end_effector>_tool`` added for a tool offset, or an alias when the name is
            ambiguous): a unique name in :attr:`model`.
        frame_id: Its index in ``model.frames``.
        bounds: Joint bounds: position and velocity from the URDF, acceleration and jerk as given.
        bound_sources: ``{derivative: source}`` of the bounds: ``"urdf"``, ``"given"``,
            ``"assumed"`` (predik's generic acceleration and jerk) or a named model's source.
        urdf: Path of the URDF file.

    Raises:
        RobotModelError: If the file does not exist or does not parse, a locked or active
            joint or the frame is unknown (the message lists the available names), the frame
            name is ambiguous (the message lists the matches), a mimic joint is locked without
            its master, or a joint is neither revolute, continuous, prismatic nor mimic
            (floating, planar or spherical joints are not supported).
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
        *,
        active_joints: Sequence[str] | None = None,
        frame_type: str | None = None,
        tool_offset: ArrayLike | None = None,
        tool_rpy: ArrayLike | None = None,
    ) -> None:
        self.urdf = Path(urdf)
        _check_urdf_file(self.urdf)
        loaded = _load(self.urdf)
        full = loaded.model
        if active_joints is not None:
            locked_joints = _locked_from_active(full, active_joints, locked_joints)
        self.model = _reduce(loaded, locked_joints)
        if self.model.nv == 0:
            raise RobotModelError(_no_joint_left(full, self.urdf))
        self.name = name or full.name
        _check_joint_kinds(self.model, self.urdf)
        joints = [j for j in range(1, self.model.njoints) if int(self.model.joints[j].nv) == 1]
        joints.sort(key=lambda j: int(self.model.joints[j].idx_v))
        self._joints = tuple(joints)
        self.n_joints = int(self.model.nv)
        self.joint_names = tuple(self.model.names[j] for j in joints)
        self.mimic_joints = {
            self.model.names[j]: loaded.mimics[self.model.names[j]]
            for j in range(1, self.model.njoints)
            if _is_mimic(self.model, j)
        }
        self._layout = _layout(self.model, joints)
        self._same_coordinates = (
            self._layout[2].size == 0
            and np.array_equal(self._layout[0], np.arange(self.n_joints))
            and np.array_equal(self._layout[1], np.arange(self.n_joints))
        )
        self.end_effector = end_effector
        self.frame_id = _tool_frame(
            self.model,
            _frame_id(self.model, end_effector, frame_type, self.urdf),
            tool_offset,
            tool_rpy,
        )
        self.frame_name = str(self.model.frames[self.frame_id].name)
        self._data = self.model.createData()
        self.bounds = self._bounds(acceleration, jerk, loaded.plain)
        self._base, self._reach = _chain_reach(self.model, self.frame_id, loaded.plain)
        self._loaded = loaded  # the whole URDF's models, for describe_robot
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
        *,
        active_joints: Sequence[str] | None = None,
        frame_type: str | None = None,
        tool_offset: ArrayLike | None = None,
        tool_rpy: ArrayLike | None = None,
    ) -> PinocchioRobot:
        """A robot shipped by example-robot-data (``"panda"``, ``"ur10"``, …), see :mod:`.models`.

        Arguments left at ``None`` take the model's defaults (for the Panda: the hand's TCP
        frame, fingers locked, the datasheet's acceleration and jerk limits); ``active_joints``
        replaces the model's locked joints.

        Raises:
            InvalidInputError: If the name is unknown (the message lists the known names).
            RobotModelError: If the model has no default end-effector frame and none is given.
        """
        info = model_info(name)
        if end_effector is None and not info.end_effector:
            raise RobotModelError(
                f"robot model {name!r} has no default end-effector frame; give end_effector "
                f"(`predik robot {name}` lists its frames)"
            )
        if locked_joints is None and active_joints is None and info.active_joints:
            active_joints = info.active_joints
        if locked_joints is None:
            locked_joints = () if active_joints is not None else info.locked_joints
        if end_effector is None and frame_type is None:
            frame_type = info.frame_type
        robot = cls(
            model_urdf(name),
            info.end_effector if end_effector is None else end_effector,
            locked_joints,
            info.acceleration or None if acceleration is None else acceleration,
            info.jerk or None if jerk is None else jerk,
            name=name,
            active_joints=active_joints,
            frame_type=frame_type,
            tool_offset=tool_offset,
            tool_rpy=tool_rpy,
        )
        for key, value in (("acceleration", acceleration), ("jerk", jerk)):
            if value is None and getattr(info, key):
                robot.bound_sources[key] = info.source
        return robot

    def __repr__(self) -> str:
        return (
            f"PinocchioRobot({self.name!r}, n_joints={self.n_joints}, "
            f"end_effector={self.end_effector!r})"
        )

    @property
    def joint_types(self) -> tuple[str, ...]:
        """Per joint of q: ``"revolute"``, ``"continuous"`` (rad) or ``"prismatic"`` (m)."""
        return tuple(_joint_type(self.model.joints[j].shortname()) for j in self._joints)

    def to_configuration(self, q: ArrayLike) -> FloatArray:
        """Pinocchio's configuration of q: ``(cos θ, sin θ)`` for a continuous joint.

        Args:
            q: predik's coordinates [rad or m], shape ``(n,)`` or ``(..., n)``.

        Returns:
            Configurations of shape ``(..., model.nq)`` for Pinocchio's functions.
        """
        flat, lead = self._configurations(q)
        return self._to_pin(flat).reshape(*lead, int(self.model.nq))

    def from_configuration(self, configuration: ArrayLike) -> FloatArray:
        """The q of a Pinocchio configuration (θ = atan2(sin, cos) for a continuous joint).

        Args:
            configuration: Shape ``(model.nq,)`` or ``(..., model.nq)``.

        Returns:
            q of shape ``(..., n)``, θ in (-π, π] for continuous joints.
        """
        array = np.asarray(configuration, dtype=float)
        nq = int(self.model.nq)
        if array.ndim == 0 or array.shape[-1] != nq:
            raise InvalidInputError(
                f"configuration must have {nq} entries in its last axis, got shape {array.shape}"
            )
        simple_q, simple_v, cos_q, cont_v = self._layout
        q = np.empty((*array.shape[:-1], self.n_joints))
        q[..., simple_v] = array[..., simple_q]
        q[..., cont_v] = np.arctan2(array[..., cos_q + 1], array[..., cos_q])
        return q

    def _to_pin(self, flat: FloatArray) -> FloatArray:
        """``(N, n)`` coordinates to ``(N, nq)`` Pinocchio configurations (one NumPy pass)."""
        if self._same_coordinates:  # revolute and prismatic joints only: q is Pinocchio's
            return flat
        simple_q, simple_v, cos_q, cont_v = self._layout
        out = np.empty((flat.shape[0], int(self.model.nq)))
        out[:, simple_q] = flat[:, simple_v]
        angles = flat[:, cont_v]
        out[:, cos_q] = np.cos(angles)
        out[:, cos_q + 1] = np.sin(angles)
        return out

    def _bounds(
        self, acceleration: ArrayLike | None, jerk: ArrayLike | None, plain: Any
    ) -> JointBounds:
        """Position and velocity bounds of the URDF plus the given acceleration and jerk.

        A continuous joint has no position bound (±inf; Pinocchio's ±1.01 bound its cos and
        sin). A mimic joint's own limits bound its master through the law (``plain``: the
        model without mimic joints, which keeps their limits).
        """
        model = self.model
        simple_q, simple_v, _, cont_v = self._layout
        lower = np.empty(self.n_joints)
        upper = np.empty(self.n_joints)
        lower[simple_v] = np.asarray(model.lowerPositionLimit, dtype=float)[simple_q]
        upper[simple_v] = np.asarray(model.upperPositionLimit, dtype=float)[simple_q]
        lower[cont_v], upper[cont_v] = -np.inf, np.inf
        lower[lower <= -_UNBOUNDED] = -np.inf
        upper[upper >= _UNBOUNDED] = np.inf
        velocity = np.array(model.velocityLimit, dtype=float)
        # A URDF velocity of 0 (or a huge one) means "not given".
        velocity[(velocity <= 0.0) | (velocity >= _UNBOUNDED)] = np.inf
        for mimic, law in self.mimic_joints.items():
            _bound_by_mimic(plain, mimic, law, self.joint_names, lower, upper, velocity)
        self.bound_sources = {
            "position": "urdf",
            "velocity": "urdf",
            "acceleration": "assumed" if acceleration is None else "given",
            "jerk": "assumed" if jerk is None else "given",
        }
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
        for i, qi in enumerate(self._to_pin(flat)):
            # reshape: eigenpy returns a one-column matrix as a vector (n = 1).
            jacobians[i] = pin.computeFrameJacobian(model, data, qi, fid, _LWA).reshape(6, -1)[:3]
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
        for i, qi in enumerate(self._to_pin(flat)):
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
        for i, qi in enumerate(self._to_pin(flat)):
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
        for i, qi in enumerate(self._to_pin(flat)):
            out[i] = pin.computeFrameJacobian(model, data, qi, fid, _LWA).reshape(6, -1)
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
        for i, (qi, vi) in enumerate(zip(self._to_pin(flat), velocities, strict=True)):
            pin.forwardKinematics(model, data, qi, vi, zero)
            out[i] = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        return out.reshape(*lead, 6)

    def inverse_kinematics(
        self,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        guess: ArrayLike | None = None,
        tolerance: float = START_TOLERANCE,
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
            tolerance: Largest accepted error norm (m and rad); default the controllers' default
                ``start_tolerance``, the start error they accept. Each start aims at
                :data:`~predik.robots.initial.EXACT` all the same: a start that stalls short of it
                (near a singular configuration) is accepted within the tolerance.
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
        tolerance = as_positive_float("tolerance", tolerance)
        # Aim at the pose itself; accept the first start within the tolerance (the one closest
        # to the guess), as the controllers' start check does.
        goal = min(tolerance, EXACT)
        smallest = np.inf
        for start in [first] + [rng.uniform(low, high) for _ in range(restarts)]:
            q, norm = self._gauss_newton(target, R_d, start, lo, hi, max_iterations, goal)
            if norm <= tolerance:
                return q
            smallest = min(smallest, norm)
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


def _joint_type(shortname: str) -> str:
    """The kind of a Pinocchio joint model (``JointModelRZ``, ``JointModelPX``, …)."""
    kind = shortname.removeprefix("JointModel")
    if kind.startswith(("RUB", "RevoluteUnbounded")):
        return "continuous"
    if kind.startswith(("PX", "PY", "PZ", "PrismaticUnaligned")):
        return "prismatic"
    return "revolute"


class Mimic(NamedTuple):
    """The law of a URDF mimic joint: q_mimic = multiplier · q_master + offset."""

    master: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class _Loaded:
    """A URDF's models: ``model`` (with Pinocchio's mimic joints when ``native``) and ``plain``.

    ``plain`` is built without mimic joints, so it keeps their own limits and types. When
    Pinocchio cannot build the mimic model (before 3.4, or a mimic joint listed before its
    master), ``model`` is ``plain`` and ``error`` says why: the mimic joints must then be
    locked with their masters.
    """

    model: Any
    plain: Any
    mimics: dict[str, Mimic]
    native: bool
    error: str
    urdf: Path


def _load(urdf: Path) -> _Loaded:
    """Build the Pinocchio models of a URDF and read its mimic laws."""
    try:
        plain = pin.buildModelFromUrdf(str(urdf))
    except ValueError as error:
        raise RobotModelError(
            f"urdf file {str(urdf)!r} does not parse as a URDF model: {error}"
        ) from error
    known = {plain.names[j] for j in range(1, plain.njoints)}
    mimics = {name: law for name, law in _urdf_mimics(urdf).items() if name in known}
    if not mimics:
        return _Loaded(plain, plain, {}, True, "", urdf)
    try:
        model = pin.buildModelFromUrdf(str(urdf), mimic=True)
    except (TypeError, ValueError) as error:
        # TypeError: a Pinocchio before 3.4 has no mimic argument. The message is kept: it is
        # given when a mimic joint is left free (_reduce).
        return _Loaded(plain, plain, mimics, False, f"{type(error).__name__}: {error}", urdf)
    return _Loaded(model, plain, mimics, True, "", urdf)


def _urdf_mimics(urdf: Path) -> dict[str, Mimic]:
    """``{joint: Mimic}`` of the URDF's ``<mimic joint= multiplier= offset=>`` tags."""
    try:
        root = ElementTree.parse(urdf).getroot()
    except ElementTree.ParseError as error:
        raise RobotModelError(f"urdf file {str(urdf)!r} is not valid XML: {error}") from error
    laws = {}
    for joint in root.iter("joint"):
        tag = joint.find("mimic")
        if tag is None or "name" not in joint.attrib:
            continue
        try:
            laws[joint.attrib["name"]] = Mimic(
                tag.attrib["joint"],
                float(tag.attrib.get("multiplier", 1.0)),
                float(tag.attrib.get("offset", 0.0)),
            )
        except (KeyError, ValueError) as error:
            raise RobotModelError(
                f"urdf file {str(urdf)!r}: the mimic tag of joint {joint.attrib['name']!r} is "
                f"malformed ({tag.attrib}); it needs joint=, and numbers for multiplier= and "
                "offset="
            ) from error
    return laws


def _joint_list(model: Any) -> list[str]:
    """The joint names of a model, without the universe."""
    return [str(model.names[j]) for j in range(1, model.njoints)]


def _locked_from_active(
    model: Any, active: Sequence[str], locked: Sequence[str] | Mapping[str, float]
) -> list[str]:
    """``locked_joints`` for the complement of ``active_joints`` (the two exclude each other)."""
    if isinstance(active, str) or not all(isinstance(name, str) for name in active):
        raise InvalidInputError(f"active_joints must be a list of joint names, got {active!r}")
    if locked:
        raise InvalidInputError(
            "give either active_joints or locked_joints, not both (active_joints locks every "
            "other joint at its neutral position)"
        )
    names = _joint_list(model)
    unknown = [name for name in active if name not in names]
    if unknown:
        raise RobotModelError(
            f"active joints {unknown} are not in the model; available joints: {', '.join(names)}"
        )
    if not active:
        raise InvalidInputError("active_joints is empty: name at least one joint to keep")
    return [name for name in names if name not in active]


def _reduce(loaded: _Loaded, locked: Sequence[str] | Mapping[str, float]) -> Any:
    """``buildReducedModel`` with the named joints held at the given (or neutral) positions.

    A position is in predik's coordinates (an angle for a continuous joint, written as its cos
    and sin). The mimic joints of a locked master are locked with it (Pinocchio holds them at
    the law's position); a mimic joint cannot be locked alone, its master would move it.
    """
    model, mimics = loaded.model, loaded.mimics
    if isinstance(locked, str):
        raise InvalidInputError(f"locked_joints must be a list of joint names, got {locked!r}")
    positions: dict[str, Any] = (
        dict(locked) if isinstance(locked, Mapping) else dict.fromkeys(locked)
    )
    names = _joint_list(model)
    for name in positions:
        # "universe" (joint 0) is the world, not a joint one can lock.
        if not isinstance(name, str) or name not in names:
            raise RobotModelError(
                f"locked joint {name!r} is not in the model; available joints: {', '.join(names)}"
            )
    for name in list(positions):
        if name not in mimics:
            continue
        master, multiplier, offset = mimics[name]
        if master not in positions:
            raise RobotModelError(
                f"locked joint {name!r} mimics {master!r} ({name} = {multiplier:g} · {master} "
                f"+ {offset:g}): lock {master!r} instead (its mimic joints are locked with it)"
            )
        given = positions[name]
        if given is not None:
            master_value = positions[master]
            if master_value is None:  # the neutral position, clipped into the range
                joint = int(loaded.plain.getJointId(master))
                start = int(loaded.plain.idx_qs[joint])
                master_value = float(
                    np.clip(
                        0.0,
                        loaded.plain.lowerPositionLimit[start],
                        loaded.plain.upperPositionLimit[start],
                    )
                )
            law = multiplier * as_number(f"locked_joints.{master}", master_value) + offset
            if abs(as_number(f"locked_joints.{name}", given) - law) > _MIMIC_TOLERANCE:
                raise InvalidInputError(
                    f"locked_joints.{name} = {given!r} breaks the mimic law {name} = "
                    f"{multiplier:g} · {master} + {offset:g} = {law:g}; give the position of "
                    f"{master!r} only (its mimic joints follow)"
                )
    for name, mimic in mimics.items():
        if mimic.master in positions:
            positions.setdefault(name, None)
    free = [name for name in mimics if name not in positions]
    if free and not loaded.native:
        raise RobotModelError(
            f"Pinocchio {pin.__version__} cannot build the mimic joints {free} of "
            f"{str(loaded.urdf)!r} ({loaded.error}); lock them with their masters "
            f"{sorted({mimics[name].master for name in free})}, or remove the mimic tags"
        )
    if not positions:
        return model
    reference = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    ids = []
    for name, value in positions.items():
        joint = int(model.getJointId(name))
        ids.append(joint)
        if value is not None and name not in mimics:  # a mimic joint's comes from the law
            _write_position(model, reference, joint, _locked_position(model, name, value, joint))
    if not loaded.native:  # the mimic joints are plain joints here: write the law's position
        for name in positions.keys() & mimics.keys():
            master, multiplier, offset = mimics[name]
            joint = int(model.getJointId(name))
            master_position = _read_position(model, reference, int(model.getJointId(master)))
            value = multiplier * master_position + offset
            _write_position(model, reference, joint, _locked_position(model, name, value, joint))
    return pin.buildReducedModel(model, ids, reference)


def _is_continuous(model: Any, joint: int) -> bool:
    """Whether a joint is Pinocchio's RevoluteUnbounded (q = (cos θ, sin θ), one velocity)."""
    return _joint_type(model.joints[joint].shortname()) == "continuous"


def _is_mimic(model: Any, joint: int) -> bool:
    """Whether a joint is one of Pinocchio's mimic joints (no configuration of its own)."""
    return "Mimic" in model.joints[joint].shortname()


def _write_position(model: Any, configuration: FloatArray, joint: int, value: float) -> None:
    """Write a joint's position [rad or m] into a Pinocchio configuration, in place."""
    start, width = int(model.idx_qs[joint]), int(model.nqs[joint])
    if _is_continuous(model, joint):
        configuration[start : start + 2] = np.cos(value), np.sin(value)
    elif width == 1:
        configuration[start] = value
    else:
        raise RobotModelError(
            f"joint {model.names[joint]!r} ({model.joints[joint].shortname()}) has no single "
            "position to lock it at; lock it without a position (at its neutral configuration)"
        )


def _read_position(model: Any, configuration: FloatArray, joint: int) -> float:
    """A joint's position [rad or m] in a Pinocchio configuration (θ of a continuous joint)."""
    start = int(model.idx_qs[joint])
    if _is_continuous(model, joint):
        return float(np.arctan2(configuration[start + 1], configuration[start]))
    return float(configuration[start])


def _locked_position(model: Any, name: str, value: Any, joint: int) -> float:
    """The position [rad or m] a joint is locked at: a number within its range.

    A continuous joint takes any angle.
    """
    position = as_number(f"locked_joints.{name}", value)
    if _is_continuous(model, joint):
        return position
    start = int(model.idx_qs[joint])
    lo, hi = float(model.lowerPositionLimit[start]), float(model.upperPositionLimit[start])
    if not lo <= position <= hi:
        raise InvalidInputError(
            f"locked_joints.{name} = {position!r} lies outside the joint's range [{lo}, {hi}]; "
            "lock it within its range"
        )
    return position


def _check_joint_kinds(model: Any, urdf: Path) -> None:
    """Refuse joints that are not revolute, continuous, prismatic or mimic (one axis each)."""
    bad = []
    for j in range(1, model.njoints):
        nq, nv = int(model.joints[j].nq), int(model.joints[j].nv)
        single = nq == nv == 1 or (nv == 1 and _is_continuous(model, j))
        if not (single or (nq == nv == 0 and _is_mimic(model, j))):
            bad.append(f"{model.names[j]} ({model.joints[j].shortname()})")
    if bad:
        raise RobotModelError(
            f"joints {bad} of {str(urdf)!r} are not single-axis revolute, continuous or "
            "prismatic joints (floating, planar or spherical joints are not supported); lock "
            "them or change the URDF"
        )


def _layout(model: Any, joints: Sequence[int]) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """Index arrays from q to Pinocchio's configuration.

    ``(simple_q, simple_v, cos_q, cont_v)``: ``configuration[simple_q] = q[simple_v]`` for
    revolute and prismatic joints, ``configuration[cos_q], configuration[cos_q + 1] = cos,
    sin of q[cont_v]`` for continuous joints. A joint's index in q is its velocity index.
    """
    simple = [j for j in joints if not _is_continuous(model, j)]
    continuous = [j for j in joints if _is_continuous(model, j)]

    def index(values: list[int]) -> IntArray:
        array = np.array(values, dtype=np.intp)
        array.setflags(write=False)
        return array

    return (
        index([int(model.idx_qs[j]) for j in simple]),
        index([int(model.idx_vs[j]) for j in simple]),
        index([int(model.idx_qs[j]) for j in continuous]),
        index([int(model.idx_vs[j]) for j in continuous]),
    )


FRAME_TYPES: dict[str, Any] = {
    "body": pin.FrameType.BODY,
    "joint": pin.FrameType.JOINT,
    "fixed_joint": pin.FrameType.FIXED_JOINT,
    "op_frame": pin.FrameType.OP_FRAME,
    "sensor": pin.FrameType.SENSOR,
}
"""The values of ``frame_type``: Pinocchio's frame types (a URDF link is a ``body``)."""


def frame_type_name(frame: Any) -> str:
    """The :data:`FRAME_TYPES` key of a Pinocchio frame's type."""
    return next(key for key, value in FRAME_TYPES.items() if frame.type == value)


def _frame_id(model: Any, name: str, frame_type: str | None, urdf: Path) -> int:
    """The index of the frame of that name (and type): exactly one must match."""
    if frame_type is not None and frame_type not in FRAME_TYPES:
        raise InvalidInputError(
            f"frame_type must be one of {', '.join(FRAME_TYPES)}, got {frame_type!r}"
        )
    named = [i for i, frame in enumerate(model.frames) if frame.name == name]
    matches = [
        i for i in named if frame_type is None or model.frames[i].type == FRAME_TYPES[frame_type]
    ]
    if not named:
        frames = [frame.name for frame in model.frames]
        kind = "frames"
        if len(frames) > _LISTED_FRAMES:  # a humanoid has hundreds: its links are enough
            frames = [frame.name for frame in model.frames if frame.type == pin.FrameType.BODY]
            kind = "links (body frames)"
        raise RobotModelError(
            f"end_effector frame {name!r} is not in {str(urdf)!r}; available {kind}: "
            f"{', '.join(frames)} (`predik robot {urdf}` lists every frame by body)"
        )
    if len(matches) == 1:
        return matches[0]
    described = "; ".join(
        f"{frame_type_name(model.frames[i])} frame on joint "
        f"{model.names[model.frames[i].parentJoint]!r}"
        for i in (matches or named)
    )
    if not matches:
        raise RobotModelError(
            f"end_effector frame {name!r} of type {frame_type!r} is not in {str(urdf)!r}; "
            f"frames of that name: {described}"
        )
    if frame_type is None:
        kinds = sorted({frame_type_name(model.frames[i]) for i in matches})
        raise RobotModelError(
            f"end_effector frame {name!r} is ambiguous in {str(urdf)!r}: {len(matches)} frames "
            f"have that name ({described}); choose one with frame_type = "
            + " or ".join(repr(kind) for kind in kinds)
        )
    raise RobotModelError(
        f"end_effector frame {name!r} of type {frame_type!r} is ambiguous in {str(urdf)!r} "
        f"({described}); rename one of them in the URDF"
    )


def _tool_frame(model: Any, frame_id: int, offset: ArrayLike | None, rpy: ArrayLike | None) -> int:
    """The frame the task moves: ``frame_id``, or a frame added at the tool offset.

    A frame is added (type ``OP_FRAME``, fixed to the same joint) for a tool offset or
    rotation, and also when the frame's name is shared by another frame, so that
    :attr:`PinocchioRobot.frame_name` is unique (pink looks frames up by name).
    """
    frame = model.frames[frame_id]
    shared = sum(1 for other in model.frames if other.name == frame.name) > 1
    if offset is None and rpy is None and not shared:
        return frame_id
    translation = np.zeros(3) if offset is None else as_float_array("tool_offset", offset, (3,))
    rotation = (
        np.eye(3)
        if rpy is None
        else np.asarray(pin.rpy.rpyToMatrix(as_float_array("tool_rpy", rpy, (3,))), dtype=float)
    )
    check_position_magnitude("tool_offset", translation)
    suffix = "_tool" if offset is not None or rpy is not None else f"@{frame_type_name(frame)}"
    name = f"{frame.name}{suffix}"
    while model.existFrame(name):  # a URDF link may already bear the name
        name += "_"
    placement = frame.placement * pin.SE3(rotation, translation)
    added = pin.Frame(name, frame.parentJoint, frame_id, placement, pin.FrameType.OP_FRAME)
    return int(model.addFrame(added, False))


def _bound_by_mimic(
    plain: Any,
    mimic: str,
    law: Mimic,
    names: Sequence[str],
    lower: FloatArray,
    upper: FloatArray,
    velocity: FloatArray,
) -> None:
    """Narrow the master's bounds, in place, so that the mimic joint keeps its own limits.

    With q_m = a q + b: q_m in [lo_m, hi_m] gives q in [(lo_m - b)/a, (hi_m - b)/a] (swapped
    for a < 0), and |q̇_m| <= v_m gives |q̇| <= v_m / |a|.
    """
    master, a, b = law
    if a == 0.0 or master not in names:
        return
    i = names.index(master)
    joint = int(plain.getJointId(mimic))
    if int(plain.joints[joint].nq) == 1:
        start = int(plain.idx_qs[joint])
        lo_m, hi_m = float(plain.lowerPositionLimit[start]), float(plain.upperPositionLimit[start])
        if abs(lo_m) < _UNBOUNDED and abs(hi_m) < _UNBOUNDED:
            ends = sorted(((lo_m - b) / a, (hi_m - b) / a))
            lower[i], upper[i] = max(lower[i], ends[0]), min(upper[i], ends[1])
            if lower[i] > upper[i]:
                raise RobotModelError(
                    f"mimic joint {mimic!r} ({mimic} = {a:g} · {master} + {b:g}) can never lie "
                    f"within its limits [{lo_m}, {hi_m}] while {master!r} lies within its own; "
                    "fix the limits or the mimic tag in the URDF"
                )
    v_m = float(plain.velocityLimit[int(plain.idx_vs[joint])])
    if 0.0 < v_m < _UNBOUNDED:
        velocity[i] = min(velocity[i], v_m / abs(a))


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
            f"no movable joint left: {str(urdf)!r} has no revolute, continuous or prismatic "
            "joint (only fixed ones), so there is nothing to control; give a URDF with movable "
            "joints"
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


def _chain_reach(model: Any, frame_id: int, plain: Any) -> tuple[FloatArray, float]:
    """Origin of the chain's first joint [m] and an upper bound of the distance to the frame.

    A prismatic joint adds its stroke, read in ``plain`` (the model without mimic joints, where
    a mimic joint keeps its own type and limits).
    """
    frame = model.frames[frame_id]
    joint = int(frame.parentJoint)
    reach = float(np.linalg.norm(frame.placement.translation))
    base = np.zeros(3)
    while joint > 0:
        placement = model.jointPlacements[joint]
        own = int(plain.getJointId(model.names[joint]))
        if _joint_type(plain.joints[own].shortname()) == "prismatic":
            start = plain.idx_qs[own]
            stroke = max(abs(plain.lowerPositionLimit[start]), abs(plain.upperPositionLimit[start]))
            reach += float(stroke) if np.isfinite(stroke) and stroke < _UNBOUNDED else np.inf
        parent = int(model.parents[joint])
        if parent == 0:
            base = np.array(placement.translation, dtype=float)
        else:
            reach += float(np.linalg.norm(placement.translation))
        joint = parent
    return readonly(base), reach
