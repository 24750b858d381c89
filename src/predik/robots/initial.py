"""Initial configurations: the one on the task's start closest to a reference posture."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize

from ..exceptions import WorkspaceError
from ..limits.bounds import JointBounds
from ..validation import FloatArray, as_float_array, as_positive_float
from .base import Robot

EXACT = 1e-10
"""[m or rad] An error this small is on the target: the searches aim at it whatever the
tolerance they accept."""
START_TOLERANCE = 1e-3
"""[m or rad] The searches' default accepted error: the controllers' default ``start_tolerance``
(the start error their check accepts), so that a start they would accept is not refused."""
_BOX = 1e3  # [rad or m]: an unbounded joint is searched within ±_BOX
_SPREAD = np.pi  # [rad]: half-width of the spread starts' range on a joint without bounds


def closest_configuration(
    robot: Robot,
    point: ArrayLike,
    bounds: JointBounds,
    reference: ArrayLike | None = None,
    guess: ArrayLike | None = None,
    tolerance: float = START_TOLERANCE,
    restarts: int = 8,
) -> FloatArray:
    """Solve ``min ‖q - q_ref‖²`` s.t. ``f(q) = point`` and the position bounds (SLSQP).

    Each start is solved by SLSQP and polished by Gauss-Newton steps that stay within the
    bounds. The starts are ``guess``, then ``restarts`` seeded random ones around it; if none
    reaches the point (narrow bounds clip the starts around ``guess`` onto the faces of the
    box), ``4 n`` more spread over the whole box.

    Args:
        robot: Kinematics.
        point: End-effector position to reach, shape ``(position_dim,)`` [m].
        bounds: Joint bounds (the position range is enforced).
        reference: q_ref; default the middle of the position range.
        guess: Starting point; default ``reference``.
        tolerance: Largest accepted ‖f(q) - point‖ [m]: a scenario passes its controllers'
            ``start_tolerance``, the error they accept at the start. The polish reaches
            rounding error wherever the Jacobian has full rank, whatever this tolerance.
        restarts: Extra seeded random starts around ``guess``.

    Raises:
        WorkspaceError: If no configuration within the bounds reaches the point within
            ``tolerance``; the message gives the smallest miss found.
    """
    target = as_float_array("point", point, (robot.position_dim,))
    tolerance = as_positive_float("tolerance", tolerance)
    q_ref = (
        bounds.mid_range
        if reference is None
        else as_float_array("reference", reference, (robot.n_joints,))
    )
    q_start = q_ref if guess is None else as_float_array("guess", guess, (robot.n_joints,))
    lower = np.maximum(bounds.position_min, -_BOX)
    upper = np.minimum(bounds.position_max, _BOX)
    rng = np.random.default_rng(0)
    # A singular start (an arm stretched straight) can stall SLSQP: try a few seeded starts.
    starts = [q_start] + [
        np.clip(q_start + 0.3 * rng.standard_normal(robot.n_joints), lower, upper)
        for _ in range(restarts)
    ]
    found = [_solve(robot, target, q_ref, start, lower, upper) for start in starts]
    best = _closest(robot, found, target, q_ref, tolerance)
    if best is None:
        spread = _spread_starts(lower, upper, q_start, 4 * robot.n_joints, rng)
        found += [_solve(robot, target, q_ref, start, lower, upper) for start in spread]
        best = _closest(robot, found, target, q_ref, tolerance)
    if best is None:
        miss = min(float(np.linalg.norm(robot.position(q) - target)) for q in found)
        raise WorkspaceError(
            f"no configuration within the joint bounds reaches {target.tolist()}: the closest "
            f"found misses it by {miss:.3g} m (tolerance {tolerance:g} m); widen the position "
            "bounds, move the task's start, or give the initial configuration"
        )
    return best


def _solve(
    robot: Robot,
    target: FloatArray,
    q_ref: FloatArray,
    start: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
) -> FloatArray:
    """SLSQP from ``start``, then the polish; the result lies within ``[lower, upper]``."""
    result = minimize(
        lambda q: float(np.sum((q - q_ref) ** 2)),
        start,
        jac=lambda q: 2.0 * (q - q_ref),
        constraints=[
            {
                "type": "eq",
                "fun": lambda q: robot.position(q) - target,
                "jac": lambda q: robot.position_jacobian(q),
            }
        ],
        bounds=list(zip(lower, upper, strict=True)),
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    return _polish(robot, np.clip(result.x, lower, upper), target, lower, upper)


def _closest(
    robot: Robot,
    candidates: list[FloatArray],
    target: FloatArray,
    q_ref: FloatArray,
    tolerance: float,
) -> FloatArray | None:
    """The candidate within ``tolerance`` of the target closest to q_ref (the first on ties).

    Candidates on the target to :data:`EXACT` come first: one that stalled short of it (at a
    singular configuration) is taken only when no other is within the tolerance.
    """
    best: FloatArray | None = None
    best_key = (True, np.inf)
    for q in candidates:
        miss = float(np.linalg.norm(robot.position(q) - target))
        if miss > tolerance:
            continue
        key = (miss > EXACT, float(np.sum((q - q_ref) ** 2)))
        if (
            best is None
            or key[0] < best_key[0]
            or (key[0] == best_key[0] and key[1] < best_key[1] - 1e-12)
        ):
            best, best_key = q, key
    return best


def _spread_starts(
    lower: FloatArray, upper: FloatArray, centre: FloatArray, count: int, rng: np.random.Generator
) -> list[FloatArray]:
    """``count`` seeded starts uniform in the box (±π about ``centre`` where it is unbounded)."""
    low = np.where(lower > -_BOX, lower, centre - _SPREAD)
    high = np.where(upper < _BOX, upper, centre + _SPREAD)
    return [rng.uniform(low, high) for _ in range(count)]


def _polish(
    robot: Robot, q: FloatArray, target: FloatArray, lower: FloatArray, upper: FloatArray
) -> FloatArray:
    """Gauss-Newton steps in the minimum-norm direction until f(q) meets the target.

    The steps stay within ``[lower, upper]`` (:func:`bounded_step`): a clipped step would miss
    the target again.
    """
    for _ in range(20):
        residual = target - robot.position(q)
        if np.linalg.norm(residual) < 1e-14:
            break
        step = bounded_step(robot.position_jacobian(q), residual, q, lower, upper)
        q = np.clip(q + step, lower, upper)
    return q


def bounded_step(
    J: FloatArray,
    error: FloatArray,
    q: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    damping: float = 0.0,
) -> FloatArray:
    """The least-norm ``dq`` with ``J dq = error`` that leaves ``q + dq`` within the bounds.

    A joint that the step would push through a bound is held where it is and the other joints
    take the step (an active set, at most n passes); joints far inside the bounds see the plain
    Gauss-Newton step.

    Args:
        J: Jacobian, shape ``(m, n)``.
        error: Task error to remove, shape ``(m,)``.
        q: Current configuration, shape ``(n,)``.
        lower: Lower bounds on q, shape ``(n,)``.
        upper: Upper bounds on q, shape ``(n,)``.
        damping: λ² of the damped least squares ``Jᵀ (J Jᵀ + λ² I)⁻¹ e``; 0 for J⁺ e.
    """
    free = np.ones(q.size, dtype=bool)
    step = np.zeros(q.size)
    for _ in range(q.size):
        Jf = J[:, free]
        step = np.zeros(q.size)
        if damping > 0.0:
            step[free] = Jf.T @ np.linalg.solve(Jf @ Jf.T + damping * np.eye(J.shape[0]), error)
        else:
            step[free] = np.linalg.pinv(Jf) @ error
        through = free & ((q + step < lower) | (q + step > upper))
        if not through.any():
            break
        free &= ~through
    return step
