"""Quadratic costs over the horizon (Sections 3.4–3.5)."""

from .base import Cost, CostSum, QuadraticCost, zero_cost
from .terms import (
    InputEffort,
    JointRangeAvailability,
    MinimumEffort,
    StateTracking,
    paper_cost,
    range_weights,
)

__all__ = [
    "Cost",
    "CostSum",
    "InputEffort",
    "JointRangeAvailability",
    "MinimumEffort",
    "QuadraticCost",
    "StateTracking",
    "paper_cost",
    "range_weights",
    "zero_cost",
]
