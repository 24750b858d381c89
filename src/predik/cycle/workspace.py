r"""The cycle's QP written in place: the one place of predik where buffers alias each other.

:class:`CycleWorkspace` runs the cycles of a :class:`~predik.cycle.builder.CycleQPBuilder` with
the same QPs as the builder (tested to 1e-9 over whole closed-loop runs) at a fraction of the
cost, and :class:`LadderWorkspace` its fallbacks with the levels and solutions of the plain
:class:`~predik.cycle.ladder.FallbackLadder` (tests/test_ladder_speed.py) and fewer, cheaper
solves (its docstring). The cycle workspace owns every preallocated buffer and view of the
cycle, the task's reference-sample tables and the solver's warm workspace. What it does
differently from the builder:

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
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..exceptions import InvalidInputError
from ..qp.problem import QuadraticProgram
from ..qp.solvers import QPSolution, QPSolver, SolverWorkspace
from ..tasks.reference import SampledReference
from ..tasks.task import Evaluation, Task, check_clock
from ..validation import FloatArray
from .builder import CycleQP, CycleQPBuilder
from .ladder import CycleSolution, Level, ScalingWeights, scale_task, soften_state_rows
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

    def write(
        self, state: FloatArray, sigma: float, rate: float, time: float = 0.0
    ) -> CycleQP | None:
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
            cycle = Cycle(self.state, self.previous, self.linearization, sigma, rate, time)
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

    def linearize_at(self, q: FloatArray) -> None:
        """q̂ ← ``q`` at every control instant."""
        self.linearization[:] = q

    def advance(self, command: FloatArray) -> None:
        """q̂ ← the positions the plan predicts at T + b_i; u_prev ← ``command``."""
        np.matmul(self._to_next, self._stacked, out=self.linearization)
        self.previous[:] = command

    def brake(self, command: FloatArray) -> None:
        """After a fault: u_prev ← the braking ``command``; the warm start dropped."""
        self.previous[:] = command
        self._solver.reset()


class _RungQP:
    """One rung's QP written in place, its warm solver and how it is updated.

    Attributes:
        level: The level reported when it is solved.
        problem: The rung's QP (its own buffers, or views of the cycle's QP).
        changing: Its leading rows that change from cycle to cycle.
        changed_rows: What changes between two solves (``changed_rows`` of
            :meth:`~predik.qp.solvers.SolverWorkspace.solve`): ``changing``, or None where H
            changes too.
    """

    def __init__(
        self, level: Level, problem: QuadraticProgram, changing: int, constant_H: bool = True
    ) -> None:
        self.level, self.problem, self.changing = level, problem, changing
        self.changed_rows = changing if constant_H else None

    def write(self, feedforward: FloatArray) -> None:
        """Bring :attr:`problem` up to date with the cycle's QP (views need nothing)."""


class _ScaledQP(_RungQP):
    """:func:`~predik.cycle.ladder.scale_task` of the cycle's QP, in ``[u; s]``.

    H, the box, the soft mask, the constant rows and the columns of s outside the task rows
    are written once; per cycle the changing rows' u part, the task rows' s part (−ẋ_d on
    the block diagonal), g and the rows' bounds.
    """

    def __init__(
        self,
        level: Level,
        nominal: QuadraticProgram,
        n_changing: int,
        shape: tuple[int, int],
        durations: FloatArray,
        weights: ScalingWeights,
        soften: bool,
    ) -> None:
        c, m = shape
        # The definition on zeros fixes every constant part (H, the s box, the soft mask).
        problem = scale_task(nominal, np.zeros((c, m)), durations, weights, soften)
        super().__init__(level, problem, n_changing)
        self._nominal, self._n_changing = nominal, n_changing
        nv, self._n_eq = nominal.n_variables, nominal.n_eq
        self._g_u = problem.g[:nv]
        self._A_u = problem.A[:n_changing, :nv]
        # The s entry of task row (i, a) is column nv + i: one flat index per row.
        rows = np.arange(c * m)
        self._s_entries = rows * problem.A.shape[1] + nv + rows // m
        self._A_flat = problem.A.reshape(-1)

    def write(self, feedforward: FloatArray) -> None:
        """The changing rows, their s entries, g and the rows' bounds from the cycle's QP."""
        nominal, problem, n_eq = self._nominal, self.problem, self._n_eq
        self._g_u[:] = nominal.g
        self._A_u[:] = nominal.A[: self._n_changing]
        flat = feedforward.reshape(-1)
        self._A_flat[self._s_entries] = -flat
        np.subtract(nominal.lower[:n_eq], flat, out=problem.lower[:n_eq])
        np.subtract(nominal.upper[:n_eq], flat, out=problem.upper[:n_eq])
        problem.lower[n_eq:] = nominal.lower[n_eq:]
        problem.upper[n_eq:] = nominal.upper[n_eq:]


class _PenalisedQP(_RungQP):
    """:func:`~predik.cycle.ladder.penalise_task` of the cycle's QP.

    The rows, their bounds and the box are views of the cycle's QP (its inequality rows); H
    and g are written per cycle for ρ > 0 (ρ = 0: views too, and only the cycle rows change).
    """

    def __init__(
        self, level: Level, nominal: QuadraticProgram, n_changing: int, rho: float, soften: bool
    ) -> None:
        n_eq = nominal.n_eq
        soft = np.ones(nominal.n_inequalities, bool) if soften else nominal.soft[n_eq:].copy()
        self._nominal, self._rho, self._n_eq = nominal, rho, n_eq
        penalised = rho > 0.0
        problem = QuadraticProgram(
            nominal.H.copy() if penalised else nominal.H,
            nominal.g.copy() if penalised else nominal.g,
            nominal.A[n_eq:],
            nominal.lower[n_eq:],
            nominal.upper[n_eq:],
            nominal.lb,
            nominal.ub,
            0,
            soft,
        )
        super().__init__(level, problem, n_changing - n_eq, constant_H=not penalised)

    def write(self, feedforward: FloatArray) -> None:
        """``H + 2ρ A_eqᵀ A_eq`` and ``g − 2ρ A_eqᵀ b_eq`` (ρ > 0)."""
        if not self._rho:
            return
        nominal, problem, n_eq = self._nominal, self.problem, self._n_eq
        A_eq, weight = nominal.A[:n_eq], 2.0 * self._rho
        np.matmul(A_eq.T, A_eq, out=problem.H)  # AᵀA of one buffer: symmetric to the bit
        problem.H *= weight
        problem.H += nominal.H
        np.matmul(nominal.upper[:n_eq], A_eq, out=problem.g)
        problem.g *= -weight
        problem.g += nominal.g


class _HardRows(_RungQP):
    """A rung's hard rows and box: the same verdict, feasible or not, on fewer rows.

    DAQP relaxes a soft row only where nothing meets it, so soft rows never make a QP
    infeasible, and the objective does not decide it either; only the solution needs them.
    The rungs a cycle expects to be infeasible are asked this way (for Table 1's grid: the
    nominal QP's 140 hard rows of 410, the soft-state QP's 60 task rows of 410).

    Args:
        rung: Whose QP (H, g, rows) is read; its write() updates it.
        soft: The rows to drop; default the rung's soft rows (another rung's, with the same
            rows and a constant H: the penalised task is asked with the nominal H).
    """

    def __init__(self, rung: _RungQP, soft: np.ndarray | None = None) -> None:
        full = rung.problem
        keep = np.flatnonzero(~(full.soft if soft is None else soft))  # the equalities: hard
        problem = QuadraticProgram(
            full.H,  # the rung's buffers
            full.g,
            full.A[keep],
            full.lower[keep],
            full.upper[keep],
            full.lb,
            full.ub,
            full.n_eq,
            np.zeros(keep.size, bool),
        )
        changing = int(np.count_nonzero(keep < rung.changing))  # the changing rows come first
        super().__init__(rung.level, problem, changing, rung.changed_rows is not None)
        self._rung, self._keep, self._changing = rung, keep, changing

    def write(self, feedforward: FloatArray) -> None:
        """The rung's QP, then its changing hard rows and every kept row's bounds."""
        self._rung.write(feedforward)
        full, problem, keep = self._rung.problem, self.problem, self._keep
        changing = keep[: self._changing]
        np.take(full.A, changing, axis=0, out=problem.A[: self._changing])
        np.take(full.lower, keep, out=problem.lower)
        np.take(full.upper, keep, out=problem.upper)


class LadderWorkspace:
    r"""The fallback ladder of a :class:`CycleWorkspace`, fast.

    :class:`~predik.cycle.ladder.FallbackLadder` is its definition: the same levels and
    solutions, tested over closed-loop runs (tests/test_ladder_speed.py).

    What it does differently:

    - **Rungs written in place.** Each rung's QP has its own buffers (views of the cycle's QP
      where they are equal: the bound rows, their bounds and the box of the penalised rungs),
      written only when the rung is tried; its solver is told what changed (``changed_rows``),
      as the nominal one is, so H, the constant rows and the box are neither compared nor
      transformed again.
    - **Fewer solves.** The nominal QP (N), the scaled QP (S) and the scaled QP with every
      state bound soft (SS) are nested: each one's feasible set (in u) lies inside the next
      one's (S with s = 1 is N; SS relaxes S's rows). So if one of them is infeasible, those
      before it are too, and if one is feasible, those after it are. A cycle starts at the
      rung its previous cycle was solved at (a stretch of fallback cycles stays at one level)
      and searches the chain from there: down while a rung is feasible, up while one is not;
      a rung below the last level found feasible ends the stretch, and the nominal QP is
      tried next.
      The level is the first feasible rung of the ladder, as with the definition: a scaled
      stretch solves S and N (N infeasible), a soft-state stretch SS and S (S infeasible:
      N too), a task-relaxed one SS (infeasible: N and S too) then the penalised rungs, instead
      of every rung before. Without task scaling the chain is N and the nominal QP with every
      state bound soft.
    - **Verdicts on hard rows.** A rung below the last cycle's level is expected to be
      infeasible; where it has soft rows, its hard rows and box alone are asked first (soft
      rows never make a QP infeasible), and the rung itself is solved only if they are
      feasible: the nominal QP's 140 hard rows of 410 (Table 1's grid), the soft-state QP's
      task rows and box, the penalised task's rows with the nominal H (its own changes, and
      is factorised again, every cycle).
    - **Cheap failures.** An infeasible QP no longer sets DAQP up again at the next call
      (:class:`~predik.qp.solvers.DaqpWorkspace`).

    Raises:
        InvalidInputError: Task scaling without ``durations``.

    Attributes:
        rungs: Each rung's QP in place, in the ladder's order (``level``, ``problem``,
            ``write(feedforward)``), for inspection.

    Args:
        cycle: The workspace whose QP (:attr:`CycleWorkspace.problem`) the rungs relax.
        solver: The backend; one warm workspace per rung.
        task_penalty: ρ of :func:`~predik.cycle.ladder.penalise_task`.
        task_scaling: Scale the task before softening the bounds (needs ``durations``).
        durations: Δt̄ of the control steps, ``(c,)`` [s].
        scaling_weights: Penalties on slowing down; default :class:`ScalingWeights()`.
    """

    def __init__(
        self,
        cycle: CycleWorkspace,
        solver: QPSolver,
        task_penalty: float,
        task_scaling: bool = False,
        durations: FloatArray | None = None,
        scaling_weights: ScalingWeights | None = None,
    ) -> None:
        self._cycle = cycle
        nominal, n_changing = cycle.problem, cycle.builder.n_changing
        c = cycle.builder.model.grid.n_control
        m = cycle.builder.task.task.dim
        rungs: list[_RungQP] = []
        if task_scaling:
            if durations is None:
                raise InvalidInputError("task scaling needs the durations of the control steps")
            weights = ScalingWeights() if scaling_weights is None else scaling_weights
            for level, soften, rung_weights in (
                (Level.SCALED, False, weights),
                (Level.SOFT_STATE, True, weights.in_soft_state()),
            ):
                rungs.append(
                    _ScaledQP(level, nominal, n_changing, (c, m), durations, rung_weights, soften)
                )
        else:
            # soften_state_rows: the cycle's own arrays with every inequality row soft.
            soft = replace(nominal, soft=soften_state_rows(nominal).soft)
            rungs.append(_RungQP(Level.SOFT_STATE, soft, n_changing))
        self._chain = len(rungs)  # rungs[:chain] are nested over the nominal QP
        rungs.append(_PenalisedQP(Level.TASK_RELAXED, nominal, n_changing, task_penalty, False))
        rungs.append(_PenalisedQP(Level.TASK_RELAXED, nominal, n_changing, 0.0, True))
        self.rungs = tuple(rungs)
        self._solvers = [solver.workspace() for _ in rungs]
        self._last = 0  # the position (0 nominal, i + 1 rung i) the last cycle was solved at
        # Per position, the QP of its hard rows where that is cheaper (fewer rows, or a
        # constant H: the penalised task's rows are asked with the last rung's H), with a
        # warm solver of its own; never the last rung's (it is never expected infeasible) nor
        # the scaled QP's: alone, its hard rows took 50 DAQP iterations to an infeasible
        # verdict where the whole QP took 5 (Panda, Table 1's grid, measured).
        asked = [_RungQP(Level.NOMINAL, nominal, n_changing), *rungs[:-1]]
        hard = [_HardRows(rung) for rung in asked[:-1]]
        hard.append(_HardRows(rungs[-1], soft=rungs[-2].problem.soft))
        self._verdicts: list[tuple[_HardRows, SolverWorkspace] | None] = [
            (rows, solver.workspace())
            if rung.level != Level.SCALED
            and (
                rows.problem.A.shape[0] < rung.problem.A.shape[0]
                or (rows.changed_rows is not None and rung.changed_rows is None)
            )
            else None
            for rows, rung in zip(hard, asked, strict=True)
        ]

    def reset(self) -> None:
        """Forget every rung's warm start and the last level."""
        for workspace in self._solvers:
            workspace.reset()
        for verdict in self._verdicts:
            if verdict is not None:
                verdict[1].reset()
        self._last = 0

    def solve_cycle(
        self,
        problem: QuadraticProgram,
        nominal: Callable[[], QPSolution],
        feedforward: FloatArray | None,
    ) -> CycleSolution:
        """The level and solution of :meth:`FallbackLadder.solve_cycle` for the cycle's QP.

        Args:
            problem: The cycle's QP: :attr:`CycleWorkspace.problem`, whose buffers the rungs
                read (the rungs hold views of them: the argument is checked, not read).
            nominal: Solves it (:meth:`CycleWorkspace.solve`); called only when needed.
            feedforward: ẋ_d at the control instants, ``(c, m)``.

        Iterations and solve times of the returned solution add up every solve of the cycle.

        Raises:
            InvalidInputError: ``problem`` is not the workspace's QP, or ``feedforward`` is
                None.
        """
        if problem is not self._cycle.problem or feedforward is None:
            raise InvalidInputError(
                "a LadderWorkspace relaxes the QP of its CycleWorkspace (its problem and its "
                "feed-forward) only; use FallbackLadder for any other QP"
            )
        if not self._last:  # after a nominal cycle, the nominal QP first, as the definition
            first = nominal()
            if first.found:
                level = Level.SOFT_TAIL if first.status == "soft" else Level.NOMINAL
                return CycleSolution(first, level, 1)
            return self._fallback(first, nominal, feedforward)
        return self._fallback(None, nominal, feedforward)

    def _fallback(
        self,
        tried: QPSolution | None,
        nominal: Callable[[], QPSolution],
        feedforward: FloatArray,
    ) -> CycleSolution:
        """The search of the class docstring; ``tried``: the nominal QP's failed solution."""
        found: dict[int, QPSolution] = {}  # solved positions
        feasible: dict[int, bool] = {}  # every position asked, and the verdict
        failed: list[QPSolution] = []  # the attempts without a solution, in order
        last, chain, solves = self._last, self._chain, 0
        iterations, solve_time = 0, 0.0

        def count(solution: QPSolution) -> None:
            nonlocal solves, iterations, solve_time
            solves += 1
            iterations += solution.iterations
            solve_time += solution.solve_time

        def solve(position: int) -> bool:
            """Solve the QP at ``position``; True if it has a solution (kept in ``found``)."""
            if position == 0:
                solution = nominal()
            else:
                rung = self.rungs[position - 1]
                rung.write(feedforward)
                solution = self._solvers[position - 1].solve(rung.problem, rung.changed_rows)
            count(solution)
            feasible[position] = solution.found
            if solution.found:
                found[position] = solution
            else:
                failed.append(solution)
            return solution.found

        def ask(position: int) -> bool:
            """Whether the QP at ``position`` has a solution.

            Below the last cycle's level (expected infeasible) asked on its hard rows where
            that is cheaper, the QP itself solved later if it is the answer; else solved.
            """
            verdict = self._verdicts[position] if position < last else None
            if verdict is None:
                return solve(position)
            hard, workspace = verdict
            hard.write(feedforward)
            answer = workspace.solve(hard.problem, hard.changed_rows)
            count(answer)
            if answer.status == "infeasible":
                failed.append(answer)
                feasible[position] = False
                return False
            if not answer.found:  # no verdict (the backend failed): the QP itself
                return solve(position)
            feasible[position] = True
            return True

        # The chain N, rungs[:chain]: feasibility is monotone along it (class docstring).
        position = min(last, chain)
        if tried is not None:  # position 0 (the nominal QP), solved already: infeasible
            count(tried)
            failed.append(tried)
            feasible[0] = False
            down = False
        else:
            down = ask(position)
        if down:  # the answer is at or below ``position``
            if 0 < position < last and solve(0):
                position = 0  # below the last cycle's level: the stretch has ended, most
                # likely back at the nominal QP, tried next; else down one by one
            while position > 0 and position - 1 not in feasible and ask(position - 1):
                position -= 1
        else:  # up while infeasible; past the chain if all of it is
            while position <= chain:
                position += 1
                if position > chain or ask(position):
                    break
        # The answer: the first feasible position from here with a solution (the chain's
        # verdicts are settled by a solve; past the chain, the penalised rungs in order).
        first: int | None = None
        while position <= len(self.rungs):
            known = feasible.get(position)
            if known is None:
                known = ask(position)
            if known and (position in found or solve(position)):
                first = position
                break
            position += 1
        if first is None:
            self._last = 0
            last_failed = failed[-1]  # every attempt failed
            last_failed.iterations, last_failed.solve_time = iterations, solve_time
            return CycleSolution(last_failed, Level.FAULT, solves)
        self._last = first
        solution = found[first]
        solution.iterations, solution.solve_time = iterations, solve_time
        if first == 0:
            level = Level.SOFT_TAIL if solution.status == "soft" else Level.NOMINAL
        else:
            level = self.rungs[first - 1].level
        return CycleSolution(solution, level, solves)
