r"""The settings every controller kind shares, with one meaning per name.

A comparison changes only the resolution method: the predictive controller, the local QPs, the
pseudo-inverse and pink all read their sample time, CLIK gain, joint-range objective, solver and
tolerances from one :class:`Tuning` (a scenario's ``tuning``). The objective is the paper's
(38) with (41),

.. math::  \int \|W (q - \bar q)\|^2 dt + \lambda \int \|u\|^2 dt,

which each controller takes over its own horizon: the predictive one over the prediction
instants, the local QPs at the single instant t + T.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from numpy.typing import ArrayLike

from ..costs.base import Cost
from ..costs.terms import InputEffort, JointRangeAvailability, weight_matrix
from ..exceptions import InvalidInputError
from ..limits.bounds import check_position_magnitude
from ..validation import FloatArray, as_float_array, as_positive_float, check_time


@dataclass(frozen=True)
class Tuning:
    """Settings shared by every controller kind.

    Attributes:
        sample_time: T [s].
        clik_gain: K [1/s] of the task-space feedback; 0 disables it.
        input_weight: λ of (38): the weight of the input effort.
        range_weight: W of (41): ``None`` (identity), a scalar, a diagonal ``(n,)`` or an
            ``(n, n)`` matrix.
        range_reference: q̄ of (41), ``(n,)`` [rad]; ``None``: the middle of the position
            bounds.
        solver: QP backend name.
        solver_settings: Options passed to the backend.
        task_penalty: ρ of the task residual when a QP must give the task up (the fallback
            ladder's :func:`~predik.cycle.ladder.penalise_task`); larger values make the
            Hessian ill-conditioned (docs/design.md, "Fallbacks").
        start_tolerance: Largest accepted task error at the initial state.
    """

    sample_time: float = 1e-3
    clik_gain: float = 100.0
    input_weight: float = 5e-3
    range_weight: ArrayLike | None = None
    range_reference: ArrayLike | None = None
    solver: str = "daqp"
    solver_settings: dict[str, Any] = field(default_factory=dict)
    task_penalty: float = 1e4
    start_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        as_positive_float("sample_time", self.sample_time)
        check_time("sample_time", self.sample_time)  # 705 T of Table 1 overflows near 1e308
        as_positive_float("clik_gain", self.clik_gain, allow_zero=True)
        as_positive_float("input_weight", self.input_weight, allow_zero=True)
        as_positive_float("task_penalty", self.task_penalty)
        as_positive_float("start_tolerance", self.start_tolerance)
        if not isinstance(self.solver, str):
            raise InvalidInputError(f"solver must be a name, got {self.solver!r}")
        if self.range_weight is not None:
            as_float_array("range_weight", self.range_weight)
        if self.range_reference is not None:
            reference = as_float_array("range_reference", self.range_reference, (None,))
            # q̄ enters the QP's linear term: 1e20 rad would make every cycle fail.
            check_position_magnitude("range_reference", reference)

    def cost(self) -> Cost:
        """(38) with (41): ``JointRangeAvailability(W, q̄) + InputEffort(λ)``."""
        return JointRangeAvailability(
            W=self.range_weight, reference=self.range_reference
        ) + InputEffort(self.input_weight)

    def weight_matrix(self, n: int) -> FloatArray:
        """W as an ``(n, n)`` matrix."""
        return weight_matrix(self.range_weight, n, "range_weight")

    def reference(self, mid_range: FloatArray) -> FloatArray:
        """q̄: ``range_reference``, or ``mid_range`` when it is None."""
        if self.range_reference is None:
            return mid_range
        return as_float_array("range_reference", self.range_reference, mid_range.shape)
