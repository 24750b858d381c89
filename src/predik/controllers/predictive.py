r"""The paper's predictive redundancy resolution (Section 3), one QP per cycle.

Per cycle, with the measured state ξ0 and the previous cycle's prediction q̂:

1. the task constraint (33) at every control instant :math:`b_i`,
   :math:`J(\hat q_i)\,(F_{1c} u + L_{1c}\xi_0)_i = \dot x_{ref}(t_0 + b_i)`, with the CLIK
   reference :math:`\dot x_{ref}(t_0+b_i) = \dot x_d(t_0+b_i) + K e_0 e^{-K b_i}`
   (the current task error :math:`e_0` decaying at the CLIK rate K along the horizon; K = 0 gives
   the paper's pure form);
2. the joint bounds (36) over all prediction instants, a box on u;
3. the cost, e.g. (38) with (41);
4. solve, apply :math:`u_1` for one sample, predict :math:`\hat q` at :math:`T + b_i` for the
   next cycle's linearisation (receding horizon).

Everything that does not depend on the cycle is built once in the constructor: the Hessian,
the bound rows and their parameter matrices, the control-instant matrices.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..costs.base import Cost
from ..costs.terms import paper_cost
from ..exceptions import InvalidInputError, PredikError
from ..limits.bounds import JointBounds
from ..limits.horizon import input_box, input_rate_rows, state_bound_rows
from ..limits.rows import stack_rows
from ..model import PredictionModel
from ..qp.problem import QuadraticProgram
from ..qp.solvers import QPSolution, QPSolver, make_solver
from ..tasks.task import Task, check_clock, check_initial_error
from ..timegrid import TimeGrid
from ..validation import FloatArray, as_order, as_positive_float
from .base import Controller, Level, StepResult, as_initial_state
from .scaling import ScalingWeights, scaled_problem


@dataclass(frozen=True)
class PredictiveConfig:
    """Tuning of :class:`PredictiveController`; the defaults are the paper's Section 4.

    Attributes:
        order: k of (5): 1 velocity, 2 acceleration, 3 jerk control.
        grid: Control and prediction instants (Table 1 by default).
        cost: Objective; default (38) with (41), W = I, q̄ = mid-range, λ = 5·10⁻³.
        clik_gain: K [1/s] of the task-space feedback; 0 disables it.
        relinearize: Extra passes per cycle that re-linearise (33) at the new prediction.
        soft_beyond_control_horizon: Let the solver relax the state bounds after b_c when the
            hard problem is infeasible, in the same solve (DESIGN.md §3).
        rate_limit: Also bound q^(k+1) through differences of the input steps (for k = 1 this
            enforces the acceleration bounds, which the paper's (36) does not).
        solver: QP backend name.
        solver_settings: Options passed to the backend.
        task_scaling: When the QP is infeasible, slow the progress along the task (one scaling
            variable per control instant, :mod:`predik.controllers.scaling`) before relaxing
            any bound inside the control horizon.
        scaling_weights: Penalties on slowing down.
        task_penalty: Weight of the task residual when the task must be relaxed (last resort).
        start_tolerance: Largest accepted task error at the initial state.
    """

    order: int = 2
    grid: TimeGrid = field(default_factory=TimeGrid.table1)
    cost: Cost = field(default_factory=paper_cost)
    clik_gain: float = 100.0
    relinearize: int = 0
    soft_beyond_control_horizon: bool = True
    rate_limit: bool = False
    solver: str = "daqp"
    solver_settings: dict[str, Any] = field(default_factory=dict)
    task_scaling: bool = True
    scaling_weights: ScalingWeights = field(default_factory=ScalingWeights)
    task_penalty: float = 1e4  # 1e6 gave cond(H) ~ 3e12: DAQP then called feasible QPs infeasible
    start_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        as_order(self.order)
        if not isinstance(self.grid, TimeGrid):
            raise InvalidInputError(f"grid must be a TimeGrid, got {type(self.grid).__name__}")
        if not isinstance(self.cost, Cost):
            raise InvalidInputError(f"cost must be a Cost, got {type(self.cost).__name__}")
        as_positive_float("clik_gain", self.clik_gain, allow_zero=True)
        as_positive_float("task_penalty", self.task_penalty)
        as_positive_float("start_tolerance", self.start_tolerance)
        if not isinstance(self.relinearize, int) or self.relinearize < 0:
            raise InvalidInputError(
                f"relinearize must be a non-negative integer, got {self.relinearize!r}"
            )


class PredictiveController(Controller):
    """Predictive redundancy resolution of the paper.

    Args:
        task: The Cartesian task (m rows).
        bounds: Joint bounds on q … q^(k) (and q^(k+1) with ``rate_limit``).
        config: Tuning; see :class:`PredictiveConfig`.

    Attributes:
        model: The prediction model (L_d, F_d).
        problem: The QP of the current cycle (its arrays are reused from cycle to cycle: call
            ``problem.copy()`` to keep one).
        plan: The last accepted solution u, shape ``(c, n)``.
    """

    name = "predictive"

    def __init__(self, task: Task, bounds: JointBounds, config: PredictiveConfig | None = None):
        self.config = config or PredictiveConfig()
        self.task = task
        self.bounds = bounds
        self.order = k = self.config.order
        grid = self.config.grid
        self.sample_time = grid.sample_time
        self.model = model = PredictionModel(k, bounds.n_joints, grid)
        n, c, m = bounds.n_joints, grid.n_control, task.dim
        self._n, self._c, self._m = n, c, m
        self._nv = model.n_input  # variables n c
        # Constant parts: cost, bound rows, input box.
        cost = self.config.cost.build(model, bounds)
        try:
            np.linalg.cholesky(cost.H)
        except np.linalg.LinAlgError as error:
            raise InvalidInputError(
                f"the cost {self.config.cost!r} must make every input count (a positive definite "
                "Hessian); add an input term, e.g. + InputEffort(5e-3)"
            ) from error
        blocks = state_bound_rows(
            model, bounds, soft_beyond_control_horizon=self.config.soft_beyond_control_horizon
        )
        if self.config.rate_limit:
            blocks += input_rate_rows(model, bounds)
        self.rows = stack_rows(blocks, model.n_input, model.n_state + n)
        lb, ub = input_box(model, bounds)
        # Control-instant matrices of (33) (one joint): velocity at b_i, position at b_i and at
        # T + b_i (the next cycle's linearisation point).
        ends = grid.control_ends
        self._L1c, self._F1c = model.at(ends, 1)  # (c, k), (c, c); k = 1: 0 and I
        self._free_velocity = bool(self._L1c.any())  # False for k = 1
        self._F1c_blocks = self._F1c[:, None, :, None]  # broadcasts against J_i (c, m, 1, n)
        # q̂ at b_i and at T + b_i from [ξ0ᵀ; u] (k + c, n): one product each.
        self._to_control = np.hstack(model.at(ends, 0))  # [L_0c F_0c], (c, k + c)
        self._to_next = np.hstack(model.at(ends + self.sample_time, 0))  # [L_0s F_0s]
        # The control instants as whole samples, when they are (then the task may read its
        # reference from a table of the samples k T in nominal cycles, see _write_task_rows).
        in_samples = ends / self.sample_time
        steps = np.rint(in_samples)
        on_grid = bool(np.all(np.abs(in_samples - steps) <= 1e-9))
        self._steps = steps.astype(np.intp) if on_grid else None
        K = self.config.clik_gain
        self._clik = K * np.exp(-K * ends)[:, None]  # K e^{-K b_i}, (c, 1)
        # Preallocated QP: equality rows (c m) first, then the bound rows.
        n_eq = c * m
        A = np.zeros((n_eq + self.rows.n_rows, model.n_input))
        A[n_eq:] = self.rows.G
        soft = np.concatenate((np.zeros(n_eq, bool), self.rows.soft))
        # g, lower and upper are views of one buffer [g; lower; upper], which is affine in z:
        # g = N z + g0 and the bound rows' bounds (36) rows.lower/upper - M z, one product and
        # one sum per cycle (the task rows' part, zero here, is written afterwards). M z is
        # computed for both sides: a few hundred flops more, two NumPy calls fewer.
        nv, n_rows = self._nv, A.shape[0]
        zeros = np.zeros((n_eq, model.n_state + n))
        self._affine = np.vstack((cost.N, zeros, -self.rows.M, zeros, -self.rows.M))
        self._affine0 = np.concatenate(
            (cost.g0, np.zeros(n_eq), self.rows.lower, np.zeros(n_eq), self.rows.upper)
        )
        self._affine_out = np.zeros(nv + 2 * n_rows)
        self.problem = QuadraticProgram(
            cost.H.copy(),
            self._affine_out[:nv],
            A,
            self._affine_out[nv : nv + n_rows],
            self._affine_out[nv + n_rows :],
            lb.copy(),
            ub.copy(),
            n_eq,
            soft,
        )
        self._all_soft = np.concatenate((np.zeros(n_eq, bool), np.ones(self.rows.n_rows, bool)))
        self._solver: QPSolver = make_solver(self.config.solver, self.config.solver_settings)
        self._fallback_solver: QPSolver = make_solver(
            self.config.solver, self.config.solver_settings
        )
        self._scaling_solver: QPSolver = make_solver(
            self.config.solver, self.config.solver_settings
        )
        self._feedforward: FloatArray = np.zeros((c, m))  # ẋ_d at b_i, for task scaling
        self._delay = 0.0  # [s] lost by task scaling: the task clock is σ = t - delay
        self._scaling = 1.0  # last applied progress rate s_1
        self._z = np.zeros(model.n_state + n)  # [ξ0; u_prev]
        self._z_state = self._z[: n * k].reshape(n, k)  # views
        self._z_command = self._z[n * k :]
        self._configurations = np.zeros((c + 1, n))  # [q0; q̂_1 … q̂_c] for the task
        self._q_lin = self._configurations[1:]  # a view: the linearisation points of (33)
        self._stacked = np.zeros((k + c, n))  # [ξ0ᵀ; plan]
        self.plan = self._stacked[k:]  # views
        self._plan_flat, self._first_input = self.plan.reshape(-1), self.plan[0]
        # Views of the preallocated QP written every cycle.
        problem = self.problem
        self._A_eq = problem.A[:n_eq].reshape(c, m, c, n)
        # k = 1: F_1c = I, A_eq is block diagonal (J_i in block (i, i), zeros elsewhere, which
        # stay): only the diagonal blocks are written, through a strided view of them.
        if np.array_equal(self._F1c, np.eye(c)):
            s0, s1, s2, s3 = self._A_eq.strides
            self._A_eq_blocks: FloatArray | None = np.lib.stride_tricks.as_strided(
                self._A_eq, (c, m, n), (s0 + s2, s1, s3)
            )
        else:
            self._A_eq_blocks = None
        self._b_eq = problem.upper[:n_eq].reshape(c, m)
        self._b_eq_lower = problem.lower[:n_eq]
        self._b_eq_flat = problem.upper[:n_eq]
        self._lb1, self._ub1 = problem.lb[:n], problem.ub[:n]
        self._started = False

    def __repr__(self) -> str:
        return (
            f"PredictiveController(order={self.order}, n_joints={self._n}, "
            f"control={self._c}, prediction={self.model.grid.n_prediction})"
        )

    def qp_size(self) -> dict[str, int]:
        """Variables n c, equalities c m and inequality rows (the input box not included)."""
        return {
            "variables": self.problem.n_variables,
            "equalities": self.problem.n_eq,
            "inequalities": self.problem.n_inequalities,
        }

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Validate ξ0 and linearise the first cycle at q0 (DESIGN.md §3)."""
        state = as_initial_state(xi0, self.bounds, self.order).reshape(self._n, self.order)
        check_initial_error(self.task, state[:, 0], self.config.start_tolerance, t0)
        self._q_lin[:] = state[:, 0]
        self._z[:] = 0.0
        self._stacked[:] = 0.0
        self._remember(state)
        self._delay = 0.0
        self._scaling = 1.0
        for solver in (self._solver, self._scaling_solver, self._fallback_solver):
            solver.reset()
        self._started = True

    @property
    def delay(self) -> float:
        """Time lost so far by task scaling [s]; the task clock is σ = t - delay."""
        return self._delay

    def build(self, xi: ArrayLike, t: float) -> QuadraticProgram:
        """Write the QP of the cycle at time t with state ξ into :attr:`problem` and return it.

        Only the task rows (33), the gradient and the right-hand sides change.
        """
        state = self._measured_state(xi)
        if state is None:
            raise InvalidInputError(f"state contains NaN or inf: {np.asarray(xi).tolist()}")
        self._load_state(state)
        if not self._write_task_rows(t):
            raise InvalidInputError("the task rows are not finite (kinematics returned NaN or inf)")
        return self.problem

    def _load_state(self, state: FloatArray) -> None:
        """Write z = [ξ0; u_prev], the gradient N z + g0 and the bound rows' bounds (36)."""
        self._z_state[:] = state
        self._stacked[: self.order] = state.T
        self._configurations[0] = state[:, 0]
        np.matmul(self._affine, self._z, out=self._affine_out)  # [g; lower; upper] - constants
        self._affine_out += self._affine0

    def _write_task_rows(self, t: float) -> bool:
        """A_eq = J*(q̂) F_1c and b_eq = ẋ_ref - J*(q̂) L_1c ξ0 of (33); False if not finite."""
        sigma = t - self._delay  # task clock
        check_clock(sigma)  # NaN or inf: InvalidInputError, as the task would raise
        # Along the horizon the task clock is predicted to run at the last applied rate.
        # One reference evaluation at [σ, σ + s b_i] and one kinematic pass at [q0; q̂]: the
        # error (m,), ẋ_d (c, m) and J_i (c, m, n). Nominal cycles (σ = j T, s = 1, b_i whole
        # samples) ask for them on the sample grid, where the task may use a table.
        T = self.sample_time
        index = round(sigma / T) if 0.0 <= sigma < 2.0**52 * T else -1
        if (
            self._steps is not None
            and self._scaling == 1.0
            and index >= 0
            # a whole sample up to the rounding of t = j T (a product, as simulate() forms it;
            # a t summed as t += T drifts off the grid and is evaluated, same values)
            and abs(sigma - index * T) <= 1e-9 * T + 1e-15 * sigma
        ):
            error, feedforward, J = self.task.cycle_terms_on_grid(
                self._configurations, T, index, self._steps
            )
        else:
            ends = self.model.grid.control_ends
            offsets = ends if self._scaling == 1.0 else self._scaling * ends
            error, feedforward, J = self.task.cycle_terms(self._configurations, sigma, offsets)
        self._feedforward = feedforward
        if self._A_eq_blocks is not None:
            self._A_eq_blocks[:] = J
        else:
            np.multiply(J[:, :, None, :], self._F1c_blocks, out=self._A_eq)
        b_eq = self._b_eq
        np.multiply(self._clik, error, out=b_eq)  # K e0 e^{-K b_i}
        b_eq += feedforward
        if self._free_velocity:  # k = 1: L_1c = 0, no free response of the velocity
            free_velocity = self._L1c @ self._stacked[: self.order]  # (c, n)
            b_eq -= np.matmul(J, free_velocity[:, :, None])[..., 0]  # J_i (L_1c ξ0)_i
        self._b_eq_lower[:] = self._b_eq_flat
        # A_eq is J_i times finite constants and b_eq holds the error and ẋ_d, so a sum of J
        # and one of b_eq tell if anything is NaN or inf (sums of finite kinematics cannot
        # overflow). For k >= 2 b_eq also holds J_i (L_1c ξ0)_i, NaN for a NaN or inf J_i even
        # at rest (0 · NaN, 0 · inf): its sum alone tells.
        if self._free_velocity:
            return math.isfinite(np.add.reduce(self._b_eq_flat))
        return math.isfinite(np.add.reduce(J, None) + np.add.reduce(self._b_eq_flat))

    def solve(self, problem: QuadraticProgram | None = None) -> CycleSolution:
        """Solve the cycle's QP with the fallbacks of DESIGN.md §3.

        Order: the nominal QP (bounds after the control horizon soft); with task scaling, the
        scaled QP (:attr:`Level.SCALED`), then the scaled QP with every state bound soft
        (:attr:`Level.SOFT_STATE`); without it, the nominal QP with every state bound soft; then
        the task as a penalty (:attr:`Level.TASK_RELAXED`); last, every state bound soft and no
        task term (also :attr:`Level.TASK_RELAXED`), which leads a state outside its bounds back.
        Each fallback QP is built only when the one before it failed.

        Returns:
            The accepted solution, its level and the number of QPs solved. For the scaled
            levels ``x`` holds ``[u; s]`` (``n c + c`` entries). If every attempt failed the
            solution has ``x = None`` and the level is :attr:`Level.FAULT`.
        """
        problem = self.problem if problem is None else problem
        # H and the bound rows of self.problem are built once: the backend need not compare them.
        self._solver.assume_constant_rows(problem.n_eq if problem is self.problem else None)
        solution = self._solver.solve(problem)
        if solution.found:
            level = Level.SOFT_TAIL if solution.status == "soft" else Level.NOMINAL
            return CycleSolution(solution, level, 1)
        iterations, solve_time, solves = solution.iterations, solution.solve_time, 1
        for build, solver, level in self._fallbacks(problem):
            solution = solver.solve(build())
            solves += 1
            iterations += solution.iterations
            solve_time += solution.solve_time
            solution.iterations, solution.solve_time = iterations, solve_time
            if solution.found:
                return CycleSolution(solution, level, solves)
        return CycleSolution(solution, Level.FAULT, solves)

    def _fallbacks(
        self, problem: QuadraticProgram
    ) -> list[tuple[Callable[[], QuadraticProgram], QPSolver, Level]]:
        """The fallback QPs of :meth:`solve`, in order, as builders (built only when reached)."""
        soft_state = self._all_soft
        attempts: list[tuple[Callable[[], QuadraticProgram], QPSolver, Level]] = []
        if self.config.task_scaling:
            durations, weights = self.model.grid.control_durations, self.config.scaling_weights
            for soft, level in ((problem.soft, Level.SCALED), (soft_state, Level.SOFT_STATE)):
                attempts.append(
                    (
                        partial(
                            scaled_problem, problem, self._feedforward, durations, soft, weights
                        ),
                        self._scaling_solver,
                        level,
                    )
                )
        else:
            attempts.append(
                (
                    partial(replace, problem, soft=soft_state),
                    self._fallback_solver,
                    Level.SOFT_STATE,
                )
            )
        attempts.append(
            (partial(self._task_penalised, problem), self._fallback_solver, Level.TASK_RELAXED)
        )
        # Last: every state bound soft, no task term (back inside the bounds). Once the state
        # is outside a bound (after a SOFT_STATE cycle) any hard state row is infeasible:
        # without this the arm brakes to rest outside the bound and every later cycle FAULTs.
        attempts.append(
            (
                partial(self._task_penalised, problem, soft_state[problem.n_eq :], 0.0),
                self._fallback_solver,
                Level.TASK_RELAXED,
            )
        )
        return attempts

    def _task_penalised(
        self, problem: QuadraticProgram, soft: np.ndarray | None = None, rho: float | None = None
    ) -> QuadraticProgram:
        """The task equality as a penalty ρ‖A_eq u - b_eq‖²; the bound rows as in ``problem``.

        The bounds inside the control horizon stay hard (unless ``soft`` marks them): a
        deformed path is better than a command that leaves the joint bounds at the next
        samples. ``rho`` defaults to ``config.task_penalty``.
        """
        rho = self.config.task_penalty if rho is None else rho
        A_eq, b_eq, n_eq = problem.A_eq, problem.b_eq, problem.n_eq
        H = problem.H + 2.0 * rho * A_eq.T @ A_eq
        g = problem.g - 2.0 * rho * A_eq.T @ b_eq
        return QuadraticProgram(
            H,
            g,
            problem.A[n_eq:],
            problem.lower[n_eq:],
            problem.upper[n_eq:],
            problem.lb,
            problem.ub,
            0,
            problem.soft[n_eq:] if soft is None else soft,
        )

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """Build, solve (with fallbacks), apply the first input and shift the prediction.

        With t on the sample grid (``t = j T``, as :func:`~predik.simulation.simulate` passes
        it) and the control instants whole samples, nominal cycles read the reference from the
        task's table of samples instead of evaluating it (same values, faster).
        """
        start, state = self._begin_cycle(xi)
        if state is None:
            return self._fault("state measurement contains NaN or inf", start)
        self._load_state(state)
        self._remember(state)  # a failure this cycle brakes from the measurement
        iterations, solve_time, solves, scaling = 0, 0.0, 0, 1.0
        for sweep in range(1 + self.config.relinearize):
            if not self._write_task_rows(t):
                return self._fault(
                    "kinematics returned NaN or inf", start, solve_time, iterations, solves
                )
            try:
                solution, level, count = self.solve()
            except (PredikError, ArithmeticError, RuntimeError, ValueError) as error:
                return self._fault(
                    f"QP solver raised {error!r}", start, solve_time, iterations, solves + 1
                )
            solve_time += solution.solve_time
            iterations += solution.iterations
            solves += count
            x = solution.x
            if x is None:
                return self._fault(
                    f"QP failed: {solution.status} {solution.raw}",
                    start,
                    solve_time,
                    iterations,
                    solves,
                )
            nv = self._nv
            self._plan_flat[:] = x[:nv]
            scaling = float(np.clip(x[nv], 0.0, 1.0)) if x.size > nv else 1.0
            if sweep < self.config.relinearize:
                # Re-linearise at the positions the new plan predicts at b_i.
                np.matmul(self._to_control, self._stacked, out=self._q_lin)
        # The solver meets the box to its tolerance (1e-6); the applied command meets it exactly.
        command = np.maximum(self._first_input, self._lb1)
        np.minimum(command, self._ub1, out=command)
        # The next cycle linearises at the positions this plan predicts at T + b_i.
        np.matmul(self._to_next, self._stacked, out=self._q_lin)
        self._z_command[:] = command
        # A live view, which is safe: _z_command changes only at the end of the next valid
        # cycle (after a new _remember) or in _fault, after _brake has noted copies.
        self._remember(state, self._z_command)
        # Progress over the sample: for k = 1 the velocity is constant, s_1 T; for k >= 2 it
        # ramps from the previous rate to s_1, so the mean rate is the trapezoid of the two.
        rate = scaling if self.order == 1 else 0.5 * (self._scaling + scaling)
        self._delay += (1.0 - rate) * self.sample_time
        self._scaling = scaling
        total = time.perf_counter() - start
        return StepResult(
            command,
            level,
            solution.status,
            iterations,
            solves,
            total - solve_time,
            solve_time,
            time_scaling=rate,
        )

    def _fault(
        self,
        reason: str,
        start: float,
        solve_time: float = 0.0,
        iterations: int = 0,
        solves: int = 0,
    ) -> StepResult:
        """Send the braking command from the last valid state and flag the cycle.

        The last valid state is propagated with the braking command, so that a run of faulty
        cycles keeps braking from where the joints are predicted to be (not from a stale state).
        With task scaling on, the task clock stops while braking and the progress rate restarts
        from 0 afterwards, so the task resumes where the arm stopped instead of far ahead.
        """
        result = self._brake(
            reason,
            start,
            self._z_command,
            solve_time=solve_time,
            iterations=iterations,
            solves=solves,
        )
        self._z_command[:] = result.command
        self._solver.reset()
        if self.config.task_scaling:
            result.time_scaling = self._scaling = 0.0
            self._delay += self.sample_time
        return result

    def predicted(self, derivative: int = 0) -> FloatArray:
        """Predicted q^(d) of the last accepted plan from the last state, shape ``(p, n)``."""
        return self.model.predict(self._z[: self._n * self.order], self.plan.ravel(), derivative)


class CycleSolution(NamedTuple):
    """What :meth:`PredictiveController.solve` returns.

    Attributes:
        solution: The accepted solution (``x`` None if every attempt failed).
        level: How the cycle was solved.
        solves: QPs solved in the cycle (1 when the nominal QP was accepted).
    """

    solution: QPSolution
    level: Level
    solves: int
