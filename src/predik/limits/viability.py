r"""The viable tail: rows at the end of the control horizon that keep every joint able to stop.

With the paper's zero input after the control horizon (eq. 19) the joints of a k = 2 arm coast
at constant velocity, and the bound rows far out ask whether they can coast for the rest of
the horizon. The right question is whether each joint can still *brake to rest* inside its
position bounds (viability; Del Prete 2018, Faroni et al. 2018). For a joint at position q with
velocity v ≥ 0 and deceleration A toward its upper limit that is

.. math::  q + d(v) \le q_{max}, \qquad d(v) = \frac{v^2}{2A},

a convex condition, not linear. predik replaces d by a convex piecewise-linear upper bound
:math:`\bar d(v) = \max_i (c_i v - e_i) \ge d(v)` with N segments over :math:`0 \le v \le \bar v`,
the i-th of slope :math:`c_i = v_i / A` on :math:`[v_{i-1}, v_i]`, :math:`v_i = i \bar v / N`. Each
segment gives one row, linear in the QP's variables through the predicted state at the end of
the control horizon :math:`b_c`:

.. math::  q(b_c) + c_i\,\dot q(b_c) \le q_{max} + e_i, \qquad i = 1 … N,

and the mirror rows toward the lower limit. The set these rows define is *invariant under
braking at the bound*: along :math:`\ddot q = -A` the row function :math:`q + c_i \dot q` has
the rate :math:`\dot q - A c_i = \dot q - v_i \le 0` wherever row i is the active one
(:math:`\dot q \le v_i`), so a joint that starts inside stays inside while it brakes, and stops
before its limit. It is conservative: at :math:`\bar v` the braking distance it allows for is
:math:`(1 + 1/N)` times the true one, and near rest the joint may approach its limit at most
exponentially, with time constant :math:`c_1 = \bar v / (N A)`.

For k = 3 (jerk control) the braking distance also depends on the acceleration, and the
jerk-limited viable set has no simple polyhedral inner approximation. predik plans the brake
instead: after :math:`b_c` each joint is braked by the critically damped linear feedback
:math:`q^{(3)} = -p^2 \dot q - 2 p \ddot q`, whose whole motion is linear in the state at
:math:`b_c` (:func:`~predik.model.braking_flow`), so the bounds on q, q̇, q̈ and the jerk along it, at
:data:`BRAKING_INSTANTS` instants and at rest, are rows linear in the QP's variables. The pole p
(:func:`braking_pole`) is the largest for which braking from the top speed keeps the
acceleration and jerk bounds.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInputError
from ..model import PredictionModel, braking_flow, joint_response, stack_free_response
from .bounds import JointBounds
from .rows import InequalityRows

VIABILITY_SEGMENTS = 4
"""N, the segments of the braking-distance bound: 4 gives 1.25 × the true distance at the
velocity bound, with 2 N rows per joint."""

BRAKING_INSTANTS = 12
"""M, the instants after b_c at which the k = 3 brake is bounded, spread over 8/p (where the
motion left is e^{-8} ≈ 3e-4 of the initial one), denser near b_c where the brake is fastest."""


def braking_segments(
    top_speed: np.ndarray, deceleration: np.ndarray, segments: int
) -> tuple[np.ndarray, np.ndarray]:
    r"""Slopes :math:`c_i` [s] and offsets :math:`e_i` [rad] of :math:`\bar d(v)` per joint.

    Args:
        top_speed: :math:`\bar v` > 0 [rad/s], ``(n,)``.
        deceleration: A > 0 [rad/s²], ``(n,)`` (inf: the joint stops at once).
        segments: N ≥ 1.

    Returns:
        ``(c, e)``, each ``(N, n)``: :math:`\bar d(v) = \max_i (c_i v - e_i)`, zero at rest.
    """
    speeds = np.arange(1, segments + 1)[:, None] * top_speed / segments  # v_i, (N, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        slopes = np.where(np.isinf(deceleration), 0.0, speeds / deceleration)
    # Continuity at v_i: e_{i+1} = e_i + (c_{i+1} - c_i) v_i, with e_1 = 0.
    offsets = np.zeros_like(slopes)
    offsets[1:] = np.cumsum(np.diff(slopes, axis=0) * speeds[:-1], axis=0)
    return slopes, offsets


def viability_rows(
    model: PredictionModel, bounds: JointBounds, segments: int = VIABILITY_SEGMENTS
) -> list[InequalityRows]:
    r"""The rows of the module docstring at the end of the control horizon :math:`b_c`.

    Toward the upper limit a joint brakes with :math:`|\ddot q_{min}|`, toward the lower one
    with :math:`\ddot q_{max}`; :math:`\bar v` is the velocity bound toward that limit, or the
    fastest speed from which the joint can stop within its range if that is lower. Joints
    with an infinite position limit get no row toward it.

    For k = 3 the rows bound the planned brake instead (:func:`jerk_braking_rows`); the
    segments are not used.

    Raises:
        InvalidInputError: For a number of segments below 1.
    """
    k, n = model.order, model.n_joints
    if isinstance(segments, bool) or not isinstance(segments, int) or segments < 1:
        raise InvalidInputError(f"segments must be a positive integer, got {segments!r}")
    b_c = np.array([model.grid.control_horizon])
    if k == 1:  # the joints stop at b_c: the state bounds there are the viability rows
        return []
    if k == 3:
        return jerk_braking_rows(model, bounds)
    at_end = [joint_response(k, d, b_c, model.grid.control_ends, model.grid.tail) for d in range(k)]
    # q(b_c) and q̇(b_c) of every joint: L ξ0 + F u, rows per joint (the model's orderings).
    (L_q, F_q), (L_v, F_v) = ((stack_free_response(L, n), np.kron(F, np.eye(n))) for L, F in at_end)
    q_lo, q_hi = bounds.of(0)
    v_lo, v_hi = bounds.of(1)
    a_lo, a_hi = bounds.of(2)
    blocks = []
    for sign, limit, speed, deceleration in (
        (1.0, q_hi, v_hi, np.abs(a_lo)),  # toward the upper limit, braking with q̈_min
        (-1.0, -q_lo, -v_lo, a_hi),  # toward the lower limit (mirrored), braking with q̈_max
    ):
        with np.errstate(invalid="ignore"):  # an infinite range: inf, or 0·inf
            reach = np.sqrt(2.0 * deceleration * (q_hi - q_lo))
        top = np.fmin(speed, np.nan_to_num(reach, nan=np.inf, posinf=np.inf))
        finite = np.isfinite(top) & (top > 0.0)
        slopes, offsets = braking_segments(np.where(finite, top, 1.0), deceleration, segments)
        slopes, offsets = np.where(finite, slopes, 0.0), np.where(finite, offsets, 0.0)
        # Mirrored for the lower limit: −q + c (−q̇) ≤ −q_min + e.
        for c_i, e_i in zip(slopes, offsets, strict=True):
            blocks.append(
                InequalityRows(
                    sign * (F_q + c_i[:, None] * F_v),
                    np.hstack((sign * (L_q + c_i[:, None] * L_v), np.zeros((n, n)))),
                    np.full(n, -np.inf),
                    np.where(np.isfinite(limit), limit + e_i, np.inf),
                    np.zeros(n, bool),
                    np.zeros(n, int),
                    np.full(n, model.grid.control_horizon),
                )
            )
    return blocks


def braking_pole(bounds: JointBounds) -> np.ndarray:
    r"""The pole p [1/s] of each joint's k = 3 brake, ``(n,)``: 0 where it needs none.

    With :math:`\bar v` the top speed (the velocity bound, or the fastest speed from which the
    joint can stop within its range, as for k = 2) and A, J the acceleration and jerk bounds
    (the smaller side), p is the largest pole for which the brake from :math:`(\bar v, 0)`
    keeps :math:`|\ddot q| \le A` (its peak is :math:`p \bar v / e`) and from any
    :math:`(|\dot q| \le \bar v, |\ddot q| \le A)` keeps :math:`|q^{(3)}(0)| = |p^2 \dot q
    + 2 p \ddot q| \le J`: :math:`p = \min(e A/\bar v, (\sqrt{A^2 + J \bar v} - A)/\bar v)`.
    Joints without a finite position limit, or whose pole comes out infinite or zero, get 0.
    """
    q_lo, q_hi = bounds.of(0)
    v_lo, v_hi = bounds.of(1)
    a_lo, a_hi = bounds.of(2)
    j_lo, j_hi = bounds.of(3)
    accel = np.fmin(np.abs(a_lo), a_hi)
    jerk = np.fmin(np.abs(j_lo), j_hi)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        reach = np.sqrt(2.0 * accel * (q_hi - q_lo))
        top = np.fmin(np.fmin(np.abs(v_lo), v_hi), np.nan_to_num(reach, nan=np.inf))
        by_acceleration = np.e * accel / top
        by_jerk = (np.sqrt(accel**2 + jerk * top) - accel) / top
        pole = np.fmin(by_acceleration, by_jerk)
    limited = np.isfinite(q_lo) | np.isfinite(q_hi)
    usable = limited & np.isfinite(pole) & (pole > 0.0)
    return np.where(usable, pole, 0.0)


def tail_pole(bounds: JointBounds) -> float | None:
    """The one pole of every joint's brake: the smallest of :func:`braking_pole`.

    The arm's prediction model keeps one response for all joints; None if no joint needs a
    brake.
    """
    poles = braking_pole(bounds)
    return float(poles[poles > 0.0].min()) if (poles > 0.0).any() else None


def jerk_braking_rows(
    model: PredictionModel, bounds: JointBounds, instants: int = BRAKING_INSTANTS
) -> list[InequalityRows]:
    r"""Rows bounding the planned k = 3 brake after :math:`b_c` (module docstring).

    The brake starts from the predicted state :math:`x(b_c) = L_r \xi_0 + F_r u` (r = 0, 1,
    2) and its d-th derivative at :math:`b_c + t` is :math:`\sum_r \Phi_{dr}(t)\, x_r(b_c)`
    (:func:`~predik.model.braking_flow`): rows on q, q̇, q̈ and the jerk at M instants
    :math:`t_m = (m/M)^2\, 8/p`, the jerk also at :math:`t = 0^+` (where it jumps from the
    last input to the feedback), and the rest position :math:`q(\infty)` inside the position
    bounds. Hard rows: a plan that cannot brake within its bounds is not a plan.
    """
    k, n = model.order, model.n_joints
    braked = braking_pole(bounds) > 0.0
    pole = model.tail_pole if model.tail_pole is not None else tail_pole(bounds)
    if pole is None:
        return []
    b_c = model.grid.control_horizon
    at_end = [
        joint_response(k, d, np.array([b_c]), model.grid.control_ends, model.grid.tail)
        for d in range(k)
    ]
    L_x = [stack_free_response(L, n) for L, _ in at_end]  # (n, n k) each, r = 0, 1, 2
    F_x = [np.kron(F, np.eye(n)) for _, F in at_end]  # (n, n c) each
    fractions = (np.arange(1, instants + 1) / instants) ** 2
    after = np.concatenate(([0.0], fractions * 8.0 / pole, [np.inf]))[:, None]
    response = braking_flow(np.array([pole]), after)[..., 0]  # (m, 4, 3)
    blocks = []
    for i, t in enumerate(after):
        first, rest = i == 0, bool(np.isinf(t[0]))
        for d in range(4):
            if (first and d < 3) or (rest and d > 0):
                continue  # at b_c the state rows bound q … q̈; at rest only q is left
            lo, hi = bounds.of(d)
            weights = response[i, d]  # (3,)
            G = np.einsum("r,rij->ij", weights, F_x[:3])
            M = np.einsum("r,rij->ij", weights, L_x[:3])
            blocks.append(
                InequalityRows(
                    G,
                    np.hstack((M, np.zeros((n, n)))),
                    np.where(braked, lo, -np.inf),
                    np.where(braked, hi, np.inf),
                    np.zeros(n, bool),
                    np.full(n, d),
                    np.full(n, b_c + (8.0 / pole if rest else t[0])),  # rest: the last one's
                )
            )
    return blocks
