"""Cartesian references (paths × timing laws) and the tasks built on them."""

from .paths import Circle, Line, Path, Waypoints
from .reference import CartesianReference
from .task import PositionTask, Task, check_initial_error, parse_axes
from .timing import Quintic, TimingLaw, Trapezoidal

__all__ = [
    "CartesianReference",
    "Circle",
    "Line",
    "Path",
    "PositionTask",
    "Quintic",
    "Task",
    "TimingLaw",
    "Trapezoidal",
    "Waypoints",
    "check_initial_error",
    "parse_axes",
]
