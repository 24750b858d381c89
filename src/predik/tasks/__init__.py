"""Cartesian references (paths × timing laws, orientations) and the tasks built on them."""

from .orientation import FixedOrientation, OrientationReference, SlerpOrientation
from .paths import Circle, Line, Path, Waypoints
from .pose import PoseTask
from .reference import CartesianReference
from .streaming import (
    MotionLimits,
    StreamingPoseTask,
    StreamingPositionTask,
    StreamingReference,
    TargetStream,
)
from .task import PositionTask, Task, check_initial_error, parse_axes
from .timing import Quintic, TimingLaw, Trapezoidal

__all__ = [
    "CartesianReference",
    "Circle",
    "FixedOrientation",
    "Line",
    "MotionLimits",
    "OrientationReference",
    "Path",
    "PoseTask",
    "PositionTask",
    "Quintic",
    "SlerpOrientation",
    "StreamingPoseTask",
    "StreamingPositionTask",
    "StreamingReference",
    "TargetStream",
    "Task",
    "TimingLaw",
    "Trapezoidal",
    "Waypoints",
    "check_initial_error",
    "parse_axes",
]
