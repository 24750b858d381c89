r"""The cycle's QP written in place: the one place of predik where buffers alias each other.

:class:`CycleWorkspace` runs the cycles of a :class:`~predik.cycle.builder.CycleQPBuilder` with
the same QPs as the builder (tested to 1e-9 over whole closed-loop runs) at a fraction of the
cost. It owns every preallocated buffer and view of the cycle, the task's reference-sample
tables and the solver's warm workspace. What it does differently from the builder:

- **One affine product.** The gradient ``g = g0 + N z`` and the bounds of the constant rows
  ``lower - M z``, ``upper - M z`` are views of one buffer ``[g; lower; upper]``, affine in
  ``z = [ξ0; u_prev]``: one product and one sum per cycle.
- **Only the changing rows are written.** H, the constant rows and the box are written once;
  per cycle, the task rows (33) (and the cycle rows) and the right-hand sides. For k = 1,
  ``F_1c = I`` and ``A_eq`` is block diagonal: only its diagonal blocks are written, through a
  strided view of them.
- **Reference tables.** When σ and every control instant are whole samples (nominal cycles on
  the grids of :mod:`predik.timegrid`), x_d(σ) and ẋ_d(σ + b_i) are read from tables of the
  samples k T (:class:`~predik.tasks.reference.SampledReference`) instead of evaluating the path
  and the timing law.
- **The warm solver.** The solver's workspace is told which rows changed
  (``changed_rows``), so it skips comparing H, the constant rows and the box.
- **In-place predictions.** ``[ξ0ᵀ; u]`` is one buffer, so q̂ at b_i or at T + b_i is one product.
"""

from __future__ import annotations

import math

import numpy as np

from ..qp.problem import QuadraticProgram
from ..qp.solvers import QPSolution, QPSolver
from ..tasks.reference import SampledReference
from ..tasks.task import Evaluation, Task, check_clock
from ..validation import FloatArray
from .builder import CycleQP, CycleQPBuilder
from .terms import Cycle, RowBlock


class ReferenceTables:
    """The task's references sampled at the multiples k T of the sample time.

    The tables are made on first use and again whenever the task's
    :meth:`~predik.tasks.task.Task.reference_evaluations` change (a reference replaced).

    Args:
        task: The task.
        sample_time: T [s].
    """

    def __init__(self, task: Task, sample_time: float) -> None:
        self.task, self.sample_time = task, sample_time
        self._evaluations: tuple[Evaluation, ...] = ()
        self._tables: tuple[SampledReference, ...] = ()

    @property
    def tables(self) -> tuple[SampledReference, ...]:
        """The current tables (empty before the first lookup)."""
        return self._tables

    def at(self, index: int, steps: np.ndarray) -> tuple[tuple[FloatArray, FloatArray], ...] | None:
        """Each reference's value at ``index T`` and its rates at ``(index + steps) T``.

        None if the task has no reference evaluations (it is then evaluated directly).
        """
        evaluations = self.task.reference_evaluations()
        if not evaluations:
            return None
        if evaluations != self._evaluations:
            self._evaluations = evaluations
            self._tables = tuple(SampledReference(e, self.sample_time) for e in evaluations)
        return tuple([table.at(index, steps) for table in self._tables])


class CycleWorkspace:
    """The cycles of ``builder``, written in place (module docstring).

    Implements :class:`~predik.cycle.builder.CycleRunner`.

    Args:
        builder: The cycle's terms.
        solver: The backend, used through one warm :class:`~predik.qp.solvers.SolverWorkspace`.

    Attributes:
        problem: The cycle's QP; its arrays are rewritten every cycle (``problem.copy()`` keeps
            one).
        linearization: q̂ of the next cycle, ``(c, n)`` (a view: read, don't keep).
        previous: u_prev, ``(n,)`` (a view).
        state: ξ0 of the last :meth:`write`, ``(n, k)`` (a view).
        plan: The last accepted u, ``(c, n)`` (a view).
        tables: The task's reference-sample tables.
    """

    def __init__(self, builder: CycleQPBuilder, solver: QPSolver) -> None:
        self.builder = builder
        model, cost, rows = builder.model, builder.cost, builder.constant
        grid, task = model.grid, builder.task.task
        k, n, c, m = model.order, model.n_joints, grid.n_control, task.dim
        self._k, self._nv = k, model.n_input
        self.sample_time = T = grid.sample_time
        ends = grid.control_ends
        # Control-instant matrices of (33) (one joint): velocity at b_i; position at b_i and at
        # T + b_i (the next cycle's linearisation point) from [ξ0ᵀ; u] (k + c, n), one product.
        self._L1c, F1c = model.at(ends, 1)  # (c, k), (c, c); k = 1: 0 and I
        self._free_velocity = bool(self._L1c.any())  # False for k = 1
        self._F1c_blocks = F1c[:, None, :, None]  # broadcasts against J_i (c, m, 1, n)
        self._to_control = np.hstack(model.at(ends, 0))  # [L_0c F_0c], (c, k + c)
        self._to_next = np.hstack(model.at(ends + T, 0))  # [L_0s F_0s]
        self._ends = ends
        in_samples = ends / T
        steps = np.rint(in_samples)
        on_grid = bool(np.all(np.abs(in_samples - steps) <= 1e-9))
        self._steps = steps.astype(np.intp) if on_grid else None
        self.tables = ReferenceTables(task, T)
        K = builder.task.clik_gain
        self._clik = K * np.exp(-K * ends)[:, None]  # K e^{-K b_i}, (c, 1)
        # The QP: task rows (c m), cycle rows, then the constant rows.
        n_eq, n_changing = c * m, builder.n_changing
        self._n_changing = n_changing
        A = np.zeros((n_changing + rows.n_rows, self._nv))
        A[n_changing:] = rows.G
        soft = np.concatenate(
            (
                np.zeros(n_eq, bool),
                *(term.soft(model) for term in builder.cycle_rows),
                rows.soft,
            )
        )
        # [g; lower; upper] = affine z + affine0; the changing rows' part, zero here, is
        # written afterwards. M z is computed for both sides: a few hundred flops more, two
        # NumPy calls fewer.
        nv, n_rows = self._nv, A.shape[0]
        zeros = np.zeros((n_changing, model.n_state + n))
        self._affine = np.vstack((cost.N, zeros, -rows.M, zeros, -rows.M))
        self._affine0 = np.concatenate(
            (cost.g0, np.zeros(n_changing), rows.lower, np.zeros(n_changing), rows.upper)
        )
        self._affine_out = np.zeros(nv + 2 * n_rows)
        self.problem = QuadraticProgram(
            cost.H.copy(),
            self._affine_out[:nv],
            A,
            self._affine_out[nv : nv + n_rows],
            self._affine_out[nv + n_rows :],
            builder.lb.copy(),
            builder.ub.copy(),
            n_eq,
            soft,
        )
        # Cycle-varying state: z = [ξ0; u_prev], [q0; q̂] and [ξ0ᵀ; u], with views.
        self._z = np.zeros(model.n_state + n)
        self.state = self._z[: n * k].reshape(n, k)
        self.previous = self._z[n * k :]
        self._configurations = np.zeros((c + 1, n))
        self.linearization = self._configurations[1:]
        self._stacked = np.zeros((k + c, n))
        self.plan = self._stacked[k:]
        self._plan_flat = self.plan.reshape(-1)
        # Views of the task rows of the QP.
        problem = self.problem
        self._A_eq = problem.A[:n_eq].reshape(c, m, c, n)
        if np.array_equal(F1c, np.eye(c)):  # k = 1: write only the diagonal blocks J_i
            s0, s1, s2, s3 = self._A_eq.strides
            self._A_eq_blocks: FloatArray | None = np.lib.stride_tricks.as_strided(
                self._A_eq, (c, m, n), (s0 + s2, s1, s3)
            )
        else:
            self._A_eq_blocks = None
        self._b_eq = problem.upper[:n_eq].reshape(c, m)
        self._b_eq_lower = problem.lower[:n_eq]
        self._b_eq_flat = problem.upper[:n_eq]
        start = n_eq
        self._cycle_blocks: list[RowBlock] = []
        for term in builder.cycle_rows:
            stop = start + term.count(model)
            self._cycle_blocks.append(
                RowBlock(
                    problem.A[start:stop],
                    problem.lower[start:stop],
                    problem.upper[start:stop],
                    problem.soft[start:stop],
                )
            )
            start = stop
        self._solver = solver.workspace()

    def reset(self, q0: FloatArray) -> None:
        """Linearise the first cycle at q0; u_prev = 0; no warm start."""
        self.linearization[:] = q0
        self._z[:] = 0.0
        self._stacked[:] = 0.0
        self._solver.reset()

    def write(self, state: FloatArray, sigma: float, rate: float) -> CycleQP | None:
        """Write the cycle's QP into :attr:`problem`; None if the task rows are not finite."""
        self.state[:] = state
        self._stacked[: self._k] = state.T
        self._configurations[0] = state[:, 0]
        np.matmul(self._affine, self._z, out=self._affine_out)  # [g; lower; upper] - constants
        self._affine_out += self._affine0
        feedforward = self._write_task_rows(sigma, rate)
        if feedforward is None:
            return None
        if self._cycle_blocks:
            cycle = Cycle(self.state, self.previous, self.linearization, sigma, rate)
            model = self.builder.model
            for term, out in zip(self.builder.cycle_rows, self._cycle_blocks, strict=True):
                term.write(cycle, model, out)
        return CycleQP(self.problem, feedforward)

    def _write_task_rows(self, sigma: float, rate: float) -> FloatArray | None:
        """Write A_eq = J*(q̂) F_1c and b_eq = ẋ_ref - J*(q̂) L_1c ξ0 of (33).

        Returns ẋ_d at the control instants, or None if the rows are not finite.
        """
        check_clock(sigma)  # NaN or inf: InvalidInputError, as the task would raise
        # One reference evaluation at [σ, σ + s b_i] and one kinematic pass at [q0; q̂]: the
        # error (m,), ẋ_d (c, m) and J_i (c, m, n). Nominal cycles (σ = j T, s = 1, b_i whole
        # samples) read the reference from the tables.
        T = self.sample_time
        index = round(sigma / T) if 0.0 <= sigma < 2.0**52 * T else -1
        task = self.tables.task
        samples = (
            self.tables.at(index, self._steps)
            if self._steps is not None
            and rate == 1.0
            and index >= 0
            # a whole sample up to the rounding of t = j T (a product, as simulate() forms it;
            # a t summed as t += T drifts off the grid and is evaluated, same values)
            and abs(sigma - index * T) <= 1e-9 * T + 1e-15 * sigma
            else None
        )
        if samples is not None:
            error, feedforward, J = task.cycle_terms_from_samples(self._configurations, samples)
        else:
            offsets = self._ends if rate == 1.0 else rate * self._ends
            error, feedforward, J = task.cycle_terms(self._configurations, sigma, offsets)
        if self._A_eq_blocks is not None:
            self._A_eq_blocks[:] = J
        else:
            np.multiply(J[:, :, None, :], self._F1c_blocks, out=self._A_eq)
        b_eq = self._b_eq
        np.multiply(self._clik, error, out=b_eq)  # K e0 e^{-K b_i}
        b_eq += feedforward
        if self._free_velocity:  # k = 1: L_1c = 0, no free response of the velocity
            free_velocity = self._L1c @ self._stacked[: self._k]  # (c, n)
            b_eq -= np.matmul(J, free_velocity[:, :, None])[..., 0]  # J_i (L_1c ξ0)_i
        self._b_eq_lower[:] = self._b_eq_flat
        # A_eq is J_i times finite constants and b_eq holds the error and ẋ_d, so a sum of J
        # and one of b_eq tell if anything is NaN or inf (sums of finite kinematics cannot
        # overflow). For k >= 2 b_eq also holds J_i (L_1c ξ0)_i, NaN for a NaN or inf J_i even
        # at rest (0 · NaN, 0 · inf): its sum alone tells.
        if self._free_velocity:
            finite = math.isfinite(np.add.reduce(self._b_eq_flat))
        else:
            finite = math.isfinite(np.add.reduce(J, None) + np.add.reduce(self._b_eq_flat))
        return feedforward if finite else None

    def solve(self) -> QPSolution:
        """Solve :attr:`problem`, warm; only the changing rows are passed as changed."""
        return self._solver.solve(self.problem, changed_rows=self._n_changing)

    def accept(self, x: FloatArray) -> FloatArray:
        """Copy u = ``x[:n c]`` into :attr:`plan` and return it."""
        self._plan_flat[:] = x[: self._nv]
        return self.plan

    def relinearize(self) -> None:
        """q̂ ← the positions the plan predicts at b_i."""
        np.matmul(self._to_control, self._stacked, out=self.linearization)

    def advance(self, command: FloatArray) -> None:
        """q̂ ← the positions the plan predicts at T + b_i; u_prev ← ``command``."""
        np.matmul(self._to_next, self._stacked, out=self.linearization)
        self.previous[:] = command

    def brake(self, command: FloatArray) -> None:
        """After a fault: u_prev ← the braking ``command``; the warm start dropped."""
        self.previous[:] = command
        self._solver.reset()
