"""Joint bounds and their inequality rows over the horizon (eqs. 34–36)."""

from .bounds import DERIVATIVE_NAMES, UNITS, JointBounds
from .horizon import input_box, input_rate_rows, state_bound_rows
from .rows import InequalityRows, stack_rows

__all__ = [
    "DERIVATIVE_NAMES",
    "UNITS",
    "InequalityRows",
    "JointBounds",
    "input_box",
    "input_rate_rows",
    "stack_rows",
    "state_bound_rows",
]
