"""Cartesian references (paths × timing laws, orientations) and the tasks built on them."""

from .orientation import FixedOrientation, OrientationReference, SlerpOrientation
from .paths import Circle, Line, Path, Waypoints
from .pose import PoseTask
from .reference import CartesianReference
from .task import PositionTask, Task, check_initial_error, parse_axes
from .timing import Quintic, TimingLaw, Trapezoidal

__all__ = [
    "CartesianReference",
    "Circle",
    "FixedOrientation",
    "Line",
    "OrientationReference",
    "Path",
    "PoseTask",
    "PositionTask",
    "Quintic",
    "SlerpOrientation",
    "Task",
    "TimingLaw",
    "Trapezoidal",
    "Waypoints",
    "check_initial_error",
    "parse_axes",
]
