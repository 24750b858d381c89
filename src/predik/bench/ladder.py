"""The fallback ladder's cycles on a 7-joint arm, level by level.

Four cases on the Franka Panda of example-robot-data (needs the ``[robots]`` extra), each
built to spend long stretches at the fallback levels (:class:`~predik.cycle.ladder.Level`):

- ``fast-circle``: ``panda-circle``'s circle (r = 0.15 m, orientation fixed) in 0.8 s instead
  of 4 s (peak 1.6 m/s instead of 0.27), on Table 1's grid with the zero tail, what a scenario
  file gets by default (70 variables, 60 task rows, 350 bound rows). In closed loop it runs
  nominal, then scaled, soft_state and task_relaxed cycles (the penalised task, bounds hard).
- ``fast-circle-viable``: the same task on ``panda-circle``'s own grid (4 input steps, the
  viable tail: 28 variables).
- ``off-path``: ``panda-circle`` on Table 1's grid, its arm stuck at rest with joint 1
  measured 0.02 rad off its start (the hand about 6 mm off the path): the task's feedback
  asks more than the acceleration bounds allow, every cycle is task_relaxed with the bounds
  hard (the penalised task), from the first cycle on.
- ``beyond-bound``: the same, with joint 4 measured 0.02 rad beyond its upper bound instead:
  every cycle is the ladder's last rung (task_relaxed with every bound soft and no task
  term), the only one that leads a state outside a bound back.

:func:`level_table` gives per case and level the cycles, the median, p99 and largest whole
cycle time (``step()``, wall clock) and the median number of QP solves.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers.predictive import PredictiveConfig, PredictiveController
from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..simulation.plant import IntegratorPlant
from ..timegrid import TimeGrid
from ..validation import FloatArray

CASES = ("fast-circle", "fast-circle-viable", "off-path", "beyond-bound")
"""The cases of :func:`run_case`."""

FAST_CIRCLE_DURATION = 0.8  # [s], panda-circle's 4 s
FAST_CIRCLE_ACCELERATION_TIME = 0.2  # [s]
CYCLES = {"fast-circle": 1500, "fast-circle-viable": 1500, "off-path": 300, "beyond-bound": 300}
"""Closed-loop cycles of each case (the fast circle's task clock ends after about 1.3 s)."""

BEYOND = 0.02
"""How far beyond its upper bound joint 4 is measured in ``beyond-bound`` [rad]."""

OFF_PATH = 0.02
"""How far off its start joint 1 is measured in ``off-path`` [rad]."""


@dataclass
class LevelRun:
    """One run of a case.

    Attributes:
        case: The case's name (:data:`CASES`).
        variables: Variables of the cycle's nominal QP.
        levels: Level of each cycle, ``(N,)``.
        cycle_time: Whole ``step()`` of each cycle [s], ``(N,)``.
        solves: QP solves of each cycle, ``(N,)``.
    """

    case: str
    variables: int
    levels: np.ndarray
    cycle_time: FloatArray
    solves: np.ndarray


def make_case(case: str) -> tuple[PredictiveController, FloatArray]:
    """The controller of ``case`` (reset) and the state ξ0 it starts from, ``(n k,)``.

    Raises:
        InvalidInputError: ``case`` is not one of :data:`CASES`.
        ScenarioError: The ``[robots]`` extra (Pinocchio, example-robot-data) is not
            installed.
    """
    if case not in CASES:
        raise InvalidInputError(f"unknown ladder case {case!r}; cases: {', '.join(CASES)}")
    from ..scenarios.builtin import get_builtin
    from ..tasks.pose import PoseTask
    from ..tasks.reference import CartesianReference
    from ..tasks.timing import Trapezoidal

    scenario = get_builtin("panda-circle")
    task = scenario.task
    if case.startswith("fast-circle"):
        if not isinstance(task, PoseTask):
            raise TypeError(f"panda-circle's task is a {type(task).__name__}, not a PoseTask")
        timing = Trapezoidal(FAST_CIRCLE_DURATION, FAST_CIRCLE_ACCELERATION_TIME)
        reference = CartesianReference(task.position.path, timing)
        task = PoseTask(task.robot, reference, task.orientation)
    grid = (
        scenario.predictive.grid
        if case == "fast-circle-viable"
        else TimeGrid.table1(scenario.sample_time)
    )
    config = PredictiveConfig.from_tuning(scenario.tuning, order=2, grid=grid)
    controller = PredictiveController(task, scenario.bounds, config)
    xi0 = scenario.initial_state(2)
    controller.reset(xi0)
    return controller, xi0


def run_cycles(case: str, cycles: int | None = None) -> LevelRun:
    """Run ``cycles`` cycles of ``case`` (default :data:`CYCLES`), timing each ``step()``.

    The fast circles run in closed loop on the integrator plant; ``off-path`` and
    ``beyond-bound`` step from the same measured state every cycle (the arm does not move).
    """
    controller, xi = make_case(case)
    total = CYCLES[case] if cycles is None else cycles
    n, k, T = controller.n_joints, controller.order, controller.sample_time
    levels = np.zeros(total, dtype=int)
    solves = np.zeros(total, dtype=int)
    times = np.zeros(total)
    stuck = not case.startswith("fast-circle")
    if stuck:
        xi = stuck_state(controller, xi, case)
    plant = IntegratorPlant(k, n, T)
    for i in range(total):
        start = time.perf_counter()
        result = controller.step(xi, i * T)
        times[i] = time.perf_counter() - start
        levels[i], solves[i] = int(result.level), result.solves
        if not stuck:
            xi = plant.advance(xi, result.command)
    return LevelRun(case, controller.model.n_input, levels, times, solves)


def stuck_state(controller: PredictiveController, xi0: FloatArray, case: str) -> FloatArray:
    """The measured state of ``off-path`` or ``beyond-bound``: ξ0 with one joint moved."""
    state = xi0.reshape(controller.n_joints, controller.order).copy()
    if case == "off-path":
        state[0, 0] += OFF_PATH
    else:
        state[3, 0] = controller.bounds.of(0)[1][3] + BEYOND
    return state.ravel()


def level_table(run: LevelRun) -> list[dict[str, Any]]:
    """Per level reached in ``run``: cycles, median / p99 / max cycle time [s], median solves."""
    rows = []
    for level in Level:
        selected = run.levels == level
        if not selected.any():
            continue
        times = run.cycle_time[selected]
        rows.append(
            {
                "case": run.case,
                "variables": run.variables,
                "level": level.name.lower(),
                "cycles": int(selected.sum()),
                "cycle_time_s": {
                    "median": float(np.median(times)),
                    "p99": float(np.percentile(times, 99)),
                    "max": float(times.max()),
                },
                "solves_median": float(np.median(run.solves[selected])),
            }
        )
    return rows


def streaks(levels: np.ndarray, shortest: int = 40) -> dict[str, tuple[int, int]]:
    """Per level, the cycles ``[start, stop)`` inside its longest run of at least ``shortest``.

    The first 5 cycles of the run are left out (its first cycles warm up the new level's
    solver) and at most 200 are kept: the window of the instruction counts.
    """
    found: dict[str, tuple[int, int]] = {}
    edges = np.flatnonzero(np.diff(levels)) + 1
    starts = np.concatenate(([0], edges))
    stops = np.concatenate((edges, [levels.size]))
    for level in Level:
        runs = [(a, b) for a, b in zip(starts, stops, strict=True) if levels[a] == level]
        if not runs:
            continue
        a, b = max(runs, key=lambda r: r[1] - r[0])
        if b - a >= shortest:
            found[level.name.lower()] = (int(a) + 5, int(min(b, a + 205)))
    return found
