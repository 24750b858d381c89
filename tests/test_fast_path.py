"""The optimised cycle against a plain rebuild of the same QP, solved by a cold DAQP.

The reference QP of each cycle is written here from its definition: the task rows (33) from
J(q̂) and the model's velocity matrices at the control instants, the bound rows (36) from L_d,
F_d at the prediction instants (soft after the control horizon, duplicates dropped), the box
on u, and the cost from its H, N, g0. It is solved in DAQP's plain form (H passed, no LDP
transformation of ours, no warm start). The controller's plan must agree to 1e-9.
"""

from __future__ import annotations

from dataclasses import replace

import daqp
import numpy as np
import pytest

from conftest import planar_fk, trapezoidal_progress
from predik.controllers.base import Level
from predik.controllers.predictive import PredictiveController
from predik.scenarios.builtin import get_builtin
from predik.simulation.plant import IntegratorPlant


def reference_qp(
    ctrl: PredictiveController, state: np.ndarray, u_prev: np.ndarray, q_lin: np.ndarray, t: float
) -> tuple[np.ndarray, ...]:
    model, bounds, task = ctrl.model, ctrl.bounds, ctrl.task
    k, n, grid = model.order, model.n_joints, model.grid
    c, ends, K = grid.n_control, grid.control_ends, ctrl.config.clik_gain
    xi0 = state.ravel()
    z = np.concatenate((xi0, u_prev))
    cost = ctrl.config.cost.build(model, bounds)
    H, g = cost.H, cost.g0 + cost.N @ z
    # Task rows (33): J_i (velocity at b_i) = ẋ_ref(t + b_i).
    L1c, F1c = model.at(ends, 1)
    error = task.error(state[:, 0], t)
    rows_eq, rhs_eq = [], []
    for i in range(c):
        J = task.jacobian(q_lin[i])
        rows_eq.append(np.kron(F1c[i : i + 1], J))
        free = L1c[i] @ state.T  # velocity of every joint at b_i without input
        rhs_eq.append(
            task.desired_velocity(t + ends[i]) + K * np.exp(-K * ends[i]) * error - J @ free
        )
    A_eq, b_eq = np.vstack(rows_eq), np.concatenate(rhs_eq)
    # Bound rows (36) at every prediction instant, for q ... q^(k-1).
    G, lo, hi, soft = [], [], [], []
    late = np.repeat(grid.prediction_times > ends[-1] * (1 + 1e-12), n)
    for d in range(k):
        shift = model.L(d) @ xi0
        low, high = bounds.of(d)
        G.append(model.F(d))
        lo.append(np.tile(low, grid.n_prediction) - shift)
        hi.append(np.tile(high, grid.n_prediction) - shift)
        soft.append(late)
    G, lo, hi, soft = np.vstack(G), np.concatenate(lo), np.concatenate(hi), np.concatenate(soft)
    bounded = np.isfinite(lo) | np.isfinite(hi)
    key = np.round(np.column_stack((G, lo, hi)), 9)
    keep = np.zeros(G.shape[0], bool)
    seen: set[bytes] = set()
    for r in np.flatnonzero(bounded):  # first of identical rows kept (hard before soft)
        if key[r].tobytes() not in seen:
            seen.add(key[r].tobytes())
            keep[r] = True
    G, lo, hi, soft = G[keep], lo[keep], hi[keep], soft[keep]
    lb, ub = (np.tile(v, c) for v in bounds.of(k))
    return H, g, A_eq, b_eq, G, lo, hi, soft, lb, ub


def solve_reference(qp: tuple[np.ndarray, ...]) -> tuple[np.ndarray, int]:
    H, g, A_eq, b_eq, G, lo, hi, soft, lb, ub = qp
    A = np.vstack((A_eq, G))
    nv = H.shape[0]
    big = 1e30
    bupper = np.clip(np.concatenate((ub, b_eq, hi)), -big, big)
    blower = np.clip(np.concatenate((lb, b_eq, lo)), -big, big)
    sense = np.zeros(bupper.size, dtype=np.int32)
    sense[nv : nv + b_eq.size] = 5
    sense[nv + b_eq.size :][soft] = 8
    model = daqp.Model()
    model.settings = {"w_soft": 10.0, "rho_soft": 1e-3}
    model.setup(H, g, A, bupper, blower, sense)
    x, _, exitflag, _ = model.solve()
    return np.asarray(x), int(exitflag)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "order", "cycles"),
    [
        ("paper-planar4", 1, 300),
        ("paper-planar4", 2, 300),
        ("paper-planar4", 3, 200),
        pytest.param("panda-circle", 2, 150, id="panda-circle-2"),
    ],
)
def test_optimised_cycle_matches_plain_rebuild(name: str, order: int, cycles: int) -> None:
    if name == "panda-circle":
        pytest.importorskip("pinocchio")
    scenario = get_builtin(name)
    config = replace(scenario.predictive, order=order, task_scaling=False)
    ctrl = PredictiveController(scenario.task, scenario.bounds, config)
    n, T = scenario.bounds.n_joints, scenario.sample_time
    plant = IntegratorPlant(order, n, T)
    xi = scenario.initial_state(order)
    ctrl.reset(xi)
    state = xi.reshape(n, order)
    q_lin = np.tile(scenario.q0, (ctrl.model.grid.n_control, 1))
    u_prev = np.zeros(n)
    L0s, F0s = ctrl.model.at(ctrl.model.grid.control_ends + T, 0)
    compared, worst, scale = 0, 0.0, 1.0
    for i in range(cycles):
        t = i * T
        u_ref, flag = solve_reference(reference_qp(ctrl, state, u_prev, q_lin, t))
        result = ctrl.step(xi, t)
        if result.level in (Level.NOMINAL, Level.SOFT_TAIL):
            assert flag in (1, 2)
            worst = max(worst, float(np.abs(ctrl.plan.ravel() - u_ref).max()))
            scale = max(scale, float(np.abs(u_ref).max()))
            compared += 1
        plan = ctrl.plan.copy()
        q_lin = L0s @ state.T + F0s @ plan
        u_prev = result.command
        xi = plant.advance(xi, result.command)
        state = xi.reshape(n, order)
    assert compared == cycles
    # 1e-9 relative to the largest input of the run (rad/s, rad/s², rad/s³ for k = 1, 2, 3).
    assert worst <= 1e-9 * scale, (worst, scale)


# --- the per-cycle hot paths against independent references --------------------------------


def trapezoidal_rate(t: np.ndarray, duration: float, ta: float) -> np.ndarray:
    """ṡ(t) of the trapezoidal law from its definition (0 outside (0, T))."""
    v = 1.0 / (duration - ta)
    rate = np.where(t < ta, v * t / ta, np.where(t > duration - ta, v * (duration - t) / ta, v))
    return np.where((t > 0.0) & (t < duration), rate, 0.0)


@pytest.mark.parametrize(("duration", "ta"), [(3.0, 0.5), (2.0, 1.0), (1.0, 0.1)])
def test_trapezoidal_progress_and_rate_match_the_definition(duration: float, ta: float) -> None:
    from predik.tasks.timing import Trapezoidal

    t = np.concatenate(
        (np.linspace(-0.5, duration + 0.5, 4001), [0.0, ta, duration / 2, duration - ta, duration])
    )
    s, sd = Trapezoidal(duration, ta).progress_and_rate(t)
    np.testing.assert_allclose(s, trapezoidal_progress(t, duration, ta), rtol=0, atol=1e-15)
    np.testing.assert_allclose(sd, trapezoidal_rate(t, duration, ta), rtol=0, atol=1e-13)


def test_quintic_progress_and_rate_match_the_polynomial() -> None:
    from predik.tasks.timing import Quintic

    T = 2.0
    t = np.linspace(-0.5, 2.5, 301)
    x = np.clip(t, 0.0, T) / T
    s, sd = Quintic(T).progress_and_rate(t)
    np.testing.assert_allclose(s, 10 * x**3 - 15 * x**4 + 6 * x**5, atol=1e-15)
    inside = (t > 0) & (t < T)
    np.testing.assert_allclose(sd, np.where(inside, 30 * x**2 * (1 - x) ** 2 / T, 0.0), atol=1e-14)


@pytest.mark.parametrize("axes", [None, "y"])
@pytest.mark.parametrize("sigma", [-0.004, 0.0, 0.2, 1.5, 2.99, 3.2])
def test_planar_cycle_terms_match_the_closed_form(axes: str | None, sigma: float) -> None:
    """Error x_d(σ) - f(q0) and ẋ_d(σ + offsets) of the paper's circle, written out; J(q̂_i)
    by central differences of the link-by-link forward kinematics."""
    from predik.robots.planar import PlanarArm
    from predik.tasks import CartesianReference, Circle, PositionTask, Trapezoidal

    lengths = np.ones(4)
    task = PositionTask(
        PlanarArm(lengths), CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5)), axes
    )
    rows = [0, 1] if axes is None else [1]
    q0 = np.array([2.1, -0.4, -1.2, -0.9])
    offsets = np.array([0.001, 0.002, 0.004, 0.01, 0.03])

    def circle(t: np.ndarray) -> np.ndarray:
        theta = 2 * np.pi * trapezoidal_progress(np.atleast_1d(t), 3.0, 0.5)
        return np.column_stack((np.cos(theta), 2.0 + np.sin(theta)))

    q_lin = q0 + np.linspace(-0.5, 0.7, offsets.size)[:, None] * np.array([1.0, -0.3, 0.8, 0.2])
    error, feedforward, jacobian = task.cycle_terms(np.vstack((q0, q_lin)), sigma, offsets)
    assert error.shape == (len(rows),)
    assert feedforward.shape == (offsets.size, len(rows))
    assert jacobian.shape == (offsets.size, len(rows), 4)
    np.testing.assert_allclose(error, (circle(sigma)[0] - planar_fk(q0, lengths))[rows], atol=1e-14)
    times, h = sigma + offsets, 1e-6
    velocity = (circle(times + h) - circle(times - h)) / (2 * h)  # central differences
    np.testing.assert_allclose(feedforward, velocity[:, rows], atol=2e-5)
    for i, q in enumerate(q_lin):
        columns = [
            (planar_fk(q + h * e, lengths) - planar_fk(q - h * e, lengths)) / (2 * h)
            for e in np.eye(4)
        ]
        np.testing.assert_allclose(jacobian[i], np.column_stack(columns)[rows], atol=1e-8)


def test_cycle_terms_reject_a_clock_that_is_not_finite() -> None:
    import re

    from predik.exceptions import InvalidInputError

    task = get_builtin("paper-planar4").task
    q0, offsets = np.zeros(4), np.array([0.001])
    configurations = np.vstack((q0, q0))
    with pytest.raises(InvalidInputError, match=re.escape("t contains NaN at index ()")):
        task.cycle_terms(configurations, float("nan"), offsets)
    with pytest.raises(InvalidInputError, match=re.escape("t must be finite, got inf at index ()")):
        task.cycle_terms(configurations, float("inf"), offsets)


@pytest.mark.parametrize(
    ("axes", "rotation_axes", "slerp"), [(None, None, False), (None, None, True), ("xz", "y", True)]
)
def test_pose_cycle_terms_match_pinocchio_and_scipy(
    axes: str | None, rotation_axes: str | None, slerp: bool
) -> None:
    """Error [p_d - p; Log(R_d Rᵀ)] from Pinocchio's FK and scipy's rotation vector; ω_d and
    ṗ_d from central differences of the references written out with scipy."""
    pin = pytest.importorskip("pinocchio")
    from scipy.spatial.transform import Rotation

    from predik.robots.pinocchio import PinocchioRobot
    from predik.tasks import CartesianReference, Circle, Trapezoidal
    from predik.tasks.orientation import FixedOrientation, SlerpOrientation
    from predik.tasks.pose import PoseTask

    robot = PinocchioRobot.from_model("panda")
    q0 = np.array([0.1, -0.7, 0.05, -2.3, 0.02, 1.6, 0.8])
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q0)
    placement = data.oMf[robot.frame_id]
    p0, R0 = np.array(placement.translation), np.array(placement.rotation)
    R1 = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix() @ R0
    timing = Trapezoidal(2.0, 0.5)
    basis = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    circle = Circle(p0 + np.array([0.01, 0.0, -0.1]), 0.1, start_angle=np.pi / 2, basis=basis)
    orientation = SlerpOrientation(R0, R1, timing) if slerp else FixedOrientation(R1)
    task = PoseTask(robot, CartesianReference(circle, timing), orientation, axes, rotation_axes)
    sigma, offsets = 0.7, np.array([0.001, 0.004, 0.05, 0.5, 1.6])

    def rotation_at(t: float) -> np.ndarray:
        if not slerp:
            return R1
        s = float(trapezoidal_progress_of(timing, t))
        turn = Rotation.from_matrix(R0.T @ R1).as_rotvec()
        return R0 @ Rotation.from_rotvec(s * turn).as_matrix()

    def position_at(t: float) -> np.ndarray:
        s = float(trapezoidal_progress_of(timing, t))
        theta = np.pi / 2 + 2 * np.pi * s
        e1, e2 = np.array(basis)
        return circle.center + 0.1 * (np.cos(theta) * e1 + np.sin(theta) * e2)

    linear = [0, 1, 2] if axes is None else [0, 2]
    angular = [0, 1, 2] if rotation_axes is None else [1]
    q_lin = q0 + np.outer(np.linspace(-0.2, 0.3, offsets.size), np.ones(7))
    error, feedforward, jacobian = task.cycle_terms(np.vstack((q0, q_lin)), sigma, offsets)
    rows = linear + [3 + i for i in angular]

    def pose_at(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.framesForwardKinematics(robot.model, data, q)
        frame = data.oMf[robot.frame_id]
        return np.array(frame.translation), np.array(frame.rotation)

    step = 1e-6
    for i, q in enumerate(q_lin):  # [ṗ; ω] per joint by central differences of the FK
        columns = []
        for e in np.eye(7):
            (p_plus, R_plus), (p_minus, R_minus) = pose_at(q + step * e), pose_at(q - step * e)
            omega = Rotation.from_matrix(R_plus @ R_minus.T).as_rotvec()
            columns.append(np.concatenate((p_plus - p_minus, omega)) / (2 * step))
        np.testing.assert_allclose(jacobian[i], np.column_stack(columns)[rows], atol=1e-7)
    rotvec = Rotation.from_matrix(rotation_at(sigma) @ R0.T).as_rotvec()
    expected = np.concatenate(((position_at(sigma) - p0)[linear], rotvec[angular]))
    np.testing.assert_allclose(error, expected, atol=1e-12)
    h = 1e-6
    for i, t in enumerate(sigma + offsets):
        v = (position_at(t + h) - position_at(t - h)) / (2 * h)
        w = Rotation.from_matrix(rotation_at(t + h) @ rotation_at(t - h).T).as_rotvec() / (2 * h)
        expected_rate = np.concatenate((v[linear], w[angular]))
        np.testing.assert_allclose(feedforward[i], expected_rate, atol=1e-6)


def trapezoidal_progress_of(timing, t: float) -> float:
    return float(trapezoidal_progress(np.array([t]), timing.duration, timing.acceleration_time)[0])


def test_daqp_workspace_with_changed_rows_gives_the_fresh_solution(rng) -> None:
    """Told that only the equality rows changed, the workspace still follows their changes: the
    solutions equal those of a stateless solve of each QP to 1e-9, and so does a workspace that
    compares every row."""
    from predik.qp.problem import QuadraticProgram
    from predik.qp.solvers import DaqpSolver

    nv = 8
    B = rng.standard_normal((nv, nv))
    H = B @ B.T + nv * np.eye(nv)
    G = rng.standard_normal((12, nv))
    told, compared = DaqpSolver().workspace(), DaqpSolver().workspace()
    for _ in range(6):
        A_eq = rng.standard_normal((2, nv))
        problem = QuadraticProgram.from_matrices(
            H, rng.standard_normal(nv), A_eq, rng.standard_normal(2), G,
            -np.ones(12), np.ones(12), -np.ones(nv), np.ones(nv),
        )  # fmt: skip
        x = told.solve(problem, changed_rows=problem.n_eq).x
        y = DaqpSolver().solve(problem).x
        z = compared.solve(problem).x
        assert x is not None
        assert y is not None
        assert z is not None
        np.testing.assert_allclose(x, y, atol=1e-9)
        np.testing.assert_allclose(z, y, atol=1e-9)
        np.testing.assert_allclose(problem.A[:2] @ x, problem.b_eq, atol=1e-9)


def test_daqp_workspace_compares_again_after_an_explicit_update(rng) -> None:
    """Rows transformed under ``changed_rows`` are not mirrored: a later compared call (another
    problem in between) loads them again, and every solution is a fresh solve's to 1e-9."""
    from predik.qp.problem import QuadraticProgram
    from predik.qp.solvers import DaqpSolver

    nv = 6
    B = rng.standard_normal((nv, nv))
    H = B @ B.T + nv * np.eye(nv)

    def qp(G: np.ndarray) -> QuadraticProgram:
        return QuadraticProgram.from_matrices(
            H, rng.standard_normal(nv), rng.standard_normal((1, nv)), [0.3], G,
            -0.2 * np.ones(8), 0.2 * np.ones(8), -np.ones(nv), np.ones(nv),
        )  # fmt: skip

    first, other = qp(rng.standard_normal((8, nv))), qp(rng.standard_normal((8, nv)))
    workspace = DaqpSolver().workspace()
    for problem, changed in ((first, None), (first, 1), (other, None), (first, None), (first, 1)):
        x = workspace.solve(problem, changed_rows=changed).x
        y = DaqpSolver().solve(problem).x
        assert x is not None
        assert y is not None
        np.testing.assert_allclose(x, y, atol=1e-9)


# --- the reference read from its samples on the grid k T --------------------------------------


def test_sampled_reference_equals_the_evaluated_reference() -> None:
    """Windows reloaded forward, backward and past the end agree with evaluate() at k T."""
    from predik.tasks import CartesianReference, Circle, Trapezoidal
    from predik.tasks.reference import SampledReference

    T = 1e-3
    reference = CartesianReference(Circle([0.0, 2.0], 1.0), Trapezoidal(3.0, 0.5))
    samples = SampledReference(reference.position_and_velocity, T, block=64)
    steps = np.array([1, 2, 3, 5, 10, 30])
    windows = set()
    for index in [0, 1, 2, 40, 33, 34, 100, 5, 2990, 2999, 3500, 0]:
        position, velocity = samples.at(index, steps)
        windows.add(samples.window)
        x_d = reference.evaluate(index * T)[0]
        v_d = reference.evaluate((index + steps) * T)[1]
        np.testing.assert_allclose(position, x_d, rtol=0, atol=1e-14)
        np.testing.assert_allclose(velocity, v_d, rtol=0, atol=1e-13)
        first, stop = samples.window
        assert first <= index
        assert index + steps[-1] < stop <= first + 64
    assert len(windows) > 5  # the window did move


@pytest.mark.parametrize(
    ("name", "order", "cycles"),
    [("paper-planar4", 1, 1200), ("paper-planar4", 2, 1200), ("panda-circle", 2, 1200)],
)
def test_cycles_on_the_grid_equal_the_evaluated_cycles(name: str, order: int, cycles: int) -> None:
    """The tables of samples change nothing: same commands as evaluating the references."""
    import copy

    if name == "panda-circle":
        pytest.importorskip("pinocchio")
    scenario = get_builtin(name)
    plain = scenario.task
    # The same task with no reference to sample: the workspace evaluates it every cycle.
    evaluated = copy.copy(plain)
    evaluated.__class__ = type("Evaluated", (type(plain),), {"reference_evaluations": _none})
    config = replace(scenario.predictive, order=order)
    controllers = [PredictiveController(t, scenario.bounds, config) for t in (plain, evaluated)]
    n = scenario.bounds.n_joints
    plant = IntegratorPlant(order, n, scenario.sample_time)
    xi = scenario.initial_state(order)
    for ctrl in controllers:
        ctrl.reset(xi)
    worst, scale = 0.0, 1.0
    for i in range(cycles):  # past the first window of samples
        t = i * scenario.sample_time
        table, direct = (ctrl.step(xi, t) for ctrl in controllers)
        assert table.level == direct.level
        worst = max(worst, float(np.abs(table.command - direct.command).max()))
        scale = max(scale, float(np.abs(direct.command).max()))
        xi = plant.advance(xi, table.command)
    tables = [ctrl.runner.tables.tables for ctrl in controllers]  # type: ignore[attr-defined]
    assert tables[0]  # the tables were used
    assert not tables[1]
    assert worst <= 1e-9 * scale, (worst, scale)  # as the plain rebuild above


def _none(self: object) -> tuple[()]:
    return ()


def test_sample_tables_follow_a_replaced_reference() -> None:
    """task.reference = other, or a copy given another reference: the tables are made again,
    so the grid path equals the evaluated one (the old table would serve the old path)."""
    import copy

    from predik.cycle.workspace import ReferenceTables
    from predik.tasks import CartesianReference, Circle, Trapezoidal

    task = get_builtin("paper-planar4").task
    T, steps = 1e-3, np.array([1, 2, 5, 30])
    configurations = np.tile([0.3, 0.5, -0.4, 0.6], (steps.size + 1, 1))

    def from_tables(tables: ReferenceTables) -> tuple[np.ndarray, ...]:
        samples = tables.at(700, steps)
        assert samples is not None
        return tables.task.cycle_terms_from_samples(configurations, samples)

    tables = ReferenceTables(task, T)
    from_tables(tables)  # builds the first table
    other = CartesianReference(Circle([0.0, 2.0], 1.0, turns=-1.0), Trapezoidal(2.0, 0.4))
    twin = copy.copy(task)
    twin.reference = other
    for each in (ReferenceTables(twin, T), tables):
        table = from_tables(each)
        evaluated = each.task.cycle_terms(configurations, 700 * T, steps * T)
        for got, expected in zip(table, evaluated, strict=True):
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    task.reference = other
    table = from_tables(tables)
    np.testing.assert_allclose(table[0], task.cycle_terms(configurations, 0.7, steps * T)[0])


def test_sample_table_values_are_read_only() -> None:
    from predik.tasks.reference import SampledReference

    reference = get_builtin("paper-planar4").task.reference
    position, velocity = SampledReference(reference.position_and_velocity, 1e-3).at(
        10, np.array([1, 2])
    )
    with pytest.raises(ValueError, match="read-only"):
        position += 1.0
    velocity += 1.0  # a copy: the caller's own


@pytest.mark.parametrize(
    ("t", "message"), [(float("nan"), "finite, got nan"), (float("inf"), "finite")]
)
def test_a_clock_that_is_not_finite_is_an_input_error(t: float, message: str) -> None:
    from predik.exceptions import InvalidInputError

    scenario = get_builtin("paper-planar4")
    ctrl = scenario.make_controller("predictive", 1)
    ctrl.reset(scenario.initial_state(1))
    with pytest.raises(InvalidInputError, match=message):
        ctrl.step(scenario.initial_state(1), t)


def test_a_clock_far_beyond_the_grid_is_evaluated() -> None:
    """t = 1e19 s is past int64 samples, so the reference is evaluated; t = 1e4 s is read from
    the table. Both are past the task's end (the same x_d, ẋ_d = 0): the same command."""
    scenario = get_builtin("paper-planar4")
    commands = []
    for t in (1e19, 1e4):
        ctrl = scenario.make_controller("predictive", 2)
        ctrl.reset(scenario.initial_state(2))
        result = ctrl.step(scenario.initial_state(2), t)
        assert result.level == Level.NOMINAL
        assert bool(ctrl.runner.tables.tables) == (t == 1e4)  # type: ignore[attr-defined]
        commands.append(result.command)
    np.testing.assert_allclose(commands[0], commands[1], rtol=0, atol=1e-9)


def test_a_robot_without_a_fused_pass_still_works() -> None:
    """A Robot with position() and position_jacobian() only: the tasks call both."""
    from predik.robots.planar import PlanarArm
    from predik.tasks import PositionTask

    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])

    class TwoCalls:
        n_joints, position_dim = 4, 2
        position = staticmethod(arm.position)
        position_jacobian = staticmethod(arm.position_jacobian)
        position_bias_acceleration = staticmethod(arm.position_bias_acceleration)
        workspace_contains = staticmethod(arm.workspace_contains)

    reference = get_builtin("paper-planar4").task.reference
    fused, plain = PositionTask(arm, reference), PositionTask(TwoCalls(), reference)  # type: ignore[arg-type]
    configurations = np.tile([0.3, 0.5, -0.4, 0.6], (3, 1))
    for got, expected in zip(
        plain.cycle_terms(configurations, 0.2, np.array([1e-3, 2e-3])),
        fused.cycle_terms(configurations, 0.2, np.array([1e-3, 2e-3])),
        strict=True,
    ):
        np.testing.assert_array_equal(got, expected)
