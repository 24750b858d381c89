r"""The pure, allocating builder of a predictive cycle's QP, and the plain cycle around it.

:class:`CycleQPBuilder` builds once what does not change (the cost's H, N, g0, the constant rows,
the box) and then, for each :class:`~predik.cycle.terms.Cycle`, a new QP, equation by equation:

1. the cost (38): ``H`` and ``g = g0 + N z``;
2. the task rows (33) at the control instants (the equality rows);
3. the cycle rows (recomputed every cycle), then the constant rows (36), ``lower - M z <= G u <=
   upper - M z``;
4. the input box (36).

It allocates every array and keeps no state: it is the definition that the
:class:`~predik.cycle.workspace.CycleWorkspace` is tested against. :class:`PlainCycle` runs a
controller's cycles on it with a stateless solver; the workspace runs the same cycles in place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np

from ..costs.base import Cost
from ..exceptions import InvalidInputError
from ..limits.bounds import JointBounds
from ..limits.rows import InequalityRows, stack_rows
from ..model import PredictionModel
from ..qp.problem import QuadraticProgram
from ..qp.solvers import QPSolution, QPSolver
from ..validation import FloatArray
from .terms import ConstantRows, Cycle, CycleRows, InputBox, StateBounds, TaskRows


class CycleQP(NamedTuple):
    """A cycle's QP and what its fallbacks need.

    Attributes:
        problem: The QP in u (equality rows first: the task (33)).
        feedforward: ẋ_d at the control instants, ``(c, m)`` (task scaling scales it).
    """

    problem: QuadraticProgram
    feedforward: FloatArray


class CycleQPBuilder:
    """The terms of a predictive cycle, and the QP they make for any :class:`Cycle`.

    Args:
        model: The prediction model.
        bounds: Joint bounds.
        cost: The objective, e.g. (38) with (41).
        task: The task rows (33).
        rows: Constant rows; default the state bounds (36).
        cycle_rows: Inequality rows recomputed every cycle.
        box: The bounds on the input.

    Raises:
        InvalidInputError: If the cost's Hessian is not positive definite.

    Attributes:
        cost: The built cost (H, N, g0).
        constant: The constant rows of every term, stacked (duplicates dropped).
        lb, ub: The input box, ``(n c,)``.
        n_changing: Rows that change every cycle: the task's and the cycle rows' (they come
            first in the QP).
    """

    def __init__(
        self,
        model: PredictionModel,
        bounds: JointBounds,
        cost: Cost,
        task: TaskRows,
        rows: Sequence[ConstantRows] = (StateBounds(),),
        cycle_rows: Sequence[CycleRows] = (),
        box: InputBox | None = None,
    ) -> None:
        self.model, self.bounds, self.task = model, bounds, task
        self.rows, self.cycle_rows = tuple(rows), tuple(cycle_rows)
        self.cost = cost.build(model, bounds)
        try:
            np.linalg.cholesky(self.cost.H)
        except np.linalg.LinAlgError as error:
            raise InvalidInputError(
                f"the cost {cost!r} must make every input count (a positive definite "
                "Hessian); add an input term, e.g. + InputEffort(5e-3)"
            ) from error
        blocks: list[InequalityRows] = [b for term in self.rows for b in term.rows(model, bounds)]
        self.constant = stack_rows(blocks, model.n_input, model.n_state + model.n_joints)
        self.lb, self.ub = (box or InputBox()).bounds(model, bounds)
        self.n_changing = task.count(model) + sum(term.count(model) for term in self.cycle_rows)

    def build(self, cycle: Cycle) -> CycleQP:
        """The cycle's QP, every array newly allocated."""
        model, cost, constant = self.model, self.cost, self.constant
        z = cycle.parameters
        # (38): ½ uᵀ H u + (g0 + N z)ᵀ u.
        g = cost.g0 + cost.N @ z
        # (33) at the control instants, linearised at q̂.
        linearization = self.task.linearize(cycle, model)
        A_eq, b_eq = self.task.rows(cycle, model, linearization)
        # Rows recomputed every cycle, then the constant rows (36): lower - M z <= G u <= ...
        blocks = [term.rows(cycle, model) for term in self.cycle_rows]
        shift = constant.M @ z
        A = np.vstack((A_eq, *(b.A for b in blocks), constant.G))
        lower = np.concatenate((b_eq, *(b.lower for b in blocks), constant.lower - shift))
        upper = np.concatenate((b_eq, *(b.upper for b in blocks), constant.upper - shift))
        soft = np.concatenate((np.zeros(b_eq.size, bool), *(b.soft for b in blocks), constant.soft))
        # (36): the input box.
        problem = QuadraticProgram(
            cost.H.copy(), g, A, lower, upper, self.lb.copy(), self.ub.copy(), b_eq.size, soft
        )
        return CycleQP(problem, linearization.feedforward)

    def predicted_positions(
        self, state: FloatArray, plan: FloatArray, times: FloatArray
    ) -> FloatArray:
        """Q at ``times`` (relative to the cycle's start) from ξ0 ``(n, k)`` and u ``(c, n)``."""
        L, F = self.model.at(times, 0)
        return L @ state.T + F @ plan


class CycleRunner(Protocol):
    """How a controller runs its cycles: :class:`PlainCycle` or the workspace.

    Both keep the state that carries from one cycle to the next (q̂ and u_prev) and give the
    same QPs and solutions; the workspace does it in place.
    """

    @property
    def linearization(self) -> FloatArray:
        """q̂ of the next cycle, ``(c, n)``."""

    @property
    def previous(self) -> FloatArray:
        """u_prev, the input applied during the last sample, ``(n,)``."""

    @property
    def plan(self) -> FloatArray:
        """The last accepted u, ``(c, n)``."""

    @property
    def state(self) -> FloatArray:
        """ξ0 of the last :meth:`write`, ``(n, k)``."""

    @property
    def problem(self) -> QuadraticProgram | None:
        """The QP of the last :meth:`write`."""

    def reset(self, q0: FloatArray) -> None:
        """Start over: linearise at q0, u_prev = 0, no warm start."""

    def write(
        self, state: FloatArray, sigma: float, rate: float, time: float = 0.0
    ) -> CycleQP | None:
        """The cycle's QP from the measured state ξ0 ``(n, k)`` at time t = ``time`` [s].

        None if its task rows are not finite (the kinematics or the reference returned NaN or
        inf).
        """

    def solve(self) -> QPSolution:
        """Solve the QP of the last :meth:`write`."""

    def accept(self, x: FloatArray) -> FloatArray:
        """Take u = ``x[:n c]`` as the plan; return it as ``(c, n)``."""

    def relinearize(self) -> None:
        """q̂ ← the positions the plan predicts at the control instants b_i."""

    def linearize_at(self, q: FloatArray) -> None:
        """q̂ ← ``q`` at every control instant (as the first cycle does at q0)."""

    def advance(self, command: FloatArray) -> None:
        """q̂ ← the positions the plan predicts at T + b_i; u_prev ← ``command``."""

    def brake(self, command: FloatArray) -> None:
        """After a fault: u_prev ← the braking ``command``; the solver's warm start dropped."""


class PlainCycle:
    """Cycles on :class:`CycleQPBuilder` with a stateless solve: the reference implementation.

    Args:
        builder: The cycle's terms.
        solver: The backend (solved from scratch every cycle).
    """

    def __init__(self, builder: CycleQPBuilder, solver: QPSolver) -> None:
        self.builder, self._solver = builder, solver
        grid = builder.model.grid
        self._ends, self._next = grid.control_ends, grid.control_ends + grid.sample_time
        c, n = grid.n_control, builder.model.n_joints
        self.linearization: FloatArray = np.zeros((c, n))
        self.previous: FloatArray = np.zeros(n)
        self.plan: FloatArray = np.zeros((c, n))
        self.problem: QuadraticProgram | None = None
        self.state: FloatArray = np.zeros((n, builder.model.order))

    def reset(self, q0: FloatArray) -> None:
        """Linearise the first cycle at q0; u_prev = 0."""
        self.linearization = np.tile(q0, (self._ends.size, 1))
        self.previous = np.zeros_like(self.previous)
        self.plan = np.zeros_like(self.plan)
        self.problem = None

    def write(
        self, state: FloatArray, sigma: float, rate: float, time: float = 0.0
    ) -> CycleQP | None:
        """Build the cycle's QP (:meth:`CycleQPBuilder.build`); None if it is not finite."""
        self.state = state
        cycle = Cycle(state, self.previous, self.linearization, sigma, rate, time)
        built = self.builder.build(cycle)
        self.problem = built.problem
        n_eq = built.problem.n_eq
        finite = (
            np.isfinite(built.problem.A[:n_eq]).all()
            and np.isfinite(built.problem.upper[:n_eq]).all()
        )
        return built if finite else None

    def solve(self) -> QPSolution:
        """Solve from scratch."""
        if self.problem is None:
            raise InvalidInputError("write() a cycle before solve()")
        return self._solver.solve(self.problem)

    def accept(self, x: FloatArray) -> FloatArray:
        """The plan u, ``(c, n)``."""
        self.plan = x[: self.plan.size].reshape(self.plan.shape).copy()
        return self.plan

    def relinearize(self) -> None:
        """q̂ at b_i from the new plan."""
        self.linearization = self.builder.predicted_positions(self.state, self.plan, self._ends)

    def linearize_at(self, q: FloatArray) -> None:
        """q̂ = ``q`` at every control instant."""
        self.linearization = np.tile(q, (self._ends.size, 1))

    def advance(self, command: FloatArray) -> None:
        """q̂ at T + b_i (the next cycle's control instants), u_prev = command."""
        self.linearization = self.builder.predicted_positions(self.state, self.plan, self._next)
        self.previous = command.copy()

    def brake(self, command: FloatArray) -> None:
        """u_prev ← the braking command (every solve starts from scratch anyway)."""
        self.previous = command.copy()
