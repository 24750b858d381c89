"""Joint bounds over the whole horizon (eqs. 34–36) and the input box on q^(k)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..exceptions import InvalidInputError
from ..model import PredictionModel
from ..validation import FloatArray, readonly
from .bounds import JointBounds
from .rows import InequalityRows


def implied_instants(model: PredictionModel, derivative: int) -> np.ndarray:
    """Prediction instants whose bound rows on q^(d) are implied by others, ``(p,)`` bool.

    Within an input step (b_{i-1}, b_i] the prediction q^(d)(τ) is a polynomial of degree k − d
    in τ for every input, and after the control horizon of degree k − 1 − d with the zero tail
    (k − d with the hold tail). Where that degree is at most 1, q^(d) is affine on the segment,
    so a bound that holds at the segment's first and last prediction instants holds at every
    instant between them: those rows are redundant (exactly, for hard rows). Example: Table 1,
    k = 2: 28 position rows per joint are dropped, every instant after the control horizon (where
    the joints coast) but the first and the last of the tail.
    """
    grid, k, d = model.grid, model.order, derivative
    taus, ends = grid.prediction_times, grid.control_ends
    segment = np.searchsorted(ends * (1.0 + 1e-12), taus, side="left")  # 0..c-1 steps, c tail
    degree = np.where(segment < ends.size, k - d, k - d - (grid.tail == "zero"))
    if model.tail_pole is not None:  # the k = 3 brake after b_c is no polynomial
        degree = np.where(segment < ends.size, degree, k + 1)
    implied = np.zeros(taus.size, dtype=bool)
    for s in np.unique(segment[degree <= 1]):
        members = np.flatnonzero(segment == s)
        implied[members[1:-1]] = True
    return implied


def state_bound_rows(
    model: PredictionModel,
    bounds: JointBounds,
    derivatives: Iterable[int] | None = None,
    soft_beyond_control_horizon: bool = True,
    beyond_control_horizon: bool = True,
) -> list[InequalityRows]:
    r"""Rows of (36): :math:`q^{(d)}_{min} \le L_d \xi_0 + F_d u \le q^{(d)}_{max}`.

    One block per derivative d, each with a row per joint and prediction instant, except the
    hard rows implied by others (:func:`implied_instants`): exact, the QP only gets smaller.

    Args:
        model: Prediction model (gives L_d, F_d).
        bounds: Joint bounds.
        derivatives: Which d to bound, each in ``0..k-1``; default all.
        soft_beyond_control_horizon: Mark the rows at instants after ``b_c`` soft
            (relaxed first, in the same solve, when the hard problem is infeasible:
            docs/design.md, "Soft rows beyond the control horizon").
        beyond_control_horizon: Bound the instants after ``b_c`` at all.
    """
    k, n = model.order, model.n_joints
    if bounds.n_joints != n:
        raise InvalidInputError(f"bounds are for {bounds.n_joints} joints, the model has {n}")
    chosen = list(range(k)) if derivatives is None else sorted(set(derivatives))
    if any(not 0 <= d < k for d in chosen):
        raise InvalidInputError(f"state bounds apply to derivatives 0..{k - 1}, got {chosen}")
    taus = model.grid.prediction_times
    times = np.repeat(taus, n)  # time-major rows, (n p,)
    after = times > model.grid.control_horizon * (1.0 + 1e-12)
    soft = after & soft_beyond_control_horizon
    blocks = []
    for d in chosen:
        lo, hi = bounds.of(d)
        # Drop the implied rows that are hard. Soft rows stay: their penalty sums over the
        # instants, and with the far rows of the tail reduced to one the plan anticipates less
        # (docs/design.md, "Soft rows beyond the control horizon").
        keep = ~(np.repeat(implied_instants(model, d), n) & ~soft)  # time-major rows, (n p,)
        if not beyond_control_horizon:
            keep &= ~after
        M = np.hstack((model.L(d), np.zeros((n * taus.size, n))))  # (n p, n k + n)
        blocks.append(
            InequalityRows(
                model.F(d)[keep],
                M[keep],
                np.tile(lo, taus.size)[keep],
                np.tile(hi, taus.size)[keep],
                soft[keep],
                np.full(times.size, d)[keep],
                times[keep],
            )
        )
    return blocks


def input_box(model: PredictionModel, bounds: JointBounds) -> tuple[FloatArray, FloatArray]:
    r"""Bounds of (36) on :math:`u_{(\bar t)} = q^{(k)}`: ``(lb, ub)``, each ``(n c,)``."""
    lo, hi = bounds.of(model.order)
    c = model.grid.n_control
    return readonly(np.tile(lo, c)), readonly(np.tile(hi, c))


def input_rate_rows(model: PredictionModel, bounds: JointBounds) -> list[InequalityRows]:
    r"""Bounds on :math:`q^{(k+1)}` as differences of consecutive input steps.

    Row block 1 bounds the jump applied now, :math:`(u_1 - u_{prev})/T`; the others bound
    :math:`(u_i - u_{i-1})/h_i` with :math:`h_i` the mean of the two step durations. This is
    not in the paper: for k = 1 it keeps the finite-difference acceleration within Table 2.
    """
    k, n, c = model.order, model.n_joints, model.grid.n_control
    if k + 1 > 3:
        return []
    lo, hi = bounds.of(k + 1)
    durations = model.grid.control_durations
    spacing = np.concatenate(([model.grid.sample_time], 0.5 * (durations[1:] + durations[:-1])))
    difference = np.eye(c) - np.eye(c, k=-1)  # (u_i - u_{i-1})
    G = np.kron(difference, np.eye(n))  # (n c, n c)
    M = np.zeros((n * c, n * k + n))
    M[:n, n * k :] = -np.eye(n)  # the first jump is measured from u_prev
    times = np.repeat(np.concatenate(([0.0], model.grid.control_ends[:-1])), n)
    return [
        InequalityRows(
            G,
            M,
            np.repeat(spacing, n) * np.tile(lo, c),
            np.repeat(spacing, n) * np.tile(hi, c),
            np.zeros(n * c, bool),
            np.full(n * c, k + 1),
            times,
        )
    ]
