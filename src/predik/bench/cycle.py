"""Whole control cycles in closed loop, and a copy of the QP of some cycles for the solver study."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..collision.scene import CollisionScene
from ..controllers import PredictiveController
from ..cycle.distance import DistanceRows
from ..extras import robots_installed
from ..qp.problem import QuadraticProgram
from ..scenarios.builtin import get_builtin
from ..simulation import simulate
from ..timegrid import Tail
from ..validation import FloatArray


@dataclass
class CycleRun:
    """The timings of one closed-loop run and the QPs kept from it.

    Attributes:
        scenario: Scenario name.
        controller: Controller kind.
        order: k of the controller.
        tail: The predictive controller's tail (``"zero"``, ``"hold"`` or ``"viable"``);
            None for the other controllers, which have no grid.
        cycle_time: The whole ``step()`` of each cycle (build, solve, shift) [s], ``(N,)``.
        solve_time: The QP backend's share of each cycle [s], ``(N,)``.
        levels: :class:`~predik.controllers.base.Level` of each cycle, ``(N,)``.
        problems: Copies of the kept cycles' QPs.
        problem_cycles: Index of the cycle of each kept QP.
        problem_statuses: ``"optimal"`` for a kept QP of a nominal cycle, else ``"fallback"``.
        compiled: Whether the distance rows ran the compiled kernels (None without rows).
        asked: Per cycle, whether its distance rows asked the scene (the cycles near an
            obstacle; :attr:`~predik.cycle.distance.DistanceRows.asked`), ``(N,)``; None
            without distance rows.
    """

    scenario: str
    controller: str
    order: int
    tail: Tail | None
    cycle_time: FloatArray
    solve_time: FloatArray
    levels: np.ndarray
    problems: list[QuadraticProgram] = field(default_factory=list)
    problem_cycles: list[int] = field(default_factory=list)
    problem_statuses: list[str] = field(default_factory=list)
    compiled: bool | None = None
    asked: np.ndarray | None = None


def numpy_scene(scene: CollisionScene) -> CollisionScene:
    """``scene`` without compiled code: its pairs by NumPy, URDF bodies with NumPy frames."""
    bodies = scene.bodies
    if robots_installed():  # URDF bodies exist only with Pinocchio
        from ..collision.urdf import UrdfBodies

        if isinstance(bodies, UrdfBodies):
            bodies = UrdfBodies(bodies.robot, bodies.srdf, bodies.shapes, compiled=False)
    return replace(scene, bodies=bodies, compiled=False)


def summary(times: FloatArray) -> dict[str, float]:
    """Median, 99th percentile and largest of ``times`` [s]."""
    return {
        "median": float(np.median(times)),
        "p99": float(np.percentile(times, 99)),
        "max": float(times.max()),
    }


def run_cycle(
    order: int,
    keep_every: int = 0,
    scenario: str = "paper-planar4",
    controller: str = "predictive",
    tail: Tail | None = None,
    compiled: bool = True,
) -> CycleRun:
    """Closed loop of the whole task (``predik.simulate``, which times every ``step()``).

    Keeps a copy of the QP of every ``keep_every``-th cycle of a predictive controller (none
    for ``keep_every = 0`` or another controller). The plant is the integrator chain of the
    controller's order (1 for pink, whatever the requested order). ``tail`` replaces the
    tail of the scenario's predictive grid (None: the scenario's own). ``compiled=False``
    puts the scenario's collision scene on its NumPy path (the reference of the kernels).
    """
    sc = get_builtin(scenario)
    if not compiled and sc.collision is not None:
        sc = replace(sc, collision=replace(sc.collision, scene=numpy_scene(sc.collision.scene)))
    if tail is not None:
        grid = replace(sc.predictive.grid, tail=tail)
        sc = replace(sc, predictive=replace(sc.predictive, grid=grid))
    ctrl = sc.make_controller(controller, order)
    predictive = ctrl if isinstance(ctrl, PredictiveController) else None
    kept: list[tuple[int, QuadraticProgram]] = []

    def keep(done: int, total: int) -> None:
        # Called after cycle done - 1: step() left that cycle's QP in the controller's problem.
        # simulate() calls once more at the end: the last cycle is not kept twice.
        repeated = bool(kept) and kept[-1][0] == done - 1
        problem = None if predictive is None else predictive.problem
        if problem is not None and done % keep_every == 0 and not repeated:
            kept.append((done - 1, problem.copy()))

    keeping = bool(keep_every) and predictive is not None
    rows = [] if predictive is None else predictive.builder.cycle_rows
    distance_rows = next((term for term in rows if isinstance(term, DistanceRows)), None)
    asked: list[bool] = []

    def watch(done: int, total: int) -> None:
        # Every cycle (progress_every = 1), after its step(), outside its timed part.
        if keeping:
            keep(done, total)
        if distance_rows is not None and len(asked) < done:
            asked.append(distance_rows.asked)

    watching = keeping or distance_rows is not None
    result = simulate(
        ctrl,
        sc.initial_state(ctrl.order),
        scenario=sc.name,
        progress=watch if watching else None,
        progress_every=1 if distance_rows is not None else keep_every or 1,
    )
    log = result.log
    levels = np.asarray(log.level, dtype=int)
    return CycleRun(
        sc.name,
        controller,
        ctrl.order,
        None if predictive is None else predictive.config.grid.tail,
        log.cycle_time,
        log.solve_time,
        levels,
        problems=[problem for _, problem in kept],
        problem_cycles=[cycle for cycle, _ in kept],
        # NOMINAL cycles are the ones DAQP solved "optimal" with every hard row.
        problem_statuses=["optimal" if levels[c] == 0 else "fallback" for c, _ in kept],
        compiled=None if distance_rows is None else distance_rows.compiled,
        asked=None if distance_rows is None else np.array(asked, dtype=bool),
    )
