r"""The paper's predictive redundancy resolution (Section 3), one QP per cycle.

Per cycle, with the measured state ξ0 and the previous cycle's prediction q̂:

1. the cycle's QP from its terms (:mod:`predik.cycle.terms`): the task constraint (33) at every
   control instant, linearised at q̂, with the CLIK reference; the joint bounds (36) over all
   prediction instants; the input box; the cost, e.g. (38) with (41);
2. solve it; if it has no solution, the fallback ladder (:mod:`predik.cycle.ladder`);
3. apply the plan's first input for one sample, and predict q̂ at T + b_i for the next cycle's
   linearisation (receding horizon).

Waiting at k = 1 (beyond the paper; docs/obstacles.md, "planar4-crossing"). With task scaling,
when a k = 1 cycle falls to the soft-state level (its scaled QP has no solution, even with the
task clock stopped), the cycle starts again from what is measured, as the first cycle does:

- (33) and the cycle rows linearised at the measured configuration q0 at every control
  instant. At k = 1 the input is the velocity and nothing bounds how far a plan departs from
  the previous one, whose predictions q̂ may then lie far from q0; rows linearised there can
  exclude standing still, and the rows of different instants, linearised at different q̂, let
  the plan claim progress the kinematics do not allow. At q0 the rows judge standing still
  (u = 0, inside the box at k = 1, and within the rate rows of ``rate_limit`` once the joints
  have stopped) exactly: it keeps every distance and bound row the measured state keeps;
- the task clock set back onto the end effector's place along the path, by the first-order
  time offset τ = ẋ_d(σ)ᵀ e0 / ‖ẋ_d(σ)‖² of the error e0 = x_d(σ) ⊖ f(q0) (when the clock
  leads; at most one sample). While the end effector is held (by a distance row, a bound), the
  first-order k = 1 drift lets x_d(σ) run ahead of it, into the place it is kept from; the
  CLIK term then pulls it there, which no s ≥ 0 can undo. With the clock on the end effector
  the CLIK term only pulls it back onto the path (normal to it, a small correction beside
  standing still).

A restart that ends at a worse level than the pass at q̂ is dropped: that pass stands. The
rest of the stretch is solved the same way while its cycles wait (``scaled`` or
``soft_state``); alternating with rows linearised at q̂ gave a limit cycle. The sample's
progress rate is then s_1 − τ/T, but at least 0: the task clock never goes back across cycles
(:meth:`PredictiveController.task_clock`), and the next restarted cycle sets it back again
from the measurement. A cycle of the stretch at another level ends it, its clock not set back;
a fault leaves the stretch as it was. With ``relinearize``, a re-linearised sweep at the
soft-state level starts again too, and a cycle started again is solved once: its rows stay at
q0 (linearised again on the plan, the stretch fell back to relaxed bounds as without the
restart).

The QP is built by :class:`~predik.cycle.builder.CycleQPBuilder` (pure, allocating: what
:meth:`PredictiveController.build` returns) and written in place by
:class:`~predik.cycle.workspace.CycleWorkspace` (the default; ``workspace=False`` runs the plain
builder and a stateless solve, the reference the workspace is tested against).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..costs.base import Cost
from ..costs.terms import paper_cost
from ..cycle.builder import CycleQPBuilder, CycleRunner, PlainCycle
from ..cycle.ladder import FallbackLadder, Level, ScalingWeights, fallback_ladder
from ..cycle.terms import (
    ConstantRows,
    Cycle,
    CycleRows,
    InputRateBounds,
    StateBounds,
    TaskRows,
    ViabilityBounds,
)
from ..cycle.workspace import CycleWorkspace, LadderWorkspace
from ..exceptions import InvalidInputError, PredikError
from ..limits.bounds import JointBounds
from ..limits.viability import tail_pole
from ..model import PredictionModel
from ..qp.problem import QuadraticProgram
from ..qp.solvers import QPSolution, make_solver
from ..tasks.task import Task, check_initial_error
from ..timegrid import TimeGrid
from ..validation import FloatArray, as_order, as_positive_float
from .base import Controller, StepResult, as_initial_state, cycle_time
from .tuning import Tuning

# PredictiveConfig fields that come from the shared Tuning.
SHARED_FIELDS = ("clik_gain", "solver", "solver_settings", "task_penalty", "start_tolerance")


MAX_RELINEARIZE = 100
"""Most extra linearisation passes per cycle (each solves the QP once more)."""

_RANK = {
    level: rank
    for rank, level in enumerate(
        (
            Level.NOMINAL,
            Level.SOFT_TAIL,
            Level.SCALED,
            Level.SOFT_STATE,
            Level.TASK_RELAXED,
            Level.FAULT,
        )
    )
}
"""Levels in the order the ladder tries them (a higher rank gives up more)."""

_WAITING = (Level.SCALED, Level.SOFT_STATE)
"""The levels at which a restarted cycle waits: its clock set back, the stretch going on."""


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
            hard problem is infeasible, in the same solve (docs/design.md, "Soft rows beyond
            the control horizon").
        rate_limit: Also bound q^(k+1) through differences of the input steps (for k = 1 this
            enforces the acceleration bounds, which the paper's (36) does not).
        solver: QP backend name.
        solver_settings: Options passed to the backend.
        task_scaling: When the QP is infeasible, slow the progress along the task (one scaling
            variable per control instant, :mod:`predik.cycle.ladder`) before relaxing any
            bound inside the control horizon; at k = 1 a cycle that cannot even wait starts
            again from the measurement (module docstring, "Waiting at k = 1").
        scaling_weights: Penalties on slowing down.
        task_penalty: Weight of the task residual when the task must be relaxed (last resort).
        start_tolerance: Largest accepted task error at the initial state.
        constraints: Further constraint terms (constant or per-cycle rows) added to the
            cycle's QP beside the state bounds.
        workspace: Run the cycles and their fallbacks in place
            (:class:`~predik.cycle.workspace.CycleWorkspace`,
            :class:`~predik.cycle.workspace.LadderWorkspace`); False runs the plain builder with
            a stateless solve and the plain :class:`~predik.cycle.ladder.FallbackLadder` (same
            results, slower).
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
    # Larger penalties make H ill-conditioned (docs/design.md, "Fallbacks").
    task_penalty: float = 1e4
    start_tolerance: float = 1e-3
    constraints: tuple[ConstantRows | CycleRows, ...] = ()
    workspace: bool = True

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
        if self.relinearize > MAX_RELINEARIZE:  # each pass solves the QP again: 1e7 hang
            raise InvalidInputError(
                f"relinearize must be at most {MAX_RELINEARIZE} (extra passes per cycle, each "
                f"solving the QP again; one or two converge), got {self.relinearize!r}"
            )
        if not isinstance(self.scaling_weights, ScalingWeights):
            raise InvalidInputError(
                f"scaling_weights must be ScalingWeights, got {self.scaling_weights!r}"
            )
        for name, weight in self.scaling_weights._asdict().items():
            # The linear weights may be 0; the quadratic ones keep the QP strictly convex in s.
            as_positive_float(f"scaling_weights.{name}", weight, allow_zero="linear" in name)
        for term in self.constraints:
            if not isinstance(term, ConstantRows | CycleRows):
                raise InvalidInputError(
                    f"constraints must be ConstantRows or CycleRows terms, got {term!r}"
                )

    @classmethod
    def from_tuning(cls, tuning: Tuning, **options: Any) -> PredictiveConfig:
        """The predictive controller of ``tuning``.

        Args:
            tuning: The shared settings: sample time (of the default Table 1 grid), CLIK gain,
                cost (38)+(41) with its λ, W and q̄, solver, task penalty, start tolerance.
            **options: The predictive controller's own fields (``order``, ``grid``, ``cost``
                for another objective, ``rate_limit``, …).

        Raises:
            InvalidInputError: If ``options`` sets a shared field, or the grid's sample time
                is not the tuning's.
        """
        shared = sorted(set(options) & set(SHARED_FIELDS))
        if shared:
            raise InvalidInputError(f"{shared[0]} is a field of the Tuning, not an option")
        grid = options.pop("grid", None) or TimeGrid.table1(tuning.sample_time)
        if grid.sample_time != tuning.sample_time:
            raise InvalidInputError(
                f"the grid's sample time {grid.sample_time} s differs from the tuning's "
                f"{tuning.sample_time} s"
            )
        return cls(
            grid=grid,
            cost=options.pop("cost", None) or tuning.cost(),
            clik_gain=tuning.clik_gain,
            solver=tuning.solver,
            solver_settings=dict(tuning.solver_settings),
            task_penalty=tuning.task_penalty,
            start_tolerance=tuning.start_tolerance,
            **options,
        )


class PredictiveController(Controller):
    """Predictive redundancy resolution of the paper.

    Args:
        task: The Cartesian task (m rows).
        bounds: Joint bounds on q … q^(k) (and q^(k+1) with ``rate_limit``).
        config: Tuning; see :class:`PredictiveConfig`.

    Attributes:
        model: The prediction model (L_d, F_d).
        builder: The cycle's terms and the pure builder of its QP.
        ladder: The fallbacks tried when the cycle's QP has no solution.
        runner: Where the cycles run: the workspace (default) or the plain builder.
    """

    name = "predictive"

    def __init__(self, task: Task, bounds: JointBounds, config: PredictiveConfig | None = None):
        self.config = config = config or PredictiveConfig()
        self.task, self.bounds = task, bounds
        self.order = config.order
        grid = config.grid
        self.sample_time = grid.sample_time
        # The viable tail at k = 3 predicts the brake its rows bound (docs/design.md).
        pole = tail_pole(bounds) if grid.tail == "viable" and config.order == 3 else None
        self.model = model = PredictionModel(config.order, bounds.n_joints, grid, pole)
        viable = grid.tail == "viable"
        rows: list[ConstantRows] = [
            StateBounds(config.soft_beyond_control_horizon, beyond_control_horizon=not viable)
        ]
        if viable:
            rows.append(ViabilityBounds())
        if config.rate_limit:
            rows.append(InputRateBounds())
        rows += [term for term in config.constraints if isinstance(term, ConstantRows)]
        self.builder = CycleQPBuilder(
            model,
            bounds,
            config.cost,
            TaskRows(task, config.clik_gain),
            rows=rows,
            cycle_rows=[term for term in config.constraints if isinstance(term, CycleRows)],
        )
        solver = make_solver(config.solver, config.solver_settings)
        penalty, scaling = config.task_penalty, config.task_scaling
        durations, weights = grid.control_durations, config.scaling_weights
        self.runner: CycleRunner
        self.ladder: FallbackLadder | LadderWorkspace
        if config.workspace:  # the cycle and its fallbacks in place
            self.runner = workspace = CycleWorkspace(self.builder, solver)
            self.ladder = LadderWorkspace(workspace, solver, penalty, scaling, durations, weights)
        else:  # the definitions they are tested against
            self.runner = PlainCycle(self.builder, solver)
            rungs = fallback_ladder(penalty, scaling, durations, weights)
            self.ladder = FallbackLadder(rungs, solver)
        self._nv = model.n_input  # variables n c
        self._lb1, self._ub1 = (
            self.builder.lb[: bounds.n_joints],
            self.builder.ub[: bounds.n_joints],
        )
        self._delay = 0.0  # [s] lost by task scaling: the task clock is σ = t - delay
        self._floor = -np.inf  # the last cycle's σ: the clock never goes back (task_clock)
        self._scaling = 1.0  # last applied progress rate s_1
        # Whether cycles that cannot wait start again from the measurement (k = 1 with task
        # scaling, module docstring), and whether the current stretch of cycles does.
        self._restarts = config.order == 1 and config.task_scaling
        self._restarted = False
        self._started = False

    def __repr__(self) -> str:
        return (
            f"PredictiveController(order={self.order}, n_joints={self.n_joints}, "
            f"control={self.model.grid.n_control}, prediction={self.model.grid.n_prediction})"
        )

    @property
    def problem(self) -> QuadraticProgram | None:
        """The QP of the last cycle (in place: ``problem.copy()`` keeps one)."""
        return self.runner.problem

    @property
    def plan(self) -> FloatArray:
        """The last accepted input u, shape ``(c, n)``."""
        return self.runner.plan

    def qp_size(self) -> dict[str, int]:
        """Variables n c, equalities c m and inequality rows (the input box not included)."""
        n_eq = self.builder.task.count(self.model)
        inequalities = self.builder.n_changing - n_eq + self.builder.constant.n_rows
        return {"variables": self._nv, "equalities": n_eq, "inequalities": inequalities}

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Validate ξ0 and linearise the first cycle at q0 (docs/design.md, "First cycle")."""
        t0 = cycle_time(t0, "t0")
        state = as_initial_state(xi0, self.bounds, self.order).reshape(self.n_joints, self.order)
        check_initial_error(self.task, state[:, 0], self.config.start_tolerance, t0)
        self.runner.reset(state[:, 0])
        self.ladder.reset()
        self._remember(state)
        self._delay = 0.0
        self._floor = -np.inf
        self._scaling = 1.0
        self._restarted = False
        self._start(t0)

    @property
    def delay(self) -> float:
        """Time lost so far by task scaling [s]; the task clock is σ = t - delay."""
        return self._delay

    def build(self, xi: ArrayLike, t: float) -> QuadraticProgram:
        """The QP that :meth:`step` at time t with state ξ solves first, newly allocated.

        It is built by :class:`~predik.cycle.builder.CycleQPBuilder` from the controller's
        current prediction q̂ (in a restart stretch, the measured q0, and the clock set back:
        module docstring), u_prev and task clock; nothing of the controller changes.

        Raises:
            InvalidInputError: Before :meth:`reset`, if ξ is not finite or t not a number.
        """
        if not self._started:
            raise InvalidInputError("call reset(xi0) before build()")
        t = cycle_time(t, "t")
        state = self._measured_state(xi)
        if state is None:
            raise InvalidInputError(f"state contains NaN or inf: {np.asarray(xi).tolist()}")
        # The builder reads the runner's arrays and allocates every array of the QP it returns.
        sigma, linearization = self.task_clock(t), self.runner.linearization
        if self._restarted:  # the stretch waits at the measurement (module docstring)
            sigma -= self._clock_lead(state[:, 0], sigma)
            linearization = np.tile(state[:, 0], (linearization.shape[0], 1))
        cycle = Cycle(state, self.runner.previous, linearization, sigma, self._scaling, t)
        return self.builder.build(cycle).problem

    def task_clock(self, t: float) -> float:
        """σ = t minus the delay that task scaling has accumulated, never before the last cycle's.

        The delay grows by at most T per sample, but ``(t + T) - (delay + T)`` can round below
        ``t - delay``; a streaming task's replay restarts when its clock goes back, and pushes
        at the task clock must come in time order (docs/servo.md).
        """
        return max(t - self._delay, self._floor)

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """Build, solve (with fallbacks), apply the first input and shift the prediction.

        With t on the sample grid (``t = j T``, as :func:`~predik.simulation.simulate` passes
        it) and the control instants whole samples, nominal cycles read the reference from
        tables of its samples instead of evaluating it (same values, faster).
        """
        start, state = self._begin_cycle(xi, t)
        self._floor = sigma = self.task_clock(t)  # the clock observed (_begin_cycle)
        if state is None:
            return self._fault("state measurement contains NaN or inf", start)
        self._remember(state)  # a failure this cycle brakes from the measurement
        runner = self.runner
        iterations, solve_time, solves, scaling = 0, 0.0, 0, 1.0
        restart, back = self._restarted, 0.0  # from the measurement; the clock set back [s]
        for sweep in range(1 + self.config.relinearize):
            if restart and sweep == 0:
                back = self._restart_at(state[:, 0], sigma)
                sigma -= back
            first: tuple[QPSolution, Level] | None = None  # the pass at q̂ of a restart
            for attempt in range(2):
                built = runner.write(state, sigma, self._scaling, t)
                if built is None:
                    return self._fault(
                        "kinematics returned NaN or inf", start, solve_time, iterations, solves
                    )
                try:
                    # The nominal QP (bounds after the control horizon soft), then the ladder.
                    solution, level, count = self.ladder.solve_cycle(
                        built.problem, runner.solve, built.feedforward
                    )
                except (PredikError, ArithmeticError, RuntimeError, ValueError) as error:
                    return self._fault(
                        f"QP solver raised {error!r}", start, solve_time, iterations, solves + 1
                    )
                solve_time += solution.solve_time
                iterations += solution.iterations
                solves += count
                if first is not None and _RANK[level] > _RANK[first[1]]:
                    # The restart did worse than the pass at q̂: that pass stands, its clock too.
                    (solution, level), restart, sigma, back = first, False, sigma + back, 0.0
                    break
                if attempt or restart or not self._cannot_wait(level):
                    break
                # The task cannot even wait: start again from the measurement (once).
                first, restart = (solution, level), True
                back = self._restart_at(state[:, 0], sigma)
                sigma -= back
            x = solution.x
            if x is None:
                return self._fault(
                    f"QP failed: {solution.status} {solution.raw}",
                    start,
                    solve_time,
                    iterations,
                    solves,
                )
            plan = runner.accept(x)
            scaling = float(np.clip(x[self._nv], 0.0, 1.0)) if x.size > self._nv else 1.0
            if restart:  # the rows stay at q0: no sweep linearises them on the plan again
                break
            if sweep < self.config.relinearize:
                runner.relinearize()  # (33) again at the positions the new plan predicts
        # The solver meets the box to its tolerance (1e-6); the applied command meets it exactly.
        command = np.maximum(plan[0], self._lb1)
        np.minimum(command, self._ub1, out=command)
        # The next cycle linearises at the positions this plan predicts at T + b_i.
        runner.advance(command)
        # The runner's u_prev changes only at the end of the next valid cycle (after a new
        # _remember) or in _fault, after _brake has noted copies: a live reference is safe.
        self._remember(state, runner.previous)
        # Progress over the sample: for k = 1 the velocity is constant, s_1 T; for k >= 2 it
        # ramps from the previous rate to s_1, so the mean rate is the trapezoid of the two.
        rate = scaling if self.order == 1 else 0.5 * (self._scaling + scaling)
        # The clock set back onto the end effector, but never before the last cycle's: a
        # streaming task's replay restarts when its clock goes back, and pushes at the task
        # clock (docs/servo.md) must come in time order. The next restarted cycle sets it back
        # again from the measurement, so the QPs are those of a clock set back all the way.
        waiting = restart and level in _WAITING
        if waiting:
            rate = max(rate - back / self.sample_time, 0.0)
        self._delay += (1.0 - rate) * self.sample_time
        self._scaling = scaling
        self._restarted = waiting
        total = time.perf_counter() - start
        return StepResult(
            command=command,
            level=level,
            status=solution.status,
            iterations=iterations,
            solves=solves,
            build_time=total - solve_time,
            solve_time=solve_time,
            time_scaling=rate,
        )

    def _cannot_wait(self, level: Level) -> bool:
        """Whether a pass at ``level`` starts again from the measurement (k = 1 only).

        A pass whose scaled QP had no solution but whose soft-state one had (the task cannot
        wait within the bounds); not a task-relaxed or failed one (the task itself, or the
        solver, failed: no clock to set back). Any sweep's: with ``relinearize``, a
        re-linearised sweep starts again from the measurement too (its rows then stay at q0).
        """
        return self._restarts and level == Level.SOFT_STATE

    def _restart_at(self, q0: FloatArray, sigma: float) -> float:
        """Linearise the cycle at the measured q0; how far the clock is set back [s]."""
        self.runner.linearize_at(q0)
        return self._clock_lead(q0, sigma)

    def _clock_lead(self, q0: FloatArray, sigma: float) -> float:
        r"""How far the task clock σ leads the end effector at q0 along the path [s].

        The first-order time offset of the error, :math:`e_0 = x_d(σ) ⊖ f(q_0) \approx
        \dot x_d(σ)\,τ` in the least-squares sense: :math:`τ = \dot x_d^T e_0 /
        \|\dot x_d\|^2`. Zero where the end effector is ahead or the reference stands
        (the CLIK term then pulls it back, which nothing ahead of it forbids); at most one
        sample (the estimate is first order) and at most σ.
        """
        velocity = np.atleast_1d(self.task.desired_velocity(np.asarray(sigma)))
        speed = float(velocity @ velocity)
        if not speed > 0.0:
            return 0.0
        lead = float(velocity @ np.atleast_1d(self.task.error(q0, sigma))) / speed
        if not np.isfinite(lead):
            return 0.0
        return float(np.clip(lead, 0.0, max(0.0, min(self.sample_time, sigma))))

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
            self.runner.previous,
            solve_time=solve_time,
            iterations=iterations,
            solves=solves,
        )
        self.runner.brake(result.command)
        if self.config.task_scaling:
            result.time_scaling = self._scaling = 0.0
            self._delay += self.sample_time
        return result

    def predicted(self, derivative: int = 0) -> FloatArray:
        """Predicted q^(d) of the last accepted plan from the last state, shape ``(p, n)``."""
        return self.model.predict(self.runner.state.ravel(), self.runner.plan.ravel(), derivative)
