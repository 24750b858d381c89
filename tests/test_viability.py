"""The viable tail: rows that keep every joint able to brake to rest within its bounds."""

from __future__ import annotations

import runpy
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from predik import get_builtin, simulate
from predik.controllers.base import Level
from predik.exceptions import InvalidInputError
from predik.limits.bounds import JointBounds
from predik.limits.rows import stack_rows
from predik.limits.viability import braking_segments, viability_rows
from predik.model import PredictionModel
from predik.timegrid import TimeGrid


@pytest.mark.parametrize("segments", [1, 2, 4, 8])
def test_the_braking_distance_bound_lies_above_the_true_one(segments: int) -> None:
    """d̄(v) ≥ v²/(2A) on [0, v̄], equal at rest, (1 + 1/N) v̄²/(2A) at v̄ (closed forms)."""
    top, A = np.array([4.0]), np.array([100.0])
    c, e = braking_segments(top, A, segments)
    v = np.linspace(0.0, 4.0, 2001)
    d_bar = np.max(c[:, :, None] * v - e[:, :, None], axis=0)[0]
    assert (d_bar >= v**2 / (2 * A[0]) - 1e-15).all()
    assert d_bar[0] == 0.0
    assert d_bar[-1] == pytest.approx((1 + 1 / segments) * 16.0 / 200.0)
    # Convex and continuous: each slope is the speed at the top of its segment over A.
    np.testing.assert_allclose(c[:, 0], np.arange(1, segments + 1) * 4.0 / segments / 100.0)


def grid_and_bounds() -> tuple[PredictionModel, JointBounds]:
    grid = TimeGrid.table1(1e-3, tail="viable")
    bounds = JointBounds.symmetric(
        [-1.0, 0.0], [1.0, 2.0], velocity=[4.0, 2.0], acceleration=[100.0, 20.0]
    )
    return PredictionModel(2, 2, grid), bounds


def state_at(model: PredictionModel, xi0: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
    """q and q̇ at t ≤ b_c, step by step under constant accelerations (independent of L, F)."""
    n, ends = model.n_joints, model.grid.control_ends
    q, v = xi0.reshape(n, 2).T.copy()
    start = 0.0
    for end, a in zip(ends, u.reshape(-1, n), strict=True):
        h = min(end, t) - start
        if h <= 0.0:
            break
        q, v = q + v * h + 0.5 * a * h**2, v + a * h
        start = end
    return np.stack((q, v))


def test_rows_are_the_braking_condition_at_the_end_of_the_control_horizon() -> None:
    model, bounds = grid_and_bounds()
    rows = stack_rows(viability_rows(model, bounds), model.n_input, model.n_state + 2)
    assert rows.n_rows == 2 * 4 * 2  # N = 4 segments, two limits, two joints
    rng = np.random.default_rng(3)
    xi0 = np.array([0.2, 1.0, 1.5, -0.5])
    u = rng.uniform(-5.0, 5.0, model.n_input)
    q, v = state_at(model, xi0, u, model.grid.control_horizon)
    z = np.concatenate((xi0, np.zeros(2)))
    value = rows.G @ u + rows.M @ z  # one side of each row
    c_up, e_up = braking_segments(np.array([4.0, 2.0]), np.array([100.0, 20.0]), 4)
    expected_up = (q + c_up * v).ravel()  # rows: segment-major, joint within
    np.testing.assert_allclose(value[: expected_up.size], expected_up, atol=1e-9)
    np.testing.assert_allclose(rows.upper[: expected_up.size], (bounds.of(0)[1] + e_up).ravel())


def test_braking_at_the_bound_from_inside_the_rows_stays_inside_and_stops() -> None:
    """Invariance: random states satisfying the rows, braked at q̈ = −A (fine steps), stay
    inside the rows and stop inside the position bounds."""
    A, v_top, q_max = 20.0, 2.0, 1.0
    c, e = braking_segments(np.array([v_top]), np.array([A]), 4)
    c, e = c[:, 0], e[:, 0]
    rng = np.random.default_rng(0)
    inside = 0
    for _ in range(400):
        v = rng.uniform(0.0, v_top)
        q = rng.uniform(q_max - 0.3, q_max)
        if (q + c * v > q_max + e).any():
            continue
        inside += 1
        dt = 1e-4
        while v > 0.0:
            q, v = q + v * dt - 0.5 * A * dt**2, v - A * dt
            assert (q + c * max(v, 0.0) <= q_max + e + 1e-12).all()
        assert q <= q_max + 1e-12
    assert inside > 100


def test_k3_is_refused_with_a_clear_message() -> None:
    grid = TimeGrid.table1(1e-3, tail="viable")
    bounds = JointBounds.symmetric([-1.0], [1.0], velocity=1.0, acceleration=10.0, jerk=100.0)
    with pytest.raises(InvalidInputError, match="the viable tail supports k = 1 and 2"):
        viability_rows(PredictionModel(3, 1, grid), bounds)


def viable(scenario, **settings):
    grid = replace(scenario.predictive.grid, tail="viable")
    tuning = replace(scenario.tuning, **settings)
    predictive = replace(scenario.predictive, grid=grid, **settings)
    return replace(scenario, tuning=tuning, predictive=predictive)


@pytest.mark.slow
def test_paper_task_with_the_viable_tail_is_nominal_on_every_cycle() -> None:
    """paper-planar4, k = 2: 718 soft_tail cycles with the zero tail, none with the viable one;
    from every logged state braking at the bounds reaches rest inside the position bounds."""
    scenario = viable(get_builtin("paper-planar4"), solver_settings={"primal_tol": 1e-9})
    result = simulate(scenario.make_controller("predictive", 2), scenario.initial_state(2))
    m, log = result.metrics, result.log
    assert (log.level == Level.NOMINAL).all()
    assert m["task_error_max"] < 1e-6  # measured 1.4e-7 m
    assert m["violation"] == {"position": 0.0, "velocity": 0.0, "acceleration": 0.0}
    q, v = log.positions, log.state[:, :, 1]
    lo, hi = scenario.bounds.of(0)
    A = 100.0
    stop = q + np.sign(v) * v**2 / (2.0 * A)  # where each joint stops, braking at the bound
    assert (stop <= hi + 1e-9).all()
    assert (stop >= lo - 1e-9).all()


def braking_stops(log: Any, bounds: JointBounds) -> np.ndarray:
    """Where each joint comes to rest from each logged state, braking at its bound [rad]."""
    q, v = log.positions, log.state[:, :, 1]
    a_lo, a_hi = bounds.of(2)
    return q + np.where(v > 0.0, v**2 / (2.0 * np.abs(a_lo)), -(v**2) / (2.0 * a_hi))


@pytest.mark.slow
@pytest.mark.robots
@pytest.mark.parametrize(
    ("name", "table1"),
    [("panda-circle", False), ("panda-circle", True), ("ur5-line", False)],
    ids=["panda-circle", "panda-circle-table1", "ur5-line"],
)
def test_urdf_builtins_with_the_viable_tail_can_always_brake(name: str, table1: bool) -> None:
    """The viable tail is the URDF built-ins' default: every cycle nominal, no bound exceeded,
    and from every logged state braking at the bounds stops inside the position bounds. On
    Table 1's grid the panda's zero tail relaxed 611 cycles; the viable tail none."""
    pytest.importorskip("pinocchio")
    scenario = get_builtin(name)
    assert scenario.predictive.grid.tail == "viable"
    if table1:
        grid = TimeGrid.table1(scenario.sample_time)
        scenario = replace(scenario, predictive=replace(scenario.predictive, grid=grid))
    scenario = viable(scenario, solver_settings={"primal_tol": 1e-9})
    result = simulate(scenario.make_controller("predictive", 2), scenario.initial_state(2))
    m, log = result.metrics, result.log
    assert (log.level == Level.NOMINAL).all()
    assert m["violation"] == {"position": 0.0, "velocity": 0.0, "acceleration": 0.0}
    assert m["task_error_max"] < 1e-8  # measured 2.4e-9 m (panda, both grids), 2.3e-10 m (UR5)
    stop = braking_stops(log, scenario.bounds)
    lo, hi = scenario.bounds.of(0)
    assert (stop <= hi + 1e-9).all()
    assert (stop >= lo - 1e-9).all()


EXAMPLE = Path(__file__).parents[1] / "examples" / "viable_tail.py"


@pytest.mark.slow
def test_a_joint_driven_onto_its_limit_meets_it_without_ringing() -> None:
    """examples/viable_tail.py's 3-link arm, whose line pulls joint 1 onto its upper limit at
    about 2.2 s: with the viable tail (k = 2) the joint never passes the limit, does not ring
    (at most a few slow velocity reversals near it while the line still moves; measured 6 on
    Table 1's grid, 2 on the 4-step grid) and is still once the line is done. The local QP on
    the same task overshoots by 2.6 mrad and chatters on (measured 865 reversals): the measure
    does see ringing."""
    example = runpy.run_path(str(EXAMPLE), run_name="viable_tail_example")
    measure = example["limit_oscillation"]
    make = example["joint_limit_scenario"]
    grids = {
        "Table 1": TimeGrid.table1(1e-3, tail="viable"),
        "4-step": TimeGrid.growing(1e-3, 4, 8.0, tail="viable"),
    }
    for label, grid in grids.items():
        scenario = make(grid)
        result = simulate(scenario.make_controller("predictive", 2), scenario.initial_state(2), 4.0)
        o = measure(result)
        assert (result.log.level == Level.NOMINAL).all(), label
        assert result.metrics["violation"]["position"] == 0.0, label
        assert o["overshoot"] == 0.0, label
        assert o["arrival"] < 3.0, label  # it does reach the limit while the line moves
        assert o["reversals 0.005"] <= 10, label
        assert o["rest_speed"] < 1e-6, label
        # The 4-step grid rests on the limit; Table 1's 1.8 mrad short of it (measured).
        assert o["final_gap"] < (1e-9 if label == "4-step" else 2.5e-3), label
    scenario = make()
    local = measure(
        simulate(scenario.make_controller("local-qp", 2), scenario.initial_state(2), 4.0)
    )
    assert local["reversals 0.005"] > 100
    assert local["overshoot"] > 1e-3
