"""Initial configurations: the one on the task's start closest to a reference posture."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize

from ..exceptions import WorkspaceError
from ..limits.bounds import JointBounds
from ..validation import FloatArray, as_float_array
from .base import Robot


def closest_configuration(
    robot: Robot,
    point: ArrayLike,
    bounds: JointBounds,
    reference: ArrayLike | None = None,
    guess: ArrayLike | None = None,
    tolerance: float = 1e-10,
    restarts: int = 8,
) -> FloatArray:
    """Solve ``min ‖q - q_ref‖²`` s.t. ``f(q) = point`` and the position bounds (SLSQP).

    Args:
        robot: Kinematics.
        point: End-effector position to reach, shape ``(position_dim,)`` [m].
        bounds: Joint bounds (the position range is enforced).
        reference: q_ref; default the middle of the position range.
        guess: Starting point; default ``reference``.
        tolerance: Largest accepted ‖f(q) - point‖ [m].
        restarts: Extra seeded random starts around ``guess``.

    Raises:
        WorkspaceError: If no configuration within the bounds reaches the point.
    """
    target = as_float_array("point", point, (robot.position_dim,))
    q_ref = (
        bounds.mid_range
        if reference is None
        else as_float_array("reference", reference, (robot.n_joints,))
    )
    q_start = q_ref if guess is None else as_float_array("guess", guess, (robot.n_joints,))
    lower, upper = np.maximum(bounds.position_min, -1e3), np.minimum(bounds.position_max, 1e3)
    box = list(zip(lower, upper, strict=True))
    constraint = {
        "type": "eq",
        "fun": lambda q: robot.position(q) - target,
        "jac": lambda q: robot.position_jacobian(q),
    }
    # A singular start (an arm stretched straight) can stall SLSQP: try a few seeded starts.
    rng = np.random.default_rng(0)
    starts = [q_start] + [
        np.clip(q_start + 0.3 * rng.standard_normal(robot.n_joints), lower, upper)
        for _ in range(restarts)
    ]
    best: FloatArray | None = None
    for start in starts:
        result = minimize(
            lambda q: float(np.sum((q - q_ref) ** 2)),
            start,
            jac=lambda q: 2.0 * (q - q_ref),
            constraints=[constraint],
            bounds=box,
            method="SLSQP",
            options={"ftol": 1e-14, "maxiter": 500},
        )
        q = _polish(robot, np.clip(result.x, lower, upper), target)
        if np.linalg.norm(robot.position(q) - target) <= tolerance and (
            best is None or np.sum((q - q_ref) ** 2) < np.sum((best - q_ref) ** 2) - 1e-12
        ):
            best = q
    q = starts[0] if best is None else best
    miss = float(np.linalg.norm(robot.position(q) - target))
    inside = bool(
        np.all(q >= bounds.position_min - 1e-9) and np.all(q <= bounds.position_max + 1e-9)
    )
    if miss > tolerance or not inside:
        raise WorkspaceError(
            f"no configuration within the joint bounds reaches {target.tolist()} "
            f"(closest found misses it by {miss:.3g} m)"
        )
    return q


def _polish(robot: Robot, q: FloatArray, target: FloatArray) -> FloatArray:
    """Gauss-Newton steps in the minimum-norm direction until f(q) meets the target."""
    for _ in range(20):
        residual = target - robot.position(q)
        if np.linalg.norm(residual) < 1e-14:
            break
        q = q + np.linalg.pinv(robot.position_jacobian(q)) @ residual
    return q
