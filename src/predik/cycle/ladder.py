r"""The fallback ladder: the QPs a controller tries when its cycle's QP has no solution.

A cycle first solves its nominal QP. If that has no solution, the ladder's rungs are tried in
order, each a transform QP → QP that gives up a little more (the path's timing, then the state
bounds, then the path itself), until one is solved; if none is, the controller brakes
(:attr:`Level.FAULT`). The predictive controller and the local QPs share the ladder; only the
predictive controller can scale its task in time (its rows carry the feed-forward ẋ_d).

Rungs, in order (:func:`fallback_ladder`):

1. with task scaling, :func:`scale_task` (:attr:`Level.SCALED`), then the same with every state
   bound soft and slowing down made cheaper than relaxing a bound
   (:meth:`ScalingWeights.in_soft_state`, :attr:`Level.SOFT_STATE`); without it,
   :func:`soften_state_rows` (:attr:`Level.SOFT_STATE`);
2. :func:`penalise_task`: the task equality as a penalty ρ‖A_eq x − b_eq‖², the bound rows as
   they were (:attr:`Level.TASK_RELAXED`);
3. every bound row soft and no task term (ρ = 0, :attr:`Level.TASK_RELAXED`): once the state is
   outside a bound (after a SOFT_STATE cycle) any hard state row is infeasible, and without
   this rung the arm would brake to rest outside the bound and every later cycle would fault.

At k = 1 the predictive controller solves a cycle that falls to :attr:`Level.SOFT_STATE` once
more, from the measurement (rows linearised at q0, the task clock on the end effector), and
keeps the better of the two (:mod:`predik.controllers.predictive`, "Waiting at k = 1").

:class:`FallbackLadder` is the definition: each rung's QP built from the nominal one by its
transform and solved in order. The predictive controller runs it in place,
:class:`~predik.cycle.workspace.LadderWorkspace` (same levels and solutions, fewer solves).

Task scaling (beyond the paper; its authors' later work and Drake's
DifferentialInverseKinematics do a form of it) multiplies the feed-forward velocity of the task
constraint (33) at each control instant by a variable :math:`s_i \in [0, 1]`:

.. math::

    J(\hat q_i)\,(F_{1c} u + L_{1c}\xi_0)_i = s_i\,\dot x_d(\sigma_0 + b_i)
        + K e_0 e^{-K b_i},

which is linear in ``[u; s]``. The path (and the CLIK correction toward it) is kept; only the
speed along it drops. The cost gains :math:`w \sum_i \Delta\bar t_i (1 - s_i)` (an exact
penalty, so s stays 1 whenever the bounds allow it) plus a small quadratic term for strict
convexity. The controller's task clock σ then advances by the mean progress rate over the
sample (:meth:`~predik.controllers.predictive.PredictiveController.step`), so the delay
accumulates while scaled and the task resumes at nominal speed afterwards.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from enum import IntEnum
from functools import partial
from typing import NamedTuple

import numpy as np

from ..qp.problem import QuadraticProgram
from ..qp.solvers import QPSolution, QPSolver
from ..validation import FloatArray


class Level(IntEnum):
    """How a cycle was solved.

    The values are stable identifiers (logs store them), not the order in which the ladder tries
    the levels: NOMINAL, then SOFT_TAIL (in the same solve), then SCALED, SOFT_STATE and
    TASK_RELAXED (:func:`fallback_ladder`), FAULT last.

    NOMINAL: the QP with every hard row. SOFT_TAIL: state bounds after the control horizon
    relaxed by the solver (the hard problem was infeasible). SCALED: the task slowed in time,
    bounds kept. SOFT_STATE: every state bound relaxed (with task scaling, if enabled).
    TASK_RELAXED: the task equality turned into a penalty (the path is deformed). FAULT: no
    solution or bad data; a braking command was sent.
    """

    NOMINAL = 0
    SOFT_TAIL = 1
    SOFT_STATE = 2
    TASK_RELAXED = 3
    SCALED = 4
    FAULT = 5


class ScalingWeights(NamedTuple):
    """Penalties on slowing down.

    Attributes:
        linear: w of the exact penalty ``w Σ Δt̄_i (1 - s_i)`` in the scaled rung [cost per
            second of lost time].
        quadratic: Weight of ``Σ Δt̄_i (1 - s_i)²`` in the scaled rung (strict convexity).
        soft_linear: w in the soft-state rung (:meth:`in_soft_state`).
        soft_quadratic: The quadratic weight in the soft-state rung.
    """

    linear: float = 1e4
    quadratic: float = 1e2
    soft_linear: float = 1.0
    soft_quadratic: float = 3.0

    def in_soft_state(self) -> ScalingWeights:
        """The weights of the soft-state rung, where slowing down should cost less than a bound.

        There the bound rows are soft, with the solver's exact penalty (DAQP's ``w_soft`` = 10
        per unit of violation: a row is relaxed only where its multiplier would exceed it). A
        bound that blocks the task's progress has for multiplier what slowing down would save
        per unit of the bound given up; the scaled rung's weights make that far more than 10,
        so that with them the solver kept s ≈ 1 and relaxed the bound, and drove an arm
        through an obstacle. With these the task slows down first on the runs measured
        (docs/design.md, "Fallbacks", which says how they were chosen). They are not derived
        from ``w_soft`` or from the task's speed: another solver penalty, or a much slower
        task, may need others.
        """
        return self._replace(linear=self.soft_linear, quadratic=self.soft_quadratic)


def soften_state_rows(problem: QuadraticProgram) -> QuadraticProgram:
    """The same QP with every inequality row soft (the equality rows and the box stay hard)."""
    soft = np.concatenate((np.zeros(problem.n_eq, bool), np.ones(problem.n_inequalities, bool)))
    return replace(problem, soft=soft)


def penalise_task(problem: QuadraticProgram, rho: float, soften: bool = False) -> QuadraticProgram:
    """The task equality as a penalty ``ρ‖A_eq x − b_eq‖²``; the inequality rows kept.

    Args:
        problem: The cycle's QP (equality rows first).
        rho: ρ; 0 drops the task altogether.
        soften: Make every inequality row soft; else they keep ``problem``'s soft mask. The box
            stays hard: a deformed path is better than a command outside the joint bounds.
    """
    A_eq, b_eq, n_eq = problem.A_eq, problem.b_eq, problem.n_eq
    soft = np.ones(problem.n_inequalities, bool) if soften else problem.soft[n_eq:]
    return QuadraticProgram(
        problem.H + 2.0 * rho * A_eq.T @ A_eq,
        problem.g - 2.0 * rho * A_eq.T @ b_eq,
        problem.A[n_eq:],
        problem.lower[n_eq:],
        problem.upper[n_eq:],
        problem.lb,
        problem.ub,
        0,
        soft,
    )


def scale_task(
    problem: QuadraticProgram,
    feedforward: FloatArray,
    durations: FloatArray,
    weights: ScalingWeights,
    soften: bool = False,
) -> QuadraticProgram:
    """The cycle's QP with one scaling variable per control instant appended to u.

    Args:
        problem: The nominal QP of the cycle (equality rows first, c m of them).
        feedforward: ẋ_d at the control instants, shape ``(c, m)``.
        durations: Δt̄, shape ``(c,)`` [s].
        weights: Penalties on ``1 - s``.
        soften: Make every inequality row soft; else they keep ``problem``'s soft mask.

    Returns:
        A QP in ``[u; s]`` (``n c + c`` variables) whose solution's last c entries are s.
    """
    c, m = feedforward.shape
    nv, n_eq = problem.n_variables, problem.n_eq
    rows = problem.A.shape[0]
    H = np.zeros((nv + c, nv + c))
    H[:nv, :nv] = problem.H
    H[nv:, nv:] = np.diag(2.0 * weights.quadratic * durations)
    # Gradient of w Σ Δt̄ (1 - s) + q Σ Δt̄ (1 - s)² at s, linear part: -(w + 2q) Δt̄.
    g = np.concatenate((problem.g, -(weights.linear + 2.0 * weights.quadratic) * durations))
    A = np.zeros((rows, nv + c))
    A[:, :nv] = problem.A
    # Equality row (i, a) gets -ẋ_d[i, a] in the column of s_i.
    A[:n_eq, nv:] = -(feedforward[:, :, None] * np.eye(c)[:, None, :]).reshape(c * m, c)
    lower = problem.lower.copy()
    upper = problem.upper.copy()
    lower[:n_eq] -= feedforward.ravel()
    upper[:n_eq] -= feedforward.ravel()
    lb = np.concatenate((problem.lb, np.zeros(c)))
    ub = np.concatenate((problem.ub, np.ones(c)))
    soft = np.concatenate((problem.soft[:n_eq], np.ones(rows - n_eq, bool)))
    return QuadraticProgram(H, g, A, lower, upper, lb, ub, n_eq, soft if soften else problem.soft)


Relaxation = Callable[[QuadraticProgram, "FloatArray | None"], QuadraticProgram]


@dataclass(frozen=True)
class Rung:
    """One fallback: a level and the transform of the nominal QP tried at that level.

    Attributes:
        level: The level reported when this rung's QP is solved.
        relax: ``(problem, feedforward) -> QP``; ``feedforward`` is ẋ_d at the control instants,
            ``(c, m)``, for the rungs that scale the task (``None`` where there is none).
    """

    level: Level
    relax: Relaxation


def _without_feedforward(
    transform: Callable[[QuadraticProgram], QuadraticProgram],
) -> Relaxation:
    return lambda problem, feedforward: transform(problem)


def _scaled(durations: FloatArray, weights: ScalingWeights, soften: bool) -> Relaxation:
    def relax(problem: QuadraticProgram, feedforward: FloatArray | None) -> QuadraticProgram:
        if feedforward is None:
            raise ValueError("task scaling needs the feed-forward velocities of the cycle")
        return scale_task(problem, feedforward, durations, weights, soften)

    return relax


def fallback_ladder(
    task_penalty: float,
    task_scaling: bool = False,
    durations: FloatArray | None = None,
    scaling_weights: ScalingWeights | None = None,
) -> tuple[Rung, ...]:
    """The rungs of the module docstring, in order.

    Args:
        task_penalty: ρ of :func:`penalise_task`.
        task_scaling: Try :func:`scale_task` first (needs ``durations``).
        durations: Δt̄ of the control steps, ``(c,)`` [s].
        scaling_weights: Penalties on slowing down; default :class:`ScalingWeights()`.
    """
    rungs: list[Rung] = []
    if task_scaling:
        if durations is None:
            raise ValueError("task scaling needs the durations of the control steps")
        weights = ScalingWeights() if scaling_weights is None else scaling_weights
        rungs.append(Rung(Level.SCALED, _scaled(durations, weights, soften=False)))
        soft = weights.in_soft_state()
        rungs.append(Rung(Level.SOFT_STATE, _scaled(durations, soft, soften=True)))
    else:
        rungs.append(Rung(Level.SOFT_STATE, _without_feedforward(soften_state_rows)))
    rungs.append(
        Rung(Level.TASK_RELAXED, _without_feedforward(partial(penalise_task, rho=task_penalty)))
    )
    rungs.append(
        Rung(
            Level.TASK_RELAXED,
            _without_feedforward(partial(penalise_task, rho=0.0, soften=True)),
        )
    )
    return tuple(rungs)


class CycleSolution(NamedTuple):
    """The outcome of a cycle's solves.

    Attributes:
        solution: The accepted solution (``x`` None if every attempt failed).
        level: How the cycle was solved.
        solves: QPs solved in the cycle (1 when the nominal QP was accepted).
    """

    solution: QPSolution
    level: Level
    solves: int


class FallbackLadder:
    """Solves the rungs of a ladder in order, each with a warm workspace of its own.

    A rung's QPs keep their structure from one cycle to the next, so a run of cycles at the
    same rung is warm-started like the nominal one.

    Args:
        rungs: The ladder, e.g. :func:`fallback_ladder`.
        solver: The backend.
    """

    def __init__(self, rungs: Sequence[Rung], solver: QPSolver) -> None:
        self.rungs = tuple(rungs)
        self._workspaces = [solver.workspace() for _ in self.rungs]

    def reset(self) -> None:
        """Forget every rung's warm start."""
        for workspace in self._workspaces:
            workspace.reset()

    def solve_cycle(
        self,
        problem: QuadraticProgram,
        nominal: Callable[[], QPSolution],
        feedforward: FloatArray | None = None,
    ) -> CycleSolution:
        """:meth:`solve` with the nominal QP solved by ``nominal()`` first.

        The interface the predictive controller calls, shared with the fast
        :class:`~predik.cycle.workspace.LadderWorkspace`, which calls ``nominal`` only when it
        needs the nominal solution.
        """
        return self.solve(problem, nominal(), feedforward)

    def solve(
        self,
        problem: QuadraticProgram,
        nominal: QPSolution,
        feedforward: FloatArray | None = None,
    ) -> CycleSolution:
        """The nominal solution if it was found, else the first rung solved, else FAULT.

        Each rung's QP is built only when the rung is reached. Iterations and solve times of
        the returned solution add up every solve of the cycle.
        """
        if nominal.found:
            level = Level.SOFT_TAIL if nominal.status == "soft" else Level.NOMINAL
            return CycleSolution(nominal, level, 1)
        solution, solves = nominal, 1
        iterations, solve_time = nominal.iterations, nominal.solve_time
        for rung, workspace in zip(self.rungs, self._workspaces, strict=True):
            solution = workspace.solve(rung.relax(problem, feedforward))
            solves += 1
            iterations += solution.iterations
            solve_time += solution.solve_time
            solution.iterations, solution.solve_time = iterations, solve_time
            if solution.found:
                return CycleSolution(solution, rung.level, solves)
        return CycleSolution(solution, Level.FAULT, solves)
