"""The fast fallback ladder (LadderWorkspace) against its definition (FallbackLadder).

The fast ladder writes each rung's QP in place and skips the solves whose outcome the nested
rungs imply (predik.cycle.workspace). Checked here, on the Panda cases of predik.bench.ladder
(every level of the ladder):

- over whole closed-loop runs, the same level at every cycle and the same commands (1e-7
  relative, DAQP's warm-start spread) as the plain ladder, which builds every rung from its
  definition and tries them in order;
- the rungs it skipped are infeasible, by an independent solver: HiGHS (scipy's linprog) finds
  no point meeting their hard rows, and a point meeting those of the accepted level;
- its in-place rung QPs equal the definitions (scale_task, penalise_task) at a cycle;
- a warm DAQP workspace after an infeasible QP solves the next QP as DAQP from scratch does.
"""

from __future__ import annotations

from dataclasses import replace

import daqp
import numpy as np
import pytest
from scipy.optimize import linprog

from predik.controllers.predictive import PredictiveController
from predik.cycle import Level, penalise_task, scale_task
from predik.cycle.workspace import LadderWorkspace
from predik.qp import QuadraticProgram
from predik.qp.solvers import make_solver
from predik.simulation.plant import IntegratorPlant

pytest.importorskip("pinocchio")

from predik.bench import ladder as bench_ladder

pytestmark = [pytest.mark.slow, pytest.mark.robots]


def hard_feasible(problem: QuadraticProgram) -> bool:
    """Whether a point meets the hard rows and the box of ``problem`` (HiGHS, zero objective).

    The rows are scaled to unit norm first, so that HiGHS's absolute tolerance (1e-7) means
    the same for every row.
    """
    nv, n_eq = problem.n_variables, problem.n_eq
    A, lower, upper = problem.A, problem.lower, problem.upper
    norms = np.maximum(np.linalg.norm(A, axis=1), 1e-12)
    hard = ~problem.soft
    hard[:n_eq] = False  # the equality rows go to A_eq
    rows = np.flatnonzero(hard)
    G, lo, hi = A[rows] / norms[rows, None], lower[rows] / norms[rows], upper[rows] / norms[rows]
    A_ub = np.vstack((G[np.isfinite(hi)], -G[np.isfinite(lo)]))
    b_ub = np.concatenate((hi[np.isfinite(hi)], -lo[np.isfinite(lo)]))
    eq = np.arange(n_eq)
    bounds = [
        (None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
        for a, b in zip(problem.lb, problem.ub, strict=True)
    ]
    result = linprog(
        np.zeros(nv),
        A_ub=A_ub if A_ub.size else None,
        b_ub=b_ub if b_ub.size else None,
        A_eq=A[eq] / norms[eq, None] if n_eq else None,
        b_eq=upper[eq] / norms[eq] if n_eq else None,
        bounds=bounds,
        method="highs",
    )
    assert result.status in (0, 2), result.message  # solved, or proven infeasible
    return bool(result.status == 0)


def rung_problems(
    controller: PredictiveController, problem: QuadraticProgram, feedforward: np.ndarray
) -> list[QuadraticProgram]:
    """The cycle's QP and its rungs, in the ladder's order, from their definitions."""
    config = controller.config
    durations, weights = config.grid.control_durations, config.scaling_weights
    return [
        problem,
        scale_task(problem, feedforward, durations, weights),
        scale_task(problem, feedforward, durations, weights.in_soft_state(), soften=True),
        penalise_task(problem, config.task_penalty),
        penalise_task(problem, 0.0, soften=True),
    ]


def compare_runs(case: str, cycles: int, task_scaling: bool = True) -> dict[Level, list[int]]:
    """Run the fast and the plain ladder side by side; the cycles of each level (fast)."""
    fast, xi = bench_ladder.make_case(case)
    if not task_scaling:
        fast = PredictiveController(
            fast.task, fast.bounds, replace(fast.config, task_scaling=False)
        )
        fast.reset(xi)
    assert isinstance(fast.ladder, LadderWorkspace)
    plain = PredictiveController(fast.task, fast.bounds, replace(fast.config, workspace=False))
    plain.reset(xi)
    n, k, T = fast.n_joints, fast.order, fast.sample_time
    stuck = not case.startswith("fast-circle")
    if stuck:
        xi = bench_ladder.stuck_state(fast, xi, case)
    plant = IntegratorPlant(k, n, T)
    levels: dict[Level, list[int]] = {}
    worst, scale = 0.0, 1.0
    solves = np.zeros(2, dtype=int)  # fast, plain
    for i in range(cycles):
        got, reference = fast.step(xi, i * T), plain.step(xi, i * T)
        assert got.level == reference.level, (i, got.level, reference.level)
        solves += np.array([got.solves, reference.solves])
        worst = max(worst, float(np.abs(got.command - reference.command).max()))
        scale = max(scale, float(np.abs(reference.command).max()))
        levels.setdefault(got.level, []).append(i)
        if not stuck:
            xi = plant.advance(xi, got.command)
    # 1e-7 relative to the largest command of the run [rad/s²]: DAQP meets rows to 1e-6, and
    # its warm and cold starts end within that of each other. The plain ladder on the
    # in-place runner (the controller before the fast ladder) differs from the plain
    # controller as much: 1.3e-8 relative at a scaled cycle of fast-circle, both ladders.
    assert worst <= 1e-7 * scale, (worst, scale)
    assert Level.FAULT not in levels
    # More solves than the definition only where a stretch ends (its level tried first).
    assert solves[0] < solves[1], solves
    return levels


@pytest.mark.parametrize("case", ["fast-circle", "fast-circle-viable"])
def test_fast_ladder_equals_the_definition_at_every_level(case: str) -> None:
    levels = compare_runs(case, bench_ladder.CYCLES[case])
    # Every level is compared over a stretch (fast-circle: 27 soft-state cycles, measured).
    for level in (Level.NOMINAL, Level.SCALED, Level.SOFT_STATE, Level.TASK_RELAXED):
        assert len(levels[level]) > 20, (level, {lv: len(c) for lv, c in levels.items()})


@pytest.mark.parametrize("case", ["off-path", "beyond-bound"])
def test_fast_ladder_equals_the_definition_on_a_stuck_arm(case: str) -> None:
    """The penalised task (off the path) and the last rung (beyond a bound), every cycle."""
    levels = compare_runs(case, 60)
    assert len(levels[Level.TASK_RELAXED]) == 60


def test_fast_ladder_without_task_scaling_equals_the_definition() -> None:
    levels = compare_runs("fast-circle-viable", 1000, task_scaling=False)
    assert len(levels.get(Level.SOFT_STATE, [])) > 10
    assert len(levels.get(Level.TASK_RELAXED, [])) > 30


def test_skipped_rungs_are_infeasible_by_an_independent_solver() -> None:
    """At sampled cycles of each level: HiGHS finds the rungs before it infeasible (the ones
    the fast ladder did not solve included) and its own rung feasible; and the fast ladder
    solved fewer QPs than the rungs up to its level."""
    controller, xi = bench_ladder.make_case("fast-circle")
    ladder = controller.ladder
    assert isinstance(ladder, LadderWorkspace)
    kept: list[tuple[QuadraticProgram, np.ndarray]] = []
    solve_cycle = ladder.solve_cycle

    def keeping(problem, nominal, feedforward):  # type: ignore[no-untyped-def]
        kept.append((problem.copy(), feedforward.copy()))
        return solve_cycle(problem, nominal, feedforward)

    ladder.solve_cycle = keeping  # type: ignore[method-assign]
    plant = IntegratorPlant(2, controller.n_joints, controller.sample_time)
    # rung index of each level's first try in the definition: nominal 0, scaled 1, ...
    position = {Level.NOMINAL: 0, Level.SCALED: 1, Level.SOFT_STATE: 2, Level.TASK_RELAXED: 3}
    checked: dict[Level, int] = {}
    for i in range(1400):
        result = controller.step(xi, i * controller.sample_time)
        xi = plant.advance(xi, result.command)
        level = Level.NOMINAL if result.level == Level.SOFT_TAIL else result.level
        # Every 15th cycle, and every soft-state one (a short stretch).
        if level not in position or (i % 15 and level != Level.SOFT_STATE):
            continue
        problem, feedforward = kept[-1]
        rungs = rung_problems(controller, problem, feedforward)
        top = position[level]
        for before in rungs[:top]:
            assert not hard_feasible(before), (i, level)
        assert hard_feasible(rungs[top]), (i, level)
        if top >= 2:  # soft_state and task_relaxed: fewer solves than rungs tried in order
            assert result.solves < top + 1, (i, level, result.solves)
        checked[level] = checked.get(level, 0) + 1
    assert all(checked.get(level, 0) >= 3 for level in position), checked


def test_in_place_rungs_equal_their_definitions() -> None:
    controller, xi = bench_ladder.make_case("fast-circle")
    ladder = controller.ladder
    assert isinstance(ladder, LadderWorkspace)
    plant = IntegratorPlant(2, controller.n_joints, controller.sample_time)
    for i in range(150):  # into the scaled stretch: a QP with a feed-forward of its own
        result = controller.step(xi, i * controller.sample_time)
        xi = plant.advance(xi, result.command)
    built = controller.runner.write(xi.reshape(controller.n_joints, 2), 0.15, 1.0)
    assert built is not None
    expected = rung_problems(controller, built.problem, built.feedforward)[1:]
    for rung, definition in zip(ladder.rungs, expected, strict=True):
        rung.write(built.feedforward)
        got = rung.problem
        assert got.n_eq == definition.n_eq
        np.testing.assert_array_equal(got.soft, definition.soft)
        for name in ("H", "g", "A", "lower", "upper", "lb", "ub"):
            a, b = getattr(got, name), getattr(definition, name)
            finite = np.isfinite(b)
            np.testing.assert_array_equal(np.isfinite(a), finite, err_msg=name)
            scale = max(1.0, float(np.abs(b[finite]).max(initial=0.0)))
            np.testing.assert_allclose(
                a[finite], b[finite], rtol=0, atol=1e-12 * scale, err_msg=name
            )


def cold_daqp(problem: QuadraticProgram) -> tuple[np.ndarray, int]:
    """DAQP from scratch on the QP as given (H passed, no LDP form of ours)."""
    nv, n_eq = problem.n_variables, problem.n_eq
    big = 1e30
    upper = np.clip(np.concatenate((problem.ub, problem.upper)), -big, big)
    lower = np.clip(np.concatenate((problem.lb, problem.lower)), -big, big)
    sense = np.zeros(upper.size, dtype=np.int32)
    sense[nv : nv + n_eq] = 5
    x, _, flag, _ = daqp.solve(problem.H, problem.g, problem.A, upper, lower, sense)
    return np.asarray(x), int(flag)


def test_workspace_after_an_infeasible_qp_solves_as_from_scratch() -> None:
    """Feasible, infeasible (the box excludes the equality's solutions), feasible again."""
    rng = np.random.default_rng(3)
    nv, n_eq, n_in = 8, 2, 6
    X = rng.standard_normal((nv, nv))
    H = X @ X.T + nv * np.eye(nv)
    A = rng.standard_normal((n_eq + n_in, nv))

    def qp(rhs: float, box: float) -> QuadraticProgram:
        lower = np.concatenate((np.full(n_eq, rhs), np.full(n_in, -1.0)))
        upper = np.concatenate((np.full(n_eq, rhs), np.full(n_in, 1.0)))
        g = rng.standard_normal(nv)
        return QuadraticProgram(H, g, A, lower, upper, np.full(nv, -box), np.full(nv, box), n_eq)

    workspace = make_solver("daqp").workspace()
    sequence = [qp(0.1, 1.0), qp(50.0, 0.1), qp(50.0, 0.1), qp(0.2, 1.0), qp(-0.1, 2.0)]
    for problem in sequence:
        got = workspace.solve(problem, changed_rows=n_eq + n_in)
        x, flag = cold_daqp(problem)
        if flag == -1:
            assert got.status == "infeasible"
            continue
        assert flag == 1
        assert got.x is not None
        np.testing.assert_allclose(got.x, x, rtol=0, atol=1e-9)
    assert [workspace.solve(p).found for p in sequence] == [True, False, False, True, True]


def test_level_table_and_streaks() -> None:
    run = bench_ladder.run_cycles("beyond-bound", 12)
    assert (run.levels == Level.TASK_RELAXED).all()
    # The first cycle tries every rung; then the chain's top (infeasible: so is the chain), the
    # penalised task (infeasible) and every bound soft.
    assert run.solves[0] == 5
    assert (run.solves[1:] == 3).all()
    (row,) = bench_ladder.level_table(run)
    assert row["level"] == "task_relaxed"
    assert row["cycles"] == 12
    times = row["cycle_time_s"]
    assert times["median"] <= times["p99"] <= times["max"]
    off = bench_ladder.run_cycles("off-path", 12)
    assert (off.levels == Level.TASK_RELAXED).all()
    # Every rung up to the penalised task first; then the soft-state QP's task rows and box
    # (infeasible: the chain is) and the penalised task.
    assert off.solves[0] == 4
    assert (off.solves[1:] == 2).all()
    levels = np.array([0] * 50 + [4] * 30 + [0] * 300 + [2] * 45)
    assert bench_ladder.streaks(levels) == {"nominal": (85, 285), "soft_state": (385, 425)}


def test_ladder_workspace_refuses_what_it_cannot_relax() -> None:
    from predik.exceptions import InvalidInputError

    controller, _ = bench_ladder.make_case("beyond-bound")
    runner, ladder = controller.runner, controller.ladder
    assert isinstance(ladder, LadderWorkspace)
    solver = make_solver("daqp")
    with pytest.raises(InvalidInputError, match="task scaling needs the durations"):
        LadderWorkspace(runner, solver, 1e4, task_scaling=True)  # type: ignore[arg-type]
    other = runner.problem.copy()
    feedforward = np.zeros((controller.model.grid.n_control, controller.task.dim))
    with pytest.raises(InvalidInputError, match="relaxes the QP of its CycleWorkspace"):
        ladder.solve_cycle(other, runner.solve, feedforward)
    with pytest.raises(InvalidInputError, match="use FallbackLadder for any other QP"):
        ladder.solve_cycle(runner.problem, runner.solve, None)
    with pytest.raises(InvalidInputError, match="unknown ladder case 'circle'; cases: fast-"):
        bench_ladder.make_case("circle")
