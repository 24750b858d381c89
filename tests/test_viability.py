"""The viable tail: rows that keep every joint able to brake to rest within its bounds."""

from __future__ import annotations

import runpy
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.linalg import expm

from predik import get_builtin, simulate
from predik.controllers.base import Level
from predik.exceptions import InvalidInputError
from predik.limits.bounds import JointBounds
from predik.limits.rows import stack_rows
from predik.limits.viability import (
    BRAKING_INSTANTS,
    braking_pole,
    braking_segments,
    viability_rows,
)
from predik.model import PredictionModel, braking_flow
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


def jerk_bounds() -> JointBounds:
    return JointBounds.symmetric(
        [-1.0, 0.0],
        [1.0, 2.0],
        velocity=[4.0, 2.0],
        acceleration=[100.0, 20.0],
        jerk=[1e5, 1e3],
    )


def closed_loop_brake(pole: float) -> np.ndarray:
    """The brake q⃛ = −p² q̇ − 2p q̈ as a 3×3 system matrix on (q, q̇, q̈)."""
    return np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -(pole**2), -2.0 * pole]])


def test_the_k3_brake_is_the_closed_loop_matrix_exponential() -> None:
    """braking_response against scipy.linalg.expm of the closed loop, and its rest position
    against expm at a long time; the jerk row is the feedback law applied to the state."""
    pole = np.array([7.0, 31.0])
    after = np.array([[0.0, 0.0], [0.01, 0.003], [0.2, 0.05], [1.5, 0.4], [np.inf, np.inf]])
    response = braking_flow(pole, after)
    for j, p in enumerate(pole):
        system = closed_loop_brake(p)
        gain = np.array([0.0, -(p**2), -2.0 * p])
        for i, t in enumerate(after[:, j]):
            flow = expm(system * (60.0 / p if np.isinf(t) else t))
            np.testing.assert_allclose(response[i, :3, :, j], flow, atol=1e-12)
            np.testing.assert_allclose(response[i, 3, :, j], gain @ flow, atol=1e-9)


def test_the_k3_pole_keeps_the_brake_within_the_acceleration_and_jerk_bounds() -> None:
    """From the top speed at rest acceleration the brake's |q̈| peaks at exactly A (fine-step
    simulation), and its initial jerk stays within J over the whole (q̇, q̈) box."""
    bounds = jerk_bounds()
    pole = braking_pole(bounds)
    v_top, A, J = np.array([4.0, 2.0]), np.array([100.0, 20.0]), np.array([1e5, 1e3])
    for j in range(2):
        x, h, peak = np.array([0.0, v_top[j], 0.0]), 1e-5, 0.0
        system = closed_loop_brake(pole[j])
        for _ in range(int(3.0 / pole[j] / h)):  # RK4: independent of the closed form
            k1 = system @ x
            k2 = system @ (x + 0.5 * h * k1)
            k3 = system @ (x + 0.5 * h * k2)
            k4 = system @ (x + h * k3)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            peak = max(peak, abs(x[2]))
        assert peak <= A[j] * (1 + 1e-6)
        corners = np.array([[v, a] for v in (-v_top[j], v_top[j]) for a in (-A[j], A[j])])
        initial_jerk = -(pole[j] ** 2) * corners[:, 0] - 2.0 * pole[j] * corners[:, 1]
        assert np.abs(initial_jerk).max() <= J[j] * (1 + 1e-12)
    # Joint 1 is acceleration-bound (e A / v̄), joint 2 jerk-bound.
    np.testing.assert_allclose(pole[0], np.e * 100.0 / 4.0)
    np.testing.assert_allclose(pole[1], (np.sqrt(20.0**2 + 1e3 * 2.0) - 20.0) / 2.0)


def test_k3_rows_bound_the_brake_from_the_predicted_state_at_the_end_of_the_horizon() -> None:
    """Each row's value G u + M z equals the brake evaluated from the state at b_c, which is
    simulated step by step under the constant jerks (independent of the model's L, F)."""
    grid = TimeGrid.table1(1e-3, tail="viable")
    model, bounds = PredictionModel(3, 2, grid), jerk_bounds()
    rows = stack_rows(viability_rows(model, bounds), model.n_input, 3 * 2 + 2)
    rng = np.random.default_rng(3)
    xi0, u = rng.normal(size=6), rng.normal(size=model.n_input)
    q, v, a = xi0.reshape(2, 3).T.copy()
    start = 0.0
    for end, jerk in zip(grid.control_ends, u.reshape(-1, 2), strict=True):
        h = end - start
        q, v, a = (
            q + v * h + a * h**2 / 2 + jerk * h**3 / 6,
            v + a * h + jerk * h**2 / 2,
            a + jerk * h,
        )
        start = end
    z = np.concatenate((xi0, np.zeros(2)))
    values = rows.G @ u + rows.M @ z
    pole = np.full(2, braking_pole(bounds).min())  # one brake for the arm: the slower pole
    b_c = grid.control_horizon
    expected = []
    for row in range(rows.n_rows):
        joint = int(np.flatnonzero(np.abs(rows.G[row, :2]) + np.abs(rows.M[row, :6:3]) > 0)[0])
        t = rows.time[row] - b_c
        d = rows.derivative[row]
        at_rest = d == 0 and np.isclose(t, 8.0 / pole[joint]) and rows.upper[row] == 1.0 + joint
        flow = expm(closed_loop_brake(pole[joint]) * (60.0 / pole[joint] if at_rest else t))
        state = flow @ np.array([q[joint], v[joint], a[joint]])
        gain = np.array([0.0, -(pole[joint] ** 2), -2.0 * pole[joint]])
        expected.append(gain @ state if d == 3 else state[d])
    # The rest rows and the last instant's position rows coincide to e^-8: compare loosely there.
    np.testing.assert_allclose(values, expected, rtol=1e-3, atol=1e-9)
    assert set(rows.derivative.tolist()) == {0, 1, 2, 3}
    assert (~rows.soft).all()  # hard: a plan that cannot brake within its bounds is no plan


def test_k3_the_brake_is_exact_enough_between_its_instants() -> None:
    """The bounds hold along the brake between the bounded instants: for random states inside
    the rows, a fine-step simulation of the brake exceeds no bound by more than 1 %."""
    bounds = jerk_bounds()
    pole = braking_pole(bounds)
    fractions = (np.arange(0, BRAKING_INSTANTS + 1) / BRAKING_INSTANTS) ** 2
    rng = np.random.default_rng(5)
    limits = [bounds.of(d) for d in range(4)]
    checked = 0
    for _ in range(400):
        j = int(rng.integers(2))
        x0 = np.array(
            [
                rng.uniform(limits[0][0][j], limits[0][1][j]),
                rng.uniform(-4, 4),
                rng.uniform(-100, 100),
            ]
        )
        sampled = (
            braking_flow(pole[[j]], np.concatenate((fractions * 8.0 / pole[j], [np.inf]))[:, None])[
                ..., 0
            ]
            @ x0
        )  # (m, 4)
        inside = all(
            (sampled[:, d] >= limits[d][0][j] - 1e-12).all()
            and (sampled[:, d] <= limits[d][1][j] + 1e-12).all()
            for d in range(4)
        )
        if not inside:
            continue
        checked += 1
        fine = braking_flow(pole[[j]], np.linspace(0.0, 8.0 / pole[j], 4001)[:, None])[..., 0] @ x0
        for d in range(4):
            span = limits[d][1][j] - limits[d][0][j]
            assert fine[:, d].max() <= limits[d][1][j] + 0.01 * span
            assert fine[:, d].min() >= limits[d][0][j] - 0.01 * span
    assert checked > 20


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
    # The finite-difference jerk of the k = 2 command is within the datasheet's bounds too.
    assert m["violation"] == {"position": 0.0, "velocity": 0.0, "acceleration": 0.0, "jerk": 0.0}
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
    # k = 3 on Table 1's grid: the brake charged for its effort lets the arm settle (with a
    # free brake the null space swung at the velocity bounds); measured 1.5 mrad, 2.3e-4 rad/s.
    scenario = make(grids["Table 1"])
    result = simulate(scenario.make_controller("predictive", 3), scenario.initial_state(3), 4.0)
    o = measure(result)
    assert (result.log.level == Level.NOMINAL).all()
    assert result.metrics["violation"]["position"] == 0.0
    assert o["overshoot"] == 0.0
    assert o["reversals 0.005"] <= 10
    assert o["rest_speed"] < 1e-3
    assert o["final_gap"] < 3e-3
    scenario = make()
    local = measure(
        simulate(scenario.make_controller("local-qp", 2), scenario.initial_state(2), 4.0)
    )
    assert local["reversals 0.005"] > 100
    assert local["overshoot"] > 1e-3


@pytest.mark.slow
def test_k3_paper_task_with_the_viable_tail_is_nominal_and_can_always_brake() -> None:
    """paper-planar4, k = 3 (no jerk bound, so the brake is acceleration-bound): 699 soft_tail
    cycles with the zero tail, none with the viable one, no bound exceeded; from every logged
    state braking at the acceleration bound reaches rest inside the position bounds."""
    scenario = viable(get_builtin("paper-planar4"))
    result = simulate(scenario.make_controller("predictive", 3), scenario.initial_state(3))
    m, log = result.metrics, result.log
    assert (log.level == Level.NOMINAL).all()
    assert m["task_error_max"] < 1e-6  # measured 8.4e-7 m, as with the zero tail
    assert m["violation"] == {"position": 0.0, "velocity": 0.0, "acceleration": 0.0}
    stop = braking_stops(log, scenario.bounds)
    lo, hi = scenario.bounds.of(0)
    assert (stop <= hi + 1e-9).all()
    assert (stop >= lo - 1e-9).all()


def ruckig_stops(log: Any, bounds: JointBounds, every: int = 5) -> np.ndarray:
    """Where each joint comes to rest from every ``every``-th logged (q, q̇, q̈), braked
    time-optimally within its acceleration and jerk bounds by Ruckig (velocity interface)."""
    ruckig = pytest.importorskip("ruckig")
    states = log.state[::every]  # (m, n, 3)
    n = states.shape[1]
    a_lo, a_hi = bounds.of(2)
    j_lo, j_hi = bounds.of(3)
    generator, trajectory = ruckig.Ruckig(n), ruckig.Trajectory(n)
    request = ruckig.InputParameter(n)
    request.control_interface = ruckig.ControlInterface.Velocity
    request.synchronization = ruckig.Synchronization.No
    request.max_acceleration = np.fmin(np.abs(a_lo), a_hi).tolist()
    request.max_jerk = np.fmin(np.abs(j_lo), j_hi).tolist()
    request.target_velocity = [0.0] * n
    request.target_acceleration = [0.0] * n
    stops = np.empty(states.shape[:2])
    for i, state in enumerate(states):
        request.current_position = state[:, 0].tolist()
        request.current_velocity = state[:, 1].tolist()
        request.current_acceleration = state[:, 2].tolist()
        assert generator.calculate(request, trajectory) == ruckig.Result.Working
        stops[i] = trajectory.at_time(trajectory.duration)[0]
    return stops


@pytest.mark.slow
@pytest.mark.robots
def test_k3_panda_on_table1_with_the_viable_tail_can_always_brake_with_bounded_jerk() -> None:
    """panda-circle at k = 3 on Table 1's grid with the datasheet's jerk bounds: every cycle
    nominal, no bound exceeded, and from the logged states a time-optimal jerk-limited brake
    (Ruckig, independent of predik) stops every joint inside its position bounds."""
    pytest.importorskip("pinocchio")
    scenario = get_builtin("panda-circle")
    grid = TimeGrid.table1(scenario.sample_time, tail="viable")
    scenario = replace(scenario, predictive=replace(scenario.predictive, grid=grid))
    assert np.isfinite(scenario.bounds.of(3)[1]).all()  # the datasheet's 7500 … 10000 rad/s³
    result = simulate(scenario.make_controller("predictive", 3), scenario.initial_state(3))
    m, log = result.metrics, result.log
    assert (log.level == Level.NOMINAL).all()
    assert m["violation"] == {"position": 0.0, "velocity": 0.0, "acceleration": 0.0, "jerk": 0.0}
    assert m["task_error_max"] < 1e-6  # measured 9.0e-8 m
    jerk = np.diff(log.state[:, :, 2], axis=0) / scenario.sample_time  # q⃛ over each sample
    assert (np.abs(jerk) <= scenario.bounds.of(3)[1] * (1 + 1e-9)).all()
    stops = ruckig_stops(log, scenario.bounds)
    lo, hi = scenario.bounds.of(0)
    assert (stops <= hi + 1e-9).all()
    assert (stops >= lo - 1e-9).all()


@pytest.mark.slow
@pytest.mark.parametrize("order", [2, 3])
def test_a_task_too_fast_for_the_joints_is_scaled_within_the_bounds(order: int) -> None:
    """The paper's circle in 0.8 s instead of 3 s: with the viable tail the task is slowed
    along its path (scaled cycles, measured 119 at k = 2 and 181 at k = 3), no bound is
    exceeded, and no cycle faults."""
    import predik

    scenario = viable(get_builtin("paper-planar4"))
    reference = predik.CartesianReference(
        predik.Circle([0.0, 2.0], 1.0), predik.Trapezoidal(0.8, 0.13)
    )
    scenario = replace(scenario, task=predik.PositionTask(scenario.robot, reference))
    result = simulate(scenario.make_controller("predictive", order), scenario.initial_state(order))
    m = result.metrics
    assert m["levels"]["scaled"] > 50
    assert m["levels"]["fault"] == 0
    assert max(m["violation"].values()) < 1e-9
    assert m["time_scaling"]["final_delay_s"] > 0.0


def test_the_k3_model_predicts_the_brake_after_the_control_horizon() -> None:
    """PredictionModel(tail_pole=p): up to b_c the staircase, after it the state at b_c carried
    by the closed-loop brake's matrix exponential (scipy), for q, q̇, q̈ and the jerk."""
    grid = TimeGrid.table1(1e-3, tail="viable")
    pole = 23.0
    model = PredictionModel(3, 2, grid, tail_pole=pole)
    coast = PredictionModel(3, 2, grid)
    rng = np.random.default_rng(11)
    xi0, u = rng.normal(size=6), rng.normal(size=model.n_input)
    b_c = grid.control_horizon
    state_at_end = np.stack([coast.at(np.array([b_c]), r)[0] for r in range(3)])  # (3, 1, 3)
    inputs = np.stack([coast.at(np.array([b_c]), r)[1] for r in range(3)])
    x_end = state_at_end[:, 0] @ xi0.reshape(2, 3).T + inputs[:, 0] @ u.reshape(-1, 2)  # (3, n)
    after = grid.prediction_times > b_c * (1 + 1e-12)
    predicted = np.stack([model.predict(xi0, u, d) for d in range(4)])  # (4, p, n)
    np.testing.assert_allclose(
        predicted[:, ~after], np.stack([coast.predict(xi0, u, d) for d in range(4)])[:, ~after]
    )
    gain = np.array([0.0, -(pole**2), -2.0 * pole])
    for i in np.flatnonzero(after):
        flow = expm(closed_loop_brake(pole) * (grid.prediction_times[i] - b_c))
        state = flow @ x_end  # (3, n)
        np.testing.assert_allclose(predicted[:3, i], state, atol=1e-12)
        np.testing.assert_allclose(predicted[3, i], gain @ state, atol=1e-9)


@pytest.mark.parametrize("pole", [0.0, -1.0, np.inf, np.nan, True, "10"])
def test_a_bad_tail_pole_is_refused(pole: Any) -> None:
    with pytest.raises(InvalidInputError, match="tail_pole must be a positive number"):
        PredictionModel(3, 1, TimeGrid.table1(1e-3, tail="viable"), tail_pole=pole)


def test_the_k3_brake_effort_is_charged_like_the_input_before_it() -> None:
    """InputEffort with a brake after b_c: between two plans the cost changes by λ ∫ ‖u‖² over
    the control steps plus λ ∫ ‖q⃛‖² over the brake (fine quadrature of the closed-loop brake;
    the difference cancels the constant that the QP leaves out), and the brake's quadratic
    form solves its Lyapunov equation (scipy)."""
    from scipy.linalg import solve_continuous_lyapunov

    from predik.costs.terms import InputEffort

    pole, lam = 19.0, 5e-3
    closed_loop = np.array([[0.0, 1.0], [-(pole**2), -2.0 * pole]])
    gain = np.array([[-(pole**2), -2.0 * pole]])
    P = solve_continuous_lyapunov(closed_loop.T, -gain.T @ gain)
    np.testing.assert_allclose(P, [[pole**3 / 4, pole**2 / 2], [pole**2 / 2, 5 * pole / 4]])

    grid = TimeGrid.table1(1e-3, tail="viable")
    model = PredictionModel(3, 2, grid, tail_pole=pole)
    cost = InputEffort(lam).build(model, jerk_bounds())
    rng = np.random.default_rng(2)
    xi0 = rng.normal(size=6)
    z = np.concatenate((xi0, np.zeros(2)))
    t = np.linspace(0.0, 60.0 / pole, 200001)
    jerk = braking_flow(np.full(2, pole), np.repeat(t[:, None], 2, axis=1))[:, 3, 1:, :]

    def qp_value(u: np.ndarray) -> float:
        return float(0.5 * u @ cost.H @ u + (cost.g0 + cost.N @ z) @ u)

    def effort(u: np.ndarray) -> float:
        end = [model.at(np.array([grid.control_horizon]), d) for d in (1, 2)]
        x_end = np.stack([L @ xi0.reshape(2, 3).T + F @ u.reshape(-1, 2) for L, F in end])[:, 0]
        j = np.einsum("mrn,rn->mn", jerk, x_end)  # the brake's jerk, (m, n)
        steps = (grid.control_durations[:, None] * u.reshape(-1, 2) ** 2).sum()
        return float(lam * (steps + np.trapezoid(j**2, t, axis=0).sum()))

    u1, u2 = rng.normal(size=model.n_input), rng.normal(size=model.n_input)
    np.testing.assert_allclose(qp_value(u2) - qp_value(u1), effort(u2) - effort(u1), rtol=1e-6)


@pytest.mark.robots
def test_urdf_scenario_files_default_to_the_builtins_grid_and_the_viable_tail() -> None:
    """A URDF robot's file without grid or tail gets panda-circle's: four steps ending at 1, 8,
    64 and 512 ms and the viable tail; a planar arm's keeps the paper's Table 1 and zero tail."""
    pytest.importorskip("pinocchio")
    from predik.scenarios import scenario_from_dict

    urdf = scenario_from_dict(
        {
            "robot": {"type": "urdf", "model": "ur5"},
            "task": {
                "relative_to": "start",
                "path": "line",
                "end": [0.05, 0.0, 0.0],
                "duration": 1.0,
            },
            "initial": {"q": [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]},
        }
    )
    grid = urdf.predictive.grid
    assert grid.tail == "viable"
    np.testing.assert_allclose(grid.control_ends, [1e-3, 8e-3, 64e-3, 512e-3])
    planar = scenario_from_dict(
        {
            "robot": {"link_lengths": [1.0, 1.0]},
            "task": {"path": "line", "start": [1.9, 0.1], "end": [1.8, 0.2], "duration": 1.0},
        }
    )
    assert planar.predictive.grid.tail == "zero"
    np.testing.assert_allclose(
        planar.predictive.grid.control_ends, TimeGrid.table1(1e-3).control_ends
    )
