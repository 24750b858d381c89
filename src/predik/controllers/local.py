r"""Purely local redundancy resolution: the QPs (3) and (4) of the paper, one sample ahead.

At each cycle the command u (q̇ for k = 1, q̈ for k = 2) held over the next sample solves

.. math::

    \min_u \|W(q(t+T) - \bar q)\|^2 + \lambda \|u\|^2
    \quad\text{s.t.}\quad J(q)\,u = r, \quad u_{lo}(\xi) \le u \le u_{hi}(\xi),

the joint-range cost (41) of the predictive controller taken at the single instant t + T, with
:math:`q(t+T) = q + T u` (k = 1) or :math:`q + T\dot q + \tfrac{T^2}{2} u` (k = 2), the same W,
q̄ and λ (:class:`~predik.controllers.tuning.Tuning`). The task row r is

- k = 1, (3) with CLIK: :math:`r = \dot x_d(t + T/2) + K e(t)`;
- k = 2, (4) with CLIK: :math:`r = \ddot x_d(t + T/2) - \dot J\dot q + K_d \dot e + K_p e`, with
  :math:`\dot e = \dot x_d(t) - J\dot q`, :math:`K_p = K^2`, :math:`K_d = 2K`: a critically damped
  error with a double pole at -K, the bandwidth of the predictive controller's CLIK (K = 100 s⁻¹
  by default), so that both controllers get the same feedback.

The feed-forward is read at the middle of the sample, where a zero-order-hold command matches the
reference's average over the sample to second order.

The joint bounds become one-step bounds on u (Flacco et al. 2012):

- k = 1: position reachable in one step, :math:`(Q_{min} - q)/T \le u \le (Q_{max} - q)/T`; the
  velocity bounds as the box; with ``rate_limit`` the acceleration bounds as
  :math:`\dot q_{prev} + T\ddot Q_{min} \le u \le \dot q_{prev} + T\ddot Q_{max}` together with the
  braking-distance velocity bound below;
- k = 2: position reachable in one step,
  :math:`2(Q_{min} - q - T\dot q)/T^2 \le u \le 2(Q_{max} - q - T\dot q)/T^2`; velocity, with the
  braking distance, :math:`(V_{lo} - \dot q)/T \le u \le (V_{hi} - \dot q)/T` where
  :math:`V_{hi} = \min(\dot Q_{max}, \sqrt{2|\ddot Q_{min}|(Q_{max} - q)})` (the joint can
  still stop before its upper limit) and symmetrically :math:`V_{lo}`; the acceleration bounds
  as the box.

Fallback (as the predictive controller, never a crash): the shared ladder of
:mod:`predik.cycle.ladder` without task scaling. If the hard QP is infeasible the
state-derived rows (position, velocity, braking) become soft and the box on u stays hard
(:attr:`Level.SOFT_STATE`); if that fails too, the task equality becomes a penalty
(:attr:`Level.TASK_RELAXED`), first with the rows hard, then with every row soft and no task;
if every solve fails the braking command is sent (:attr:`Level.FAULT`). Each cycle's level is
reported in :class:`StepResult`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..cycle.ladder import CycleSolution, FallbackLadder, fallback_ladder
from ..exceptions import InvalidInputError, PredikError
from ..limits.bounds import JointBounds
from ..qp.problem import QuadraticProgram
from ..qp.solvers import make_solver
from ..tasks.task import Task, check_initial_error
from ..validation import FloatArray, as_order, as_positive_float
from .base import Controller, StepResult, as_initial_state
from .tuning import Tuning


@dataclass(frozen=True)
class LocalQPConfig:
    """Tuning of :class:`LocalQPController`.

    Attributes:
        order: k: 1 for the velocity-level QP (3), 2 for the acceleration-level QP (4).
        sample_time: T [s].
        input_weight: λ of the cost (the scenario's λ, 5·10⁻³ in the paper).
        range_weight: W of ‖W(q(t + T) − q̄)‖², as in (41): None (identity), a scalar, a
            diagonal ``(n,)`` or an ``(n, n)`` matrix.
        range_reference: q̄ [rad], ``(n,)``; None: the middle of the position bounds.
        clik_gain: K [1/s]; k = 2 uses K_p = K², K_d = 2K. 0 disables the feedback.
        rate_limit: k = 1 only: also bound q̈ through the previous command (and add the
            braking-distance term), which the predictive controller does not do by default.
        solver: QP backend name.
        solver_settings: Options passed to the backend.
        task_penalty: Weight of the task residual when the task must be relaxed (last resort).
        start_tolerance: Largest accepted task error at the initial state.
    """

    order: int = 1
    sample_time: float = 1e-3
    input_weight: float = 5e-3
    range_weight: ArrayLike | None = None
    range_reference: ArrayLike | None = None
    clik_gain: float = 100.0
    rate_limit: bool = False
    solver: str = "daqp"
    solver_settings: dict[str, Any] = field(default_factory=dict)
    task_penalty: float = 1e4
    start_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        if as_order(self.order) not in (1, 2):
            raise InvalidInputError(
                f"order of the local QP must be 1 (velocity, (3)) or 2 (acceleration, (4)), "
                f"got {self.order!r}"
            )
        as_positive_float("sample_time", self.sample_time)
        as_positive_float("input_weight", self.input_weight)
        as_positive_float("clik_gain", self.clik_gain, allow_zero=True)
        as_positive_float("task_penalty", self.task_penalty)
        as_positive_float("start_tolerance", self.start_tolerance)
        self.tuning  # noqa: B018 - validates W and q̄

    @property
    def tuning(self) -> Tuning:
        """The shared settings of this configuration."""
        return Tuning(**{name: getattr(self, name) for name in _SHARED})

    @classmethod
    def from_tuning(cls, tuning: Tuning, **options: Any) -> LocalQPConfig:
        """The local QP of ``tuning``; ``options``: ``order`` and ``rate_limit``."""
        return cls(**{name: getattr(tuning, name) for name in _SHARED}, **options)


# Every field of Tuning is a LocalQPConfig field of the same name and meaning.
_SHARED = tuple(f.name for f in fields(Tuning))


def one_step_bounds(
    state: FloatArray,
    bounds: JointBounds,
    order: int,
    sample_time: float,
    previous: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Rows ``lo <= u <= hi`` that keep the joints inside their bounds after one sample.

    Args:
        state: ξ as ``(n, k)`` (columns q, q̇, …).
        bounds: Joint bounds.
        order: k, 1 or 2.
        sample_time: T [s].
        previous: k = 1 with a rate limit: the previous command q̇ [rad/s], shape ``(n,)``;
            ``None`` for no acceleration rows.

    Returns:
        ``(lo, hi)`` of shape ``(r, n)``: r = 1 (position) for k = 1 without ``previous``,
        2 (position, acceleration with braking) with it, 2 (position, velocity with braking)
        for k = 2. Each row pair is ordered (``lo <= hi``) for any state inside the position
        bounds; the box on u itself (velocity for k = 1, acceleration for k = 2) is not
        included. Units: those of u.
    """
    T = sample_time
    q = state[:, 0]
    q_lo, q_hi = bounds.of(0)
    a_lo, a_hi = bounds.of(2)
    room_up = np.maximum(q_hi - q, 0.0)
    room_down = np.maximum(q - q_lo, 0.0)
    # Braking distance: largest speed toward a limit from which the joint can still stop
    # (0·inf, an unbounded joint without deceleration, counts as no limit).
    with np.errstate(invalid="ignore"):
        stop_up = np.nan_to_num(np.sqrt(2.0 * np.abs(a_lo) * room_up), nan=np.inf, posinf=np.inf)
        stop_down = np.nan_to_num(
            np.sqrt(2.0 * np.abs(a_hi) * room_down), nan=np.inf, posinf=np.inf
        )
    v_hi = np.minimum(bounds.of(1)[1], stop_up)
    v_lo = np.maximum(bounds.of(1)[0], -stop_down)
    if order == 1:
        rows_lo = [(q_lo - q) / T]
        rows_hi = [(q_hi - q) / T]
        if previous is not None:
            rows_lo.append(np.maximum(previous + T * a_lo, v_lo))
            rows_hi.append(np.minimum(previous + T * a_hi, v_hi))
        return np.stack(rows_lo), np.stack(rows_hi)
    qd = state[:, 1]
    free = q + T * qd
    return (
        np.stack((2.0 * (q_lo - free) / T**2, (v_lo - qd) / T)),
        np.stack((2.0 * (q_hi - free) / T**2, (v_hi - qd) / T)),
    )


class LocalQPController(Controller):
    """The local QP (3) (k = 1) or (4) (k = 2), with the fallbacks of the module docstring.

    Args:
        task: The Cartesian task (m rows).
        bounds: Joint bounds.
        config: Tuning; see :class:`LocalQPConfig`.

    Attributes:
        problem: The hard QP of the last cycle (a new object each cycle).
    """

    name = "local-qp"

    def __init__(self, task: Task, bounds: JointBounds, config: LocalQPConfig | None = None):
        self.config = config or LocalQPConfig()
        self.task = task
        self.bounds = bounds
        self.order = k = self.config.order
        self.sample_time = T = self.config.sample_time
        n = bounds.n_joints
        # q(t + T) = a(ξ) + beta u with a = Σ_{d<k} T^d/d! q^(d), beta = T^k / k!.
        self._powers = np.array([T**d / float(np.prod(np.arange(1, d + 1))) for d in range(k)])
        self._beta = T**k / (1.0 if k == 1 else 2.0)
        tuning = self.config.tuning
        W = tuning.weight_matrix(n)
        self._WtW = WtW = W.T @ W
        # ‖W(a + β u − q̄)‖² + λ‖u‖²: H = 2(β² WᵀW + λ I), g = 2β WᵀW (a − q̄).
        self._H = 2.0 * (self._beta**2 * WtW + self.config.input_weight * np.eye(n))
        self._H.setflags(write=False)
        self._q_bar = tuning.reference(bounds.mid_range)
        self._lb, self._ub = bounds.of(k)
        self._rows = 1 if (k == 1 and not self.config.rate_limit) else 2
        self._G = np.tile(np.eye(n), (self._rows, 1))  # (r n, n)
        self._G.setflags(write=False)
        solver = make_solver(self.config.solver, self.config.solver_settings)
        self._solver = solver.workspace()
        self.ladder = FallbackLadder(fallback_ladder(self.config.task_penalty), solver)
        self._previous: FloatArray = np.zeros(n)  # k = 1: last velocity command [rad/s]
        self._started = False
        self.problem: QuadraticProgram | None = None

    def __repr__(self) -> str:
        return f"LocalQPController(order={self.order}, n_joints={self.n_joints})"

    def qp_size(self) -> dict[str, int]:
        """Variables n, equalities m, inequality rows r n (the box on u not included)."""
        return {
            "variables": self.n_joints,
            "equalities": self.task.dim,
            "inequalities": self._rows * self.n_joints,
        }

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Validate ξ0 (bounds, task start) and forget the previous run."""
        state = as_initial_state(xi0, self.bounds, self.order).reshape(self.n_joints, self.order)
        check_initial_error(self.task, state[:, 0], self.config.start_tolerance, t0)
        self._previous = np.zeros(self.n_joints)  # the arm starts at rest
        self._remember(state)
        self._solver.reset()
        self.ladder.reset()
        self._started = True

    def task_row(self, state: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
        """``(J, r)`` of the task equality ``J u = r`` at state ξ ``(n, k)`` and time t.

        Shapes ``(m, n)`` and ``(m,)``; r in m/s (k = 1) or m/s² (k = 2).
        """
        task, K, T = self.task, self.config.clik_gain, self.sample_time
        q = state[:, 0]
        J = task.jacobian(q)
        error = task.error(q, t)
        if self.order == 1:
            return J, task.desired_velocity(t + 0.5 * T) + K * error
        qd = state[:, 1]
        error_rate = task.desired_velocity(t) - J @ qd
        reference = (
            task.desired_acceleration(t + 0.5 * T)
            - task.bias_acceleration(q, qd)
            + 2.0 * K * error_rate
            + K**2 * error
        )
        return J, reference

    def build(self, state: FloatArray, t: float) -> QuadraticProgram:
        """The hard QP of the cycle at time t from the state ξ ``(n, k)``."""
        J, reference = self.task_row(state, t)
        free = state @ self._powers  # q(t + T) with u = 0, (n,)
        g = 2.0 * self._beta * (self._WtW @ (free - self._q_bar))
        previous = self._previous if (self.order == 1 and self.config.rate_limit) else None
        lo, hi = one_step_bounds(state, self.bounds, self.order, self.sample_time, previous)
        return QuadraticProgram.from_matrices(
            self._H, g, J, reference, self._G, lo.ravel(), hi.ravel(), self._lb, self._ub
        )

    def _solve(self, problem: QuadraticProgram) -> CycleSolution:
        """The hard QP (warm), then the fallback ladder (module docstring)."""
        return self.ladder.solve(problem, self._solver.solve(problem))

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """Build and solve the cycle's QP; the command is clipped to the box exactly."""
        start, state = self._begin_cycle(xi)
        if state is None:
            return self._fault("state measurement contains NaN or inf", start)
        self._remember(state)  # a failure this cycle brakes from the measurement
        try:
            self.problem = self.build(state, t)
        except InvalidInputError as error:  # NaN or inf from the kinematics or the reference
            return self._fault(f"task rows are not finite: {error}", start)
        try:
            solution, level, solves = self._solve(self.problem)
        except (PredikError, ArithmeticError, RuntimeError, ValueError) as error:
            return self._fault(f"QP solver raised {error!r}", start, solves=1)
        if solution.x is None:
            return self._fault(
                f"QP failed: {solution.status} {solution.raw}",
                start,
                solution.solve_time,
                solution.iterations,
                solves,
            )
        command = np.clip(solution.x, self._lb, self._ub)
        self._previous = command if self.order == 1 else self._previous
        self._remember(state, command.copy())  # the caller gets ``command``
        total = time.perf_counter() - start
        return StepResult(
            command=command,
            level=level,
            status=solution.status,
            iterations=solution.iterations,
            solves=solves,
            build_time=total - solution.solve_time,
            solve_time=solution.solve_time,
        )

    def _fault(
        self,
        reason: str,
        start: float,
        solve_time: float = 0.0,
        iterations: int = 0,
        solves: int = 0,
    ) -> StepResult:
        """Send the braking command from the last valid state and flag the cycle."""
        result = self._brake(
            reason, start, solve_time=solve_time, iterations=iterations, solves=solves
        )
        self._previous = result.command if self.order == 1 else self._previous
        self._solver.reset()
        return result
