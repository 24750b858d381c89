r"""The posture of the joint-range cost (41): its target q̄ and weight W, as scenarios set them.

The paper's planar experiment pulls every joint toward the middle of its range with W = I
(Section 4). On a real arm that is a motion of its own: the UR10's mid-range posture is not its
working posture, and a 10 cm line swings its wrist by two radians at its velocity limit. A
scenario on a URDF robot therefore defaults to

- q̄ = q0, the initial configuration (the posture pink's ``PostureTask`` keeps): the
  redundancy keeps the arm where the user put it;
- W = diag(2 / (q_max − q_min)) (:func:`~predik.costs.terms.range_weights`): each joint's
  displacement in half ranges, so that metres and radians, wide and narrow joints count alike.

The paper's built-in keeps q̄ mid-range and W = I. A scenario file chooses with the
``[controller]`` keys ``range_reference = "initial" | "mid-range" | [q̄_1, …]`` and
``range_weight = "range" | "identity" | number | [W_11, …] | [[…], …]`` (docs/scenarios.md);
the local QPs' attraction and the pink baseline's posture read the same q̄ and W
(:class:`~predik.controllers.tuning.Tuning`), so a comparison stays fair.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..costs.terms import range_weights
from ..exceptions import ScenarioError
from ..limits.bounds import JointBounds
from ..robots.base import Robot, joint_types
from ..validation import FloatArray, as_float_array

POSTURES: tuple[str, ...] = ("initial", "mid-range")
"""The named values of ``range_reference``: q̄ = q0, or the middle of the position bounds."""

WEIGHTINGS: tuple[str, ...] = ("range", "identity")
"""The named values of ``range_weight``: W = diag(2 / range), or W = I (the paper's)."""

UNBOUNDED_RANGE: dict[str, float] = {
    "revolute": 2.0 * np.pi,
    "continuous": 2.0 * np.pi,
    "prismatic": 2.0,
}
"""The range [rad or m] that an unbounded joint is weighed as, by joint type: a full turn for a
rotation (a continuous joint's circle), 2 m for a translation (W = 1/m)."""


def posture_weights(robot: Robot, bounds: JointBounds) -> FloatArray:
    """The diagonal of W = diag(2 / (q_max − q_min)) [1/rad or 1/m], ``(n,)``, always finite.

    Unbounded joints are weighed as a range of :data:`UNBOUNDED_RANGE` of their type.
    """
    assumed = np.array([UNBOUNDED_RANGE.get(kind, 2.0 * np.pi) for kind in joint_types(robot)])
    return range_weights(bounds, assumed)


def resolve_weight(value: Any, robot: Robot, bounds: JointBounds, where: str) -> Any:
    """``range_weight`` of a file: ``"range"`` and ``"identity"`` resolved, a number kept.

    Returns:
        The diagonal ``(n,)`` for ``"range"``, None (identity) for ``"identity"``, or
        ``value`` itself (checked by :class:`~predik.controllers.tuning.Tuning`).
    """
    if isinstance(value, str):
        if value == "range":
            return posture_weights(robot, bounds)
        if value == "identity":
            return None
        raise ScenarioError(
            f"{where} range_weight must be {' or '.join(map(repr, WEIGHTINGS))}, a number, a "
            f"list of one weight per joint or a matrix, got {value!r}"
        )
    return value


def resolve_reference(value: Any, q0: FloatArray, bounds: JointBounds, where: str) -> Any:
    """``range_reference`` of a file: q0 for ``"initial"``, None (mid-range) for ``"mid-range"``.

    A list is checked to hold one position per joint [rad or m].
    """
    if isinstance(value, str):
        if value == "initial":
            return np.array(q0, dtype=float)
        if value == "mid-range":
            return None
        raise ScenarioError(
            f"{where} range_reference must be {' or '.join(map(repr, POSTURES))} or a list of "
            f"{bounds.n_joints} joint positions, got {value!r}"
        )
    return as_float_array("range_reference", value, (bounds.n_joints,))
