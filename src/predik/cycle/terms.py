r"""The terms of a predictive cycle's QP: each a block of rows (or the box) with one job.

A cycle's QP over the stacked input :math:`u = u_{(\bar t)}` (``n c`` variables) is

.. math::

    \min_u \tfrac12 u^T H u + (g_0 + N z)^T u \quad\text{s.t.}\quad
    \underbrace{A_{task}(\hat q)\,u = b_{task}}_{(33)},\quad
    \underbrace{l(\cdot) \le A(\hat q)\,u \le h(\cdot)}_{\text{cycle rows}},\quad
    \underbrace{l - M z \le G u \le h - M z}_{(36)\text{ and other constant rows}},\quad
    \underbrace{u_{lo} \le u \le u_{hi}}_{(36)},

with the cycle's parameters ``z = [ξ0; u_prev]`` (:class:`Cycle`). The terms:

- :class:`TaskRows`, the task constraint (33) at every control instant, linearised at the
  positions q̂ predicted by the previous cycle (the equality rows);
- :class:`ConstantRows`: rows whose matrix is built once and whose bounds are affine in z —
  :class:`StateBounds` (36) and :class:`InputRateBounds`;
- :class:`CycleRows`: inequality rows recomputed every cycle (linearised like the task);
- :class:`InputBox`: the bounds (36) on the input itself.

A new kind of constraint is a new :class:`ConstantRows` or :class:`CycleRows` subclass given to
the :class:`~predik.cycle.builder.CycleQPBuilder`; neither the builder, the workspace nor the
controllers change (docs/architecture.md, "Adding a constraint term").
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from ..limits.bounds import JointBounds
from ..limits.horizon import input_box, input_rate_rows, state_bound_rows
from ..limits.rows import InequalityRows
from ..limits.viability import VIABILITY_SEGMENTS, viability_rows
from ..model import PredictionModel
from ..tasks.task import Task
from ..validation import FloatArray


class Cycle(NamedTuple):
    """What one cycle's QP depends on.

    Attributes:
        state: The measured state ξ0, one row per joint, ``(n, k)``.
        previous: The input applied during the last sample, u_prev, ``(n,)``.
        linearization: q̂, the positions predicted at the control instants by the previous
            cycle, where (33) is linearised, ``(c, n)``.
        sigma: The task clock σ [s] (the time minus the delay lost by task scaling).
        rate: Progress rate along the task over the horizon (1 nominal; the last applied
            scaling while the task is slowed).
        time: The time t [s] of the cycle (σ plus the delay; what moving obstacles follow).
    """

    state: FloatArray
    previous: FloatArray
    linearization: FloatArray
    sigma: float
    rate: float = 1.0
    time: float = 0.0

    @property
    def parameters(self) -> FloatArray:
        """``z = [ξ0; u_prev]`` (ξ0 joint-major, (15)), ``(n k + n,)``."""
        return np.concatenate((self.state.ravel(), self.previous))

    @property
    def configurations(self) -> FloatArray:
        """``[q0; q̂_1; …; q̂_c]``, ``(c + 1, n)``: where the task is evaluated."""
        return np.vstack((self.state[:, 0], self.linearization))


class RowBlock(NamedTuple):
    """Rows ``lower <= A u <= upper`` of one cycle.

    Attributes:
        A: ``(r, n c)``.
        lower: ``(r,)``, may be ``-inf``.
        upper: ``(r,)``, may be ``+inf``.
        soft: Rows that a solver may relax when the hard problem is infeasible, ``(r,)``.
    """

    A: FloatArray
    lower: FloatArray
    upper: FloatArray
    soft: np.ndarray


class TaskLinearization(NamedTuple):
    """The task at one cycle: what (33) is made of.

    Attributes:
        error: ``x_d(σ) ⊖ f(q0)``, ``(m,)``.
        feedforward: ẋ_d at the control instants σ + s b_i, ``(c, m)``.
        jacobians: J(q̂_i), ``(c, m, n)``.
    """

    error: FloatArray
    feedforward: FloatArray
    jacobians: FloatArray


class TaskRows:
    r"""The task constraint (33) at every control instant :math:`b_i`.

    .. math::

        J(\hat q_i)\,(F_{1c} u + L_{1c}\xi_0)_i = \dot x_{ref}(\sigma + b_i),
        \qquad \dot x_{ref}(\sigma + b_i) = \dot x_d(\sigma + s b_i) + K e_0 e^{-K b_i},

    the CLIK reference: the current task error :math:`e_0` decaying at the rate K along the
    horizon (K = 0 gives the paper's pure form), with the feed-forward read at the progress
    rate s of the task clock (1 nominal).

    Args:
        task: The Cartesian task (m rows).
        clik_gain: K [1/s].
    """

    def __init__(self, task: Task, clik_gain: float) -> None:
        self.task = task
        self.clik_gain = float(clik_gain)

    def __repr__(self) -> str:
        return f"TaskRows({self.task!r}, clik_gain={self.clik_gain})"

    def count(self, model: PredictionModel) -> int:
        """Number of rows, c m."""
        return model.grid.n_control * self.task.dim

    def linearize(self, cycle: Cycle, model: PredictionModel) -> TaskLinearization:
        """Evaluate the task at σ, at σ + s b_i and at the configurations ``[q0; q̂]``."""
        ends = model.grid.control_ends
        offsets = ends if cycle.rate == 1.0 else cycle.rate * ends
        return TaskLinearization(*self.task.cycle_terms(cycle.configurations, cycle.sigma, offsets))

    def rows(
        self, cycle: Cycle, model: PredictionModel, linearization: TaskLinearization
    ) -> tuple[FloatArray, FloatArray]:
        r"""``(A_eq, b_eq)`` of (33), shapes ``(c m, n c)`` and ``(c m,)``.

        Block (i, j) of ``A_eq`` is :math:`(F_{1c})_{ij} J(\hat q_i)`; row block i of ``b_eq``
        is :math:`\dot x_{ref}(\sigma + b_i) - J(\hat q_i) (L_{1c}\xi_0)_i`.
        """
        ends, K = model.grid.control_ends, self.clik_gain
        L1c, F1c = model.at(ends, 1)  # velocity at b_i: (c, k) and (c, c)
        J = linearization.jacobians  # (c, m, n)
        c, m, n = J.shape
        A_eq = (F1c[:, None, :, None] * J[:, :, None, :]).reshape(c * m, c * n)
        free_velocity = L1c @ cycle.state.T  # (c, n): q̇ at b_i without input
        reference = linearization.feedforward + K * np.exp(-K * ends)[:, None] * linearization.error
        b_eq = reference - np.einsum("imn,in->im", J, free_velocity)
        return A_eq, b_eq.ravel()


class ConstantRows(ABC):
    """Rows ``lower - M z <= G u <= upper - M z`` whose G, M and bounds are built once."""

    @abstractmethod
    def rows(self, model: PredictionModel, bounds: JointBounds) -> list[InequalityRows]:
        """The row blocks (stacked with the other constant terms' and de-duplicated)."""


class StateBounds(ConstantRows):
    r"""The joint bounds (36) on q … q^(k-1) at every prediction instant.

    :math:`q^{(d)}_{min} \le L_d \xi_0 + F_d u \le q^{(d)}_{max}`, without the hard rows implied
    by others (:func:`~predik.limits.horizon.implied_instants`).

    Args:
        soft_beyond_control_horizon: Mark the rows after ``b_c`` soft: the solver relaxes
            them in the same solve when the hard problem is infeasible
            (docs/design.md, "Soft rows beyond the control horizon").
        beyond_control_horizon: Bound the instants after ``b_c`` at all (False with the
            viable tail, whose :class:`ViabilityBounds` replace them).
    """

    def __init__(
        self, soft_beyond_control_horizon: bool = True, beyond_control_horizon: bool = True
    ) -> None:
        self.soft_beyond_control_horizon = bool(soft_beyond_control_horizon)
        self.beyond_control_horizon = bool(beyond_control_horizon)

    def __repr__(self) -> str:
        return (
            f"StateBounds(soft_beyond_control_horizon={self.soft_beyond_control_horizon}, "
            f"beyond_control_horizon={self.beyond_control_horizon})"
        )

    def rows(self, model: PredictionModel, bounds: JointBounds) -> list[InequalityRows]:
        """One block per derivative d < k."""
        return state_bound_rows(
            model,
            bounds,
            soft_beyond_control_horizon=self.soft_beyond_control_horizon,
            beyond_control_horizon=self.beyond_control_horizon,
        )


class ViabilityBounds(ConstantRows):
    """Each joint able to brake to rest within its bounds from the end of the control horizon.

    The rows of :func:`~predik.limits.viability.viability_rows`, which replace the state bounds
    after ``b_c`` with the grid's ``tail = "viable"`` (docs/design.md, "The viable tail").

    Args:
        segments: N of the piecewise-linear braking distance (2 N rows per joint).
    """

    def __init__(self, segments: int = VIABILITY_SEGMENTS) -> None:
        self.segments = segments

    def __repr__(self) -> str:
        return f"ViabilityBounds(segments={self.segments})"

    def rows(self, model: PredictionModel, bounds: JointBounds) -> list[InequalityRows]:
        """One block per segment and side."""
        return viability_rows(model, bounds, self.segments)


class InputRateBounds(ConstantRows):
    """Bounds on q^(k+1) through differences of consecutive input steps (not in the paper).

    For k = 1 this keeps the finite-difference acceleration within its bounds
    (:func:`~predik.limits.horizon.input_rate_rows`).
    """

    def __repr__(self) -> str:
        return "InputRateBounds()"

    def rows(self, model: PredictionModel, bounds: JointBounds) -> list[InequalityRows]:
        """One block (none for k = 3: there is no bound on q^(4))."""
        return input_rate_rows(model, bounds)


class CycleRows(ABC):
    """Inequality rows recomputed every cycle, e.g. constraints linearised at q̂ like (33).

    Subclasses give :meth:`count`, :meth:`soft` and :meth:`rows`; the number of rows and which
    are soft stay constant over a run (the solver's workspace keeps its structure), only the
    values change. :meth:`write` is the workspace's entry point, which by default copies
    :meth:`rows` into the workspace's buffers (override it to write in place).
    """

    @abstractmethod
    def count(self, model: PredictionModel) -> int:
        """Number of rows."""

    def soft(self, model: PredictionModel) -> np.ndarray:
        """Which rows are soft, ``(count,)``; default none."""
        return np.zeros(self.count(model), bool)

    @abstractmethod
    def rows(self, cycle: Cycle, model: PredictionModel) -> RowBlock:
        """This cycle's rows, newly allocated (``soft`` as :meth:`soft`)."""

    def write(self, cycle: Cycle, model: PredictionModel, out: RowBlock) -> None:
        """Write this cycle's ``A``, ``lower`` and ``upper`` into ``out`` (workspace views)."""
        block = self.rows(cycle, model)
        out.A[:] = block.A
        out.lower[:] = block.lower
        out.upper[:] = block.upper


class InputBox:
    r"""The bounds (36) on the input :math:`u_{(\bar t)} = q^{(k)}` at every control step."""

    def __repr__(self) -> str:
        return "InputBox()"

    def bounds(self, model: PredictionModel, bounds: JointBounds) -> tuple[FloatArray, FloatArray]:
        """``(lb, ub)``, each ``(n c,)``."""
        return input_box(model, bounds)
