"""What a user needs to write a scenario file for a URDF: its joints, frames and poses.

:func:`describe_robot` loads a named model or a URDF file (:class:`PinocchioRobot`, with a named
model's defaults) and returns its joints (type, state, bounds with their units and where they
come from), its frames grouped by the body they are fixed to, and the pose of one frame at a
configuration; ``predik robot`` prints it (:mod:`predik.cli.robot`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array
from .base import joint_unit
from .models import model_info, model_urdf
from .pinocchio import PinocchioRobot, _joint_type, _load, frame_type_name

__all__ = ["FrameGroup", "JointInfo", "RobotDescription", "describe_robot", "load_robot"]

_ANY_FRAME = "universe"  # Pinocchio's world frame: every model has exactly one


@dataclass(frozen=True)
class JointInfo:
    """A movable joint of the URDF.

    Attributes:
        name: The URDF's joint name.
        kind: ``"revolute"``, ``"continuous"`` or ``"prismatic"``.
        state: ``"active"`` (an entry of q), ``"locked"`` or ``"mimic"``.
        position: ``(min, max)`` [rad or m]; ``±inf`` where unbounded.
        velocity: ``(min, max)`` [rad/s or m/s].
        acceleration: ``(min, max)`` [rad/s² or m/s²] of an active joint, else NaN.
        jerk: ``(min, max)`` [rad/s³ or m/s³] of an active joint, else NaN.
        mimic: ``"= a · master + b"`` for a mimic joint, else ``""``.
    """

    name: str
    kind: str
    state: str
    position: tuple[float, float]
    velocity: tuple[float, float]
    acceleration: tuple[float, float]
    jerk: tuple[float, float]
    mimic: str = ""

    def unit(self, derivative: int = 0) -> str:
        """The unit of this joint's ``derivative``-th derivative (``"m/s"``, ``"rad/s²"``, …)."""
        return joint_unit(self.kind, derivative)


@dataclass(frozen=True)
class FrameGroup:
    """The frames fixed to one body: the one a joint moves (or the world, for ``universe``).

    Attributes:
        joint: The joint that moves the body (``"universe"`` for the fixed base).
        frames: ``(name, type)`` pairs in the URDF's order; the type is a
            :data:`~predik.robots.pinocchio.FRAME_TYPES` key.
    """

    joint: str
    frames: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class RobotDescription:
    """Joints, frames and a frame pose of a robot; see :func:`describe_robot`.

    Attributes:
        name: The robot's name.
        urdf: Its URDF file.
        joints: Every movable joint of the URDF.
        sources: Where the active joints' bounds come from, per derivative.
        frames: The frames, grouped by body.
        ambiguous: Frame names shared by several frames (choose with ``frame_type``).
        frame: The frame whose pose is given (``""``: none).
        q: The configuration of the pose, one entry per active joint [rad or m].
        position: The frame's origin in the world [m].
        rotation: The frame's rotation matrix in the world.
    """

    name: str
    urdf: Path
    joints: tuple[JointInfo, ...]
    sources: dict[str, str]
    frames: tuple[FrameGroup, ...]
    ambiguous: tuple[str, ...]
    frame: str
    q: FloatArray
    position: FloatArray
    rotation: FloatArray

    @property
    def rpy(self) -> FloatArray:
        """The rotation as roll, pitch, yaw [rad] (R = Rz Ry Rx), the ``rpy`` keys' convention."""
        return np.asarray(pin.rpy.matrixToRpy(self.rotation), dtype=float)


def load_robot(
    model_or_urdf: str, frame: str | None = None, frame_type: str | None = None
) -> tuple[PinocchioRobot, str]:
    """A named model (its defaults) or a URDF file, and the frame its pose is given of.

    Where Pinocchio cannot build the URDF's mimic joints, they are locked with their masters
    (the only way predik can load such a file).

    Args:
        model_or_urdf: A model name (:func:`~predik.robots.models.model_names`) or a URDF path.
        frame: The frame of the pose; default the model's end effector (none for a URDF).
        frame_type: Chooses among frames of one name.

    Returns:
        The robot, and the frame name (``""`` when there is no frame to give the pose of).
    """
    path = Path(model_or_urdf)
    is_file = model_or_urdf.endswith(".urdf") or path.is_file()
    info = None if is_file else model_info(model_or_urdf)
    shown = frame or ("" if info is None else info.end_effector)
    urdf = path if info is None else model_urdf(model_or_urdf)
    locked: list[str] | None = None
    if _needs_locked_mimics(urdf):
        loaded = _load(urdf)
        locked = sorted(set(loaded.mimics) | {law.master for law in loaded.mimics.values()})
    if info is None:
        return PinocchioRobot(path, shown or _ANY_FRAME, locked or (), frame_type=frame_type), shown
    if frame is None:  # the model's default frame (and its frame_type), or any frame
        end = None if info.end_effector else _ANY_FRAME
        return PinocchioRobot.from_model(model_or_urdf, end, locked), shown
    robot = PinocchioRobot.from_model(model_or_urdf, frame, locked, frame_type=frame_type)
    return robot, shown


def _needs_locked_mimics(urdf: Path) -> bool:
    """Whether a URDF has mimic joints that Pinocchio cannot build (they must be locked)."""
    if not urdf.is_file():
        return False  # PinocchioRobot says why
    return not _load(urdf).native


def describe_robot(
    model_or_urdf: str,
    frame: str | None = None,
    q: ArrayLike | None = None,
    frame_type: str | None = None,
) -> RobotDescription:
    """Joints, frames (by body) and the pose of ``frame`` at ``q``.

    Args:
        model_or_urdf: A model name or a URDF path.
        frame: The frame whose pose is given; default the model's end effector.
        q: Configuration of the active joints [rad or m]; default the model's home, else the
            middle of each joint's range (0 where a joint is unbounded).
        frame_type: Chooses among frames of one name.

    Raises:
        InvalidInputError: If the model or file is unknown, the frame is unknown or ambiguous
            (the message lists the matches), or ``q`` has the wrong length.
    """
    robot, shown = load_robot(model_or_urdf, frame, frame_type)
    home = _home(model_or_urdf, robot)
    configuration = (
        home if q is None else as_float_array("q", q, (robot.n_joints,), allow_inf=False)
    )
    if q is not None and configuration.shape != (robot.n_joints,):
        raise InvalidInputError(f"q must have {robot.n_joints} entries, got {configuration.size}")
    position, rotation = robot.frame_pose(configuration)
    names = [frame.name for frame in robot._loaded.model.frames]
    ambiguous = tuple(sorted({name for name in names if names.count(name) > 1}))
    return RobotDescription(
        name=robot.name,
        urdf=robot.urdf,
        joints=_joints(robot),
        sources=dict(robot.bound_sources),
        frames=_frame_groups(robot),
        ambiguous=ambiguous,
        frame=shown,
        q=configuration,
        position=position,
        rotation=rotation,
    )


def _home(model_or_urdf: str, robot: PinocchioRobot) -> FloatArray:
    """A named model's home configuration, else mid-range (0 where unbounded)."""
    if not Path(model_or_urdf).is_file() and not model_or_urdf.endswith(".urdf"):
        home = model_info(model_or_urdf).home
        if len(home) == robot.n_joints:
            return np.asarray(home, dtype=float)
    return np.array(robot.bounds.mid_range)


def _joints(robot: PinocchioRobot) -> tuple[JointInfo, ...]:
    """Every movable joint of the URDF, in its order, with its state and bounds."""
    loaded = robot._loaded
    plain = loaded.plain
    nan = (float("nan"), float("nan"))
    out = []
    for j in range(1, plain.njoints):
        name = str(plain.names[j])
        kind = _joint_type(plain.joints[j].shortname())
        limits: list[tuple[float, float]]
        if name in robot.joint_names:
            i = robot.joint_names.index(name)
            bounds = robot.bounds
            limits = [(float(bounds.of(d)[0][i]), float(bounds.of(d)[1][i])) for d in range(4)]
            state = "active"
        else:
            start, v = int(plain.idx_qs[j]), int(plain.idx_vs[j])
            lo, hi = float(plain.lowerPositionLimit[start]), float(plain.upperPositionLimit[start])
            if kind == "continuous":
                lo, hi = -np.inf, np.inf
            speed = float(plain.velocityLimit[v]) or np.inf
            limits = [(lo, hi), (-speed, speed), nan, nan]
            state = "mimic" if name in robot.mimic_joints else "locked"
        law = loaded.mimics.get(name)
        mimic = "" if law is None else f"= {law.multiplier:g} · {law.master} + {law.offset:g}"
        position, velocity, acceleration, jerk = limits
        out.append(JointInfo(name, kind, state, position, velocity, acceleration, jerk, mimic))
    return tuple(out)


def _frame_groups(robot: PinocchioRobot) -> tuple[FrameGroup, ...]:
    """The URDF's frames grouped by the joint that moves them (the whole model's joints)."""
    model = robot._loaded.model
    groups: dict[int, list[tuple[str, str]]] = {}
    for frame in model.frames:
        groups.setdefault(int(frame.parentJoint), []).append(
            (str(frame.name), frame_type_name(frame))
        )
    return tuple(FrameGroup(str(model.names[j]), tuple(groups[j])) for j in sorted(groups))
