"""The predictive controller (Section 3) against a QP built independently from the paper."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from conftest import expm_prediction
from predik import (
    CartesianReference,
    Circle,
    InvalidInputError,
    JointBounds,
    Level,
    Line,
    PlanarArm,
    PositionTask,
    PredictiveConfig,
    PredictiveController,
    QuadraticProgram,
    TimeGrid,
    Trapezoidal,
    paper_cost,
)
from predik.cycle import ScalingWeights, fallback_ladder
from predik.qp import DaqpSolver
from predik.robots.initial import closest_configuration
from predik.scenarios import paper_bounds
from predik.simulation import IntegratorPlant
from predik.tasks import TimingLaw

ARM = PlanarArm([1.0, 1.0, 1.0, 1.0])
CIRCLE = CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5))
N = 4


def q_start() -> np.ndarray:
    return closest_configuration(ARM, [1.0, 2.0], paper_bounds())


def loose_bounds(q0: np.ndarray) -> JointBounds:
    """Bounds that no first-cycle solution comes near; q̄ = q0 + 0.3 (a non-trivial cost)."""
    centre = q0 + 0.3
    return JointBounds.symmetric(
        centre - 1e3, centre + 1e3, velocity=1e5, acceleration=1e7, jerk=1e9
    )


def reference_qp(
    k: int,
    grid: TimeGrid,
    bounds: JointBounds,
    xi: np.ndarray,
    t: float,
    q_lin: np.ndarray,
    lam: float,
    gain: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """H, g of (38) with (41) and A_eq, b_eq of (33) with the CLIK term, from scratch.

    The prediction matrices come from the expm evaluation of (19)-(23); the task rows are
    J(q̂_i) q̇(b_i) = ẋ_d(t + b_i) + K e^{-K b_i} (x_d(t) - f(q)), i = 1 … c (the CLIK reference
    documented in controllers/predictive.py).
    """
    n, c = N, grid.n_control
    taus, ends = grid.prediction_times, grid.control_ends
    L0, F0 = expm_prediction(k, n, 0, taus, ends, grid.tail)  # (n p, n k), (n p, n c)
    D = np.diag(np.repeat(grid.prediction_weights, n))
    q_bar = 0.5 * (bounds.position_min + bounds.position_max)
    H = 2.0 * F0.T @ D @ F0 + 2.0 * lam * np.diag(np.repeat(grid.control_durations, n))
    g = 2.0 * F0.T @ D @ (L0 @ xi - np.tile(q_bar, taus.size))
    # Velocity at the step ends (d = 1; for k = 1 the left-limit input): one joint.
    L1c, F1c = expm_prediction(k, 1, 1, ends, ends, grid.tail)  # (c, k), (c, c)
    state = xi.reshape(n, k)
    J = ARM.position_jacobian(q_lin)  # (c, 2, n)
    A_eq = np.zeros((2 * c, n * c))
    b_eq = np.zeros(2 * c)
    x_t = CIRCLE.evaluate(np.array(t))[0]
    error = x_t - ARM.position(state[:, 0])
    xd_ends = CIRCLE.evaluate(t + ends)[1]  # (c, 2)
    for i in range(c):
        for ell in range(c):
            A_eq[2 * i : 2 * i + 2, ell * n : (ell + 1) * n] = F1c[i, ell] * J[i]
        free_velocity = state @ L1c[i]  # (n,)
        b_eq[2 * i : 2 * i + 2] = (
            xd_ends[i] + gain * np.exp(-gain * ends[i]) * error - J[i] @ free_velocity
        )
    return H, g, A_eq, b_eq


def kkt(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    nv, ne = H.shape[0], A.shape[0]
    K = np.block([[H, A.T], [A, np.zeros((ne, ne))]])
    return np.linalg.solve(K, np.concatenate((-g, b)))[:nv]


def perturbed_state(k: int, q0: np.ndarray, t: float, rng: np.random.Generator) -> np.ndarray:
    """Near q0 (task error ~1e-4 m, so the CLIK term acts), moving roughly along the task."""
    state = np.zeros((N, k))
    state[:, 0] = q0 + 1e-4 * rng.standard_normal(N)
    if k >= 2:
        J = ARM.position_jacobian(q0)
        null = np.eye(N) - np.linalg.pinv(J) @ J
        xd = CIRCLE.evaluate(np.array(t))[1]
        state[:, 1] = np.linalg.pinv(J) @ xd + null @ (0.2 * rng.standard_normal(N))
    if k == 3:
        state[:, 2] = 0.5 * rng.standard_normal(N)
    return state.ravel()


def short_grid(tail: str) -> TimeGrid:
    """Irregular grid with fewer, wider steps. For k = 3 the Table 1 steps (velocity pinned
    every 1 ms by the jerk) give a KKT solution with |u| ~ 1e7 rad/s³ whose coasting tail
    leaves any bound; with this grid it stays moderate."""
    taus = [1e-3, 2e-3, 4e-3, 7e-3, 1e-2, 1.5e-2, 2e-2, 5e-2, 0.1, 0.2]
    return TimeGrid(1e-3, [1e-3, 4e-3, 1e-2, 2e-2], taus, tail)


@pytest.mark.parametrize(
    ("k", "grid"),
    [
        (1, TimeGrid.table1(1e-3)),
        (1, TimeGrid.table1(1e-3, "hold")),
        (2, TimeGrid.table1(1e-3)),
        (2, TimeGrid.table1(1e-3, "hold")),
        (2, short_grid("zero")),
        (3, short_grid("zero")),
    ],
)
def test_first_cycle_equals_kkt_solution(k: int, grid: TimeGrid, rng: np.random.Generator) -> None:
    """Loose bounds: the first cycle solves the equality-constrained QP, as its KKT system."""
    q0 = q_start()
    bounds = loose_bounds(q0)
    lam, gain = 5e-3, 100.0
    config = PredictiveConfig(order=k, grid=grid, cost=paper_cost(lam), clik_gain=gain)
    controller = PredictiveController(PositionTask(ARM, CIRCLE), bounds, config)
    rest = np.zeros((N, k))
    rest[:, 0] = q0
    controller.reset(rest.ravel())
    t = 0.37
    xi = perturbed_state(k, q0, t, rng)
    result = controller.step(xi, t)
    assert result.level == Level.NOMINAL
    q_lin = np.tile(q0, (grid.n_control, 1))  # first cycle: linearised at q0
    H, g, A_eq, b_eq = reference_qp(k, grid, bounds, xi, t, q_lin, lam, gain)
    u = kkt(H, g, A_eq, b_eq)
    scale = np.abs(u).max()
    np.testing.assert_allclose(controller.plan.ravel(), u, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(result.command, u[:N], rtol=0, atol=1e-7 * scale)
    # The QP the controller solved is the reference one (H, g up to the solver's scaling).
    problem = controller.problem
    np.testing.assert_allclose(problem.H, H, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(problem.g, g, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(problem.A_eq, A_eq, rtol=0, atol=1e-12)
    np.testing.assert_allclose(problem.b_eq, b_eq, rtol=1e-10, atol=1e-12)
    # The bounds really are inactive at the solution.
    assert problem.violations(u)["inequality_hard"] == 0.0


@pytest.mark.parametrize("k", [1, 2])
def test_build_rows_use_previous_prediction(k: int, rng: np.random.Generator) -> None:
    """build(): A_eq = J*(q̂) F_1c with q̂ = q0 at the first cycle, then the previous plan's
    positions at T + b_i."""
    q0 = q_start()
    grid = TimeGrid.table1(1e-3)
    bounds = paper_bounds() if k == 2 else loose_bounds(q0)
    controller = PredictiveController(
        PositionTask(ARM, CIRCLE), bounds, PredictiveConfig(order=k, grid=grid)
    )
    rest = np.zeros((N, k))
    rest[:, 0] = q0
    xi = rest.ravel()
    controller.reset(xi)
    ends, c = grid.control_ends, grid.n_control
    _, F1c = expm_prediction(k, 1, 1, ends, ends, grid.tail)
    problem = controller.build(xi, 0.0)
    J0 = ARM.position_jacobian(q0)
    np.testing.assert_allclose(problem.A_eq, np.kron(F1c, J0), atol=1e-14)
    assert problem.n_eq == 2 * c
    result = controller.step(xi, 0.0)
    plan = controller.plan.copy()
    # Predicted positions at T + b_i of the plan, from the expm reference.
    L0s, F0s = expm_prediction(k, 1, 0, ends + grid.sample_time, ends, grid.tail)
    q_hat = (rest @ L0s.T).T + F0s @ plan  # (c, n)
    xi_next = IntegratorPlant(k, N, grid.sample_time).advance(xi, result.command)
    problem = controller.build(xi_next, grid.sample_time)
    J = ARM.position_jacobian(q_hat)  # (c, 2, n)
    expected = np.einsum("il,iaj->iajl", F1c, J).transpose(0, 1, 3, 2).reshape(2 * c, N * c)
    np.testing.assert_allclose(problem.A_eq, expected, atol=1e-12)


class Still(TimingLaw):
    """Stay at the path's start for the whole duration."""

    def __init__(self, duration: float) -> None:
        self.duration = duration

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zero = np.zeros_like(t)
        return zero, zero, zero


@pytest.mark.parametrize("k", [1, 2, 3])
def test_task_met_at_mid_range_gives_zero_command(k: int) -> None:
    q_bar = np.array([0.3, 0.5, -0.4, 0.6])
    bounds = JointBounds.symmetric(q_bar - 1.0, q_bar + 1.0, 4.0, 100.0, 1e4)
    start = ARM.position(q_bar)
    task = PositionTask(
        ARM, CartesianReference(Line(start, start + np.array([0.1, 0.0])), Still(1.0))
    )
    controller = PredictiveController(task, bounds, PredictiveConfig(order=k))
    xi = np.zeros((N, k))
    xi[:, 0] = q_bar
    controller.reset(xi.ravel())
    plant = IntegratorPlant(k, N, 1e-3)
    state = xi.ravel()
    for cycle in range(5):
        result = controller.step(state, cycle * 1e-3)
        assert result.level == Level.NOMINAL
        np.testing.assert_allclose(result.command, 0.0, atol=1e-10)
        np.testing.assert_allclose(controller.plan, 0.0, atol=1e-10)
        state = plant.advance(state, result.command)
    np.testing.assert_allclose(state.reshape(N, k)[:, 0], q_bar, atol=1e-12)


def test_saved_problem_reloads_to_same_input(tmp_path: Path) -> None:
    q0 = q_start()
    k = 2
    controller = PredictiveController(
        PositionTask(ARM, CIRCLE), paper_bounds(), PredictiveConfig(order=k)
    )
    plant = IntegratorPlant(k, N, 1e-3)
    state = np.column_stack((q0, np.zeros(N))).ravel()
    controller.reset(state)
    for cycle in range(40):
        result = controller.step(state, cycle * 1e-3)
        state = plant.advance(state, result.command)
    path = tmp_path / "cycle40.npz"
    controller.problem.save(path)
    loaded = QuadraticProgram.load(path)
    solution = DaqpSolver().solve(loaded)  # a fresh solver, no warm start
    assert solution.x is not None
    command = np.clip(solution.x[:N], loaded.lb[:N], loaded.ub[:N])
    np.testing.assert_allclose(command, result.command, atol=1e-9)
    np.testing.assert_allclose(solution.x, controller.plan.ravel(), atol=1e-8)


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_bad_measurement_gives_fault_and_braking(k: int, bad: float) -> None:
    """A NaN/inf state: FAULT, and the braking command of controllers/base.py within bounds.

    Braking starts from the state predicted after the last valid command: target zero
    velocity (k = 1) or the input cancelling q^(k-1) in one sample, limited by the q^(k+1)
    bound from the previous command (k < 3), then by the q^(k) bounds.
    """
    q0 = q_start()
    paper = paper_bounds()
    bounds = JointBounds.symmetric(paper.position_min, paper.position_max, 4.0, 100.0, 1e4)
    controller = PredictiveController(PositionTask(ARM, CIRCLE), bounds, PredictiveConfig(order=k))
    T = 1e-3
    plant = IntegratorPlant(k, N, T)
    state = np.zeros((N, k))
    state[:, 0] = q0
    state = state.ravel()
    controller.reset(state)
    command = np.zeros(N)
    for cycle in range(300):  # well into the acceleration phase
        result = controller.step(state, cycle * T)
        assert result.level < Level.FAULT
        command = result.command
        state = plant.advance(state, command)
    predicted = state.reshape(N, k)  # where the last valid command takes the joints
    broken = state.copy()
    broken[2] = bad
    result = controller.step(broken, 0.3)
    assert result.level == Level.FAULT
    assert result.status == "state measurement contains NaN or inf"
    lo, hi = bounds.of(k)
    assert (result.command >= lo).all()
    assert (result.command <= hi).all()
    target = np.zeros(N) if k == 1 else -predicted[:, k - 1] / T
    if k < 3:
        rate_lo, rate_hi = bounds.of(k + 1)
        target = np.clip(target, command + rate_lo * T, command + rate_hi * T)
    np.testing.assert_allclose(result.command, np.clip(target, lo, hi), rtol=1e-12, atol=1e-12)
    # Faults in a row keep braking: the velocity (k = 1, 2) or acceleration (k = 3) goes to 0.
    predicted = plant.advance(predicted.ravel(), result.command).reshape(N, k)
    for _ in range(200):
        result = controller.step(broken, 0.3)
        assert result.level == Level.FAULT
        assert (result.command >= lo).all()
        assert (result.command <= hi).all()
        predicted = plant.advance(predicted.ravel(), result.command).reshape(N, k)
    braked = result.command if k == 1 else predicted[:, k - 1]
    np.testing.assert_allclose(braked, 0.0, atol=1e-9)


def test_wrong_state_shape() -> None:
    controller = PredictiveController(PositionTask(ARM, CIRCLE), paper_bounds())
    state = np.column_stack((q_start(), np.zeros(N))).ravel()
    controller.reset(state)
    with pytest.raises(InvalidInputError, match=re.escape("state must have shape (8,), got (7,)")):
        controller.step(state[:7], 0.0)
    with pytest.raises(
        InvalidInputError, match=re.escape("state must have shape (8,), got (4, 2)")
    ):
        controller.build(state.reshape(N, 2), 0.0)


def test_step_before_reset() -> None:
    controller = PredictiveController(PositionTask(ARM, CIRCLE), paper_bounds())
    with pytest.raises(InvalidInputError, match=re.escape("call reset(xi0) before step()")):
        controller.step(np.zeros(8), 0.0)


def test_initial_state_outside_bounds_names_the_joint() -> None:
    controller = PredictiveController(PositionTask(ARM, CIRCLE), paper_bounds())
    q = q_start()
    q[2] = 2.0  # joint 3 bound: [-π/2, π/2]
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "initial position of joint 3 is 2.0 rad, outside its bounds "
            "[-1.5707963267948966, 1.5707963267948966]"
        ),
    ):
        controller.reset(np.column_stack((q, np.zeros(N))).ravel())
    state = np.column_stack((q_start(), [0.0, 0.0, 0.0, -5.0]))
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "initial velocity of joint 4 is -5.0 rad/s, outside its bounds [-4.0, 4.0]"
        ),
    ):
        controller.reset(state.ravel())


def test_initial_state_off_the_task() -> None:
    from predik import WorkspaceError

    controller = PredictiveController(PositionTask(ARM, CIRCLE), paper_bounds())
    q = q_start() + 0.01
    with pytest.raises(WorkspaceError, match=re.escape("misses the task's start by")):
        controller.reset(np.column_stack((q, np.zeros(N))).ravel())


def test_qp_size_matches_table1() -> None:
    controller = PredictiveController(PositionTask(ARM, CIRCLE), paper_bounds())
    size = controller.qp_size()
    assert size["variables"] == 4 * 10
    assert size["equalities"] == 2 * 10
    assert 0 < size["inequalities"] <= 2 * 4 * 40


@pytest.mark.parametrize(
    ("weights", "named"),
    [
        (ScalingWeights(linear=-1.0), "scaling_weights.linear"),
        (ScalingWeights(quadratic=0.0), "scaling_weights.quadratic"),
        (ScalingWeights(soft_quadratic=float("nan")), "scaling_weights.soft_quadratic"),
        ((1e4, 1e2), "ScalingWeights"),
    ],
)
def test_bad_scaling_weights_are_refused_by_name(weights: object, named: str) -> None:
    with pytest.raises(InvalidInputError, match=named):
        PredictiveConfig(scaling_weights=weights)  # type: ignore[arg-type]


def test_the_soft_state_rung_penalises_slowing_down_by_its_own_weights() -> None:
    """The ladder's rungs against the cost w Σ Δt̄ (1 − s) + q Σ Δt̄ (1 − s)² written out: the
    scaled rung with (linear, quadratic), the soft-state one with (soft_linear,
    soft_quadratic); the s block of H is 2 q Δt̄, the gradient's −(w + 2q) Δt̄."""
    weights = ScalingWeights(linear=7.0, quadratic=5.0, soft_linear=2.0, soft_quadratic=3.0)
    durations = np.array([0.001, 0.002, 0.004])
    nv, c = 4, durations.size
    problem = QuadraticProgram(
        np.eye(nv), np.zeros(nv), np.ones((c, nv)), np.zeros(c), np.zeros(c),
        -np.ones(nv), np.ones(nv), c, np.zeros(c, bool),
    )  # fmt: skip
    feedforward = np.ones((c, 1))
    rungs = fallback_ladder(1e4, task_scaling=True, durations=durations, scaling_weights=weights)
    assert [rung.level for rung in rungs[:2]] == [Level.SCALED, Level.SOFT_STATE]
    for rung, (w, q) in zip(rungs[:2], [(7.0, 5.0), (2.0, 3.0)], strict=True):
        qp = rung.relax(problem, feedforward)
        np.testing.assert_allclose(qp.H[nv:, nv:], np.diag(2.0 * q * durations), rtol=1e-15)
        np.testing.assert_allclose(qp.g[nv:], -(w + 2.0 * q) * durations, rtol=1e-15)
