"""Property-based robustness over random scenarios (hypothesis, derandomised).

Random planar arms (3-8 links, random lengths), random bounds around a random configuration,
circles and lines that stay inside or leave the workspace, timing laws from slow (5 s) to far
too fast (0.05 s), k = 1 and 2, each run for 0.1 s of simulated time through the public API.

Asserted for every example (what the code guarantees):
- nothing but :class:`PredikError` escapes, and invalid input (a reference that leaves the
  workspace, an initial configuration off the start or outside its bounds, a state of the
  wrong shape) raises it;
- the applied command lies in its box exactly (it is clipped after the solve);
- after every cycle solved with the in-horizon state rows hard (NOMINAL, SOFT_TAIL, SCALED) the
  state at the next sample lies in its bounds to DAQP's primal tolerance 1e-6 (the first
  prediction instant is τ_1 = T, so the next sample is a hard row);
- the levels are logged and counted: the metrics' counts equal the logged levels;
- where the hard QP was feasible the task error meets ``TASK_TOLERANCE[k]``, and where it was
  not the cycle is flagged: the error (against the task clock) stays within the tolerance up to
  the first cycle not solved as NOMINAL or SOFT_TAIL, so a run with only such cycles meets it
  throughout. k = 2: 1e-3 m. k = 1: 2e-3 m, since the end-point rule of (32) is first order
  in T (docs/design.md, "Drift of the linearised task"; 1.0e-3 m on nominal cycles of the
  15 m/s circle). After SCALED cycles k = 1 can exceed it (2.4e-3 m on a 30 m/s line), which
  is why the bound stops there.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from predik import (
    CartesianReference,
    Circle,
    JointBounds,
    Level,
    Line,
    PlanarArm,
    PositionTask,
    PredictiveConfig,
    PredictiveController,
    PredikError,
    Quintic,
    TimeGrid,
    Trapezoidal,
    WorkspaceError,
    paper_cost,
    simulate,
)
from predik.exceptions import InvalidInputError
from predik.robots.initial import closest_configuration

T = 1e-3
SIMULATED = 0.1  # [s] per example
STATE_TOLERANCE = 1e-6  # DAQP primal_tol on the hard rows
TASK_TOLERANCE = {1: 2e-3, 2: 1e-3}  # [m], see the module docstring
HARD_STATE_LEVELS = (Level.NOMINAL, Level.SOFT_TAIL, Level.SCALED)
TASK_HARD_LEVELS = (Level.NOMINAL, Level.SOFT_TAIL)  # the hard QP was feasible
SETTINGS = settings(
    derandomize=True,
    max_examples=100,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


RUNS: list[int] = []  # orders of the examples that ran (not refused)
LEVELS: Counter[str] = Counter()  # cycles per level over those runs (for docs/robustness.md)
CLEAN_ERRORS: list[float] = []  # task error before the first flagged cycle, per run [m]


@dataclass
class Scenario:
    arm: PlanarArm
    bounds: JointBounds
    task: PositionTask
    q_seed: np.ndarray  # a configuration on the start of the path, inside the bounds
    order: int
    outside: bool  # drawn to leave the reachable annulus (others may leave it too)


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    n = draw(st.integers(3, 8))
    unit = st.floats(0.0, 1.0)
    lengths = np.array([0.3 + 0.9 * draw(unit) for _ in range(n)])
    arm = PlanarArm(lengths)
    q_seed = np.array([draw(st.floats(-2.5, 2.5)) for _ in range(n)])
    below = np.array([0.1 + 1.5 * draw(unit) for _ in range(n)])
    above = np.array([0.1 + 1.5 * draw(unit) for _ in range(n)])
    bounds = JointBounds.symmetric(
        q_seed - below,
        q_seed + above,
        velocity=0.5 + 4.5 * draw(unit),
        acceleration=5.0 + 195.0 * draw(unit),
    )
    start = arm.position(q_seed)
    reach = arm.reach()
    outside = draw(st.booleans())
    angle = 2.0 * np.pi * draw(unit)
    if draw(st.booleans()):
        # Circle through the start; a radius above the reach always leaves the workspace.
        radius = (0.05 + 0.2 * draw(unit)) * reach if not outside else (1.1 + draw(unit)) * reach
        center = start - radius * np.array([np.cos(angle), np.sin(angle)])
        path = Circle(center, radius, start_angle=angle, turns=draw(st.sampled_from([1, -1])))
    else:
        if outside:
            length = (2.5 + draw(unit)) * reach
        else:  # toward the base, at most 45 % of the way
            length = (0.05 + 0.4 * draw(unit)) * float(np.linalg.norm(start))
            angle = float(np.arctan2(-start[1], -start[0])) + draw(unit) - 0.5
        path = Line(start, start + length * np.array([np.cos(angle), np.sin(angle)]))
    duration = float(np.exp(np.log(0.05) + (np.log(5.0) - np.log(0.05)) * draw(unit)))
    if draw(st.booleans()):
        timing = Trapezoidal(duration, duration * (0.05 + 0.45 * draw(unit)))
    else:
        timing = Quintic(duration)
    task = PositionTask(arm, CartesianReference(path, timing))
    return Scenario(arm, bounds, task, q_seed, draw(st.sampled_from([1, 2])), outside)


def controller(s: Scenario) -> PredictiveController:
    config = PredictiveConfig(order=s.order, grid=TimeGrid.table1(T), cost=paper_cost(5e-3))
    return PredictiveController(s.task, s.bounds, config)


def leaves_workspace(s: Scenario) -> bool:
    """The reference leaves the annulus inner_reach <= ‖x‖ <= reach (relative slack 1e-9)."""
    lengths = s.arm.link_lengths
    reach, inner = lengths.sum(), max(0.0, 2.0 * lengths.max() - lengths.sum())
    radius = np.linalg.norm(s.task.reference.sample(2001), axis=1)
    return bool((radius > reach * (1 + 1e-9)).any() or (radius < inner - 1e-9 * reach).any())


def state(q: np.ndarray, order: int) -> np.ndarray:
    xi = np.zeros(q.size * order)
    xi[::order] = q
    return xi


@SETTINGS
@given(s=scenarios())
def test_random_scenarios_keep_bounds_and_flag_deviations(s: Scenario) -> None:
    # A valid initial configuration: the one on the start closest to the seed.
    q0 = closest_configuration(s.arm, s.arm.position(s.q_seed), s.bounds, reference=s.q_seed)
    if leaves_workspace(s):  # invalid input: refused before the first cycle
        with pytest.raises(WorkspaceError, match="leaves the workspace"):
            simulate(controller(s), state(q0, s.order), SIMULATED)
        return
    RUNS.append(s.order)
    try:
        result = simulate(controller(s), state(q0, s.order), SIMULATED)
    except PredikError:  # allowed, but with these inputs it should not happen
        pytest.fail("a valid scenario raised PredikError")
    log, metrics, k = result.log, result.metrics, s.order
    assert log.cycles_done == round(SIMULATED / T)
    assert np.isfinite(log.command).all()
    assert np.isfinite(log.state).all()
    # The command box, exactly.
    lo, hi = s.bounds.of(k)
    assert (log.command >= lo).all()
    assert (log.command <= hi).all()
    # The state bounds after every cycle solved with hard in-horizon rows.
    hard = np.isin(log.level, HARD_STATE_LEVELS)
    for d in range(k):
        lo, hi = s.bounds.of(d)
        after = log.state[1:, :, d][hard]
        assert (after >= lo - STATE_TOLERANCE).all()
        assert (after <= hi + STATE_TOLERANCE).all()
    # Levels logged and counted.
    for level in Level:
        assert metrics["levels"][level.name.lower()] == np.count_nonzero(log.level == level)
    assert metrics["fallback_cycles"] == np.count_nonzero(log.level > Level.NOMINAL)
    # The task error meets the tolerance until the first flagged cycle.
    error, _ = s.task.error_norms(log.positions, log.task_time)
    flagged = np.flatnonzero(~np.isin(log.level, TASK_HARD_LEVELS))
    clean = log.cycles_done if flagged.size == 0 else int(flagged[0])
    assert error[: clean + 1].max() <= TASK_TOLERANCE[k]
    if flagged.size == 0:
        assert error.max() <= TASK_TOLERANCE[k]
    assert 0.0 <= metrics["time_scaling"]["min"] <= 1.0
    LEVELS.update({name: count for name, count in metrics["levels"].items() if count})
    CLEAN_ERRORS.append(float(error[: clean + 1].max()))


@SETTINGS
@given(s=scenarios(), offset=st.floats(0.05, 1.0), joint=st.integers(0, 2))
def test_invalid_initial_states_raise_predik_errors(s: Scenario, offset: float, joint: int) -> None:
    assume(not leaves_workspace(s))  # that is refused first (tested above)
    c = controller(s)
    # Off the start of the path (inside the bounds): WorkspaceError naming the miss.
    q_off = s.q_seed.copy()
    q_off[-1] = np.clip(q_off[-1] + offset, s.bounds.position_min[-1], s.bounds.position_max[-1])
    miss = np.linalg.norm(s.arm.position(q_off) - s.arm.position(s.q_seed))
    if miss > 1e-3:
        with pytest.raises(WorkspaceError, match="misses the task's start"):
            simulate(c, state(q_off, s.order), SIMULATED)
    # Outside the position bounds: InvalidInputError naming the joint.
    q_out = s.q_seed.copy()
    q_out[joint] = s.bounds.position_max[joint] + offset
    with pytest.raises(InvalidInputError, match=f"initial position of joint {joint + 1}"):
        simulate(c, state(q_out, s.order), SIMULATED)
    # A velocity beyond its bound (k = 2).
    if s.order == 2:
        xi = state(s.q_seed, 2)
        xi[2 * joint + 1] = s.bounds.velocity_max[joint] + offset
        with pytest.raises(InvalidInputError, match=f"initial velocity of joint {joint + 1}"):
            simulate(c, xi, SIMULATED)
    # The wrong shape.
    with pytest.raises(InvalidInputError, match="initial state"):
        simulate(c, np.zeros(s.q_seed.size * s.order + 1), SIMULATED)


def test_enough_examples_ran() -> None:
    """Most examples must reach the closed loop, not be refused (runs after the test above)."""
    if not RUNS:
        pytest.skip("run together with test_random_scenarios_keep_bounds_and_flag_deviations")
    assert len(RUNS) >= 30
    assert set(RUNS) == {1, 2}
