"""Joint bounds over the whole horizon (eqs. 34–36) and the input box on q^(k)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..exceptions import InvalidInputError
from ..model import PredictionModel
from ..validation import FloatArray, readonly
from .bounds import JointBounds
from .rows import InequalityRows


def state_bound_rows(
    model: PredictionModel,
    bounds: JointBounds,
    derivatives: Iterable[int] | None = None,
    soft_beyond_control_horizon: bool = True,
) -> list[InequalityRows]:
    r"""Rows of (36): :math:`q^{(d)}_{min} \le L_d \xi_0 + F_d u \le q^{(d)}_{max}`.

    One block per derivative d, each with a row per joint and prediction instant.

    Args:
        model: Prediction model (gives L_d, F_d).
        bounds: Joint bounds.
        derivatives: Which d to bound, each in ``0..k-1``; default all.
        soft_beyond_control_horizon: Mark the rows at instants after ``b_c`` soft
            (DESIGN.md §3: relaxed first when the hard problem is infeasible).
    """
    k, n = model.order, model.n_joints
    if bounds.n_joints != n:
        raise InvalidInputError(f"bounds are for {bounds.n_joints} joints, the model has {n}")
    chosen = list(range(k)) if derivatives is None else sorted(set(derivatives))
    if any(not 0 <= d < k for d in chosen):
        raise InvalidInputError(f"state bounds apply to derivatives 0..{k - 1}, got {chosen}")
    taus = model.grid.prediction_times
    times = np.repeat(taus, n)  # time-major rows, (n p,)
    soft = (times > model.grid.control_horizon * (1.0 + 1e-12)) & soft_beyond_control_horizon
    blocks = []
    for d in chosen:
        lo, hi = bounds.of(d)
        M = np.hstack((model.L(d), np.zeros((n * taus.size, n))))  # (n p, n k + n)
        blocks.append(
            InequalityRows(
                model.F(d),
                M,
                np.tile(lo, taus.size),
                np.tile(hi, taus.size),
                soft.copy(),
                np.full(times.size, d),
                times,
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
