"""Every optional backend on QPs with closed-form solutions, and soft rows as slacks."""

from __future__ import annotations

import numpy as np
import pytest

from predik.qp.problem import QuadraticProgram
from predik.qp.solvers import make_solver

BACKENDS = ["daqp", "qpoases", "osqp", "proxqp"]


def equality_qp(rng: np.random.Generator) -> tuple[QuadraticProgram, np.ndarray]:
    """min ½xᵀHx + gᵀx s.t. Ax = b: the KKT system gives x (scipy-free closed form)."""
    n, m = 6, 2
    B = rng.standard_normal((n, n))
    H = B @ B.T + n * np.eye(n)
    g, A, b = rng.standard_normal(n), rng.standard_normal((m, n)), rng.standard_normal(m)
    kkt = np.block([[H, A.T], [A, np.zeros((m, m))]])
    x = np.linalg.solve(kkt, np.concatenate((-g, b)))[:n]
    return QuadraticProgram.from_matrices(H, g, A_eq=A, b_eq=b), x


@pytest.mark.parametrize("name", BACKENDS)
def test_backend_solves_equality_qp(name: str) -> None:
    pytest.importorskip(
        {"qpoases": "casadi", "osqp": "osqp", "proxqp": "proxsuite"}.get(name, "daqp")
    )
    problem, x = equality_qp(np.random.default_rng(3))
    solver = make_solver(name)
    for _ in range(2):  # first call sets up, the second updates / warm-starts
        solution = solver.solve(problem)
        assert solution.status == "optimal"
        assert solution.x is not None
        np.testing.assert_allclose(solution.x, x, atol=1e-5)


@pytest.mark.parametrize("name", BACKENDS)
def test_backend_active_box(name: str) -> None:
    """min ½‖x - c‖² with x <= 1: the solution is min(c, 1) componentwise."""
    pytest.importorskip(
        {"qpoases": "casadi", "osqp": "osqp", "proxqp": "proxsuite"}.get(name, "daqp")
    )
    c = np.array([2.0, -0.5, 0.3])
    problem = QuadraticProgram.from_matrices(np.eye(3), -c, ub=np.ones(3))
    solution = make_solver(name).solve(problem)
    assert solution.x is not None
    np.testing.assert_allclose(solution.x, np.minimum(c, 1.0), atol=1e-5)


@pytest.mark.parametrize("name", ["qpoases", "osqp", "proxqp"])
def test_soft_row_penalty_as_slacks(name: str) -> None:
    """min ½x² s.t. soft x >= 2: with w = 10, rho = 1e-3 the optimum of
    ½x² + 10 s + s²/(2e-3), s = 2 - x, is x = 2 (the multiplier 2 is below w)."""
    pytest.importorskip({"qpoases": "casadi", "osqp": "osqp", "proxqp": "proxsuite"}[name])
    problem = QuadraticProgram.from_matrices(np.eye(1), np.zeros(1), G=np.eye(1), h_lower=[2.0])
    problem.soft[:] = True
    solution = make_solver(name).solve(problem)
    assert solution.x is not None
    np.testing.assert_allclose(solution.x, [2.0], atol=1e-5)


def test_unknown_backend_message() -> None:
    from predik.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError, match=r"unknown QP solver 'nope'; available: .*daqp"):
        make_solver("nope")


def controller_qps(order: int, cycles: int, keep_every: int) -> tuple[list, list[str]]:
    """QPs of a paper-planar4 run (every keep_every-th cycle) and the status of their cycle."""
    from predik.scenarios.builtin import get_builtin
    from predik.simulation.plant import IntegratorPlant

    scenario = get_builtin("paper-planar4")
    ctrl = scenario.make_controller("predictive", order)
    plant = IntegratorPlant(order, scenario.bounds.n_joints, scenario.sample_time)
    xi = scenario.initial_state(order)
    ctrl.reset(xi)
    problems, statuses = [], []
    for i in range(cycles):
        result = ctrl.step(xi, i * scenario.sample_time)
        if i % keep_every == 0:
            problems.append(ctrl.problem.copy())
            statuses.append(result.status if result.level == 0 else "fallback")
        xi = plant.advance(xi, result.command)
    return problems, statuses


def test_hard_problems_keep_only_optimal_cycles_without_soft_rows() -> None:
    from predik.bench.solvers import hard_problems

    problems, statuses = controller_qps(2, 40, 10)
    statuses[1] = "soft"
    kept, excluded = hard_problems(problems, statuses)
    assert excluded == 1
    assert len(kept) == len(problems) - 1
    assert all(not p.soft.any() for p in kept)
    assert problems[0].soft.any()  # the originals keep their soft tail
    np.testing.assert_array_equal(kept[0].A, problems[0].A)


@pytest.mark.parametrize("name", ["qpoases", "osqp", "proxqp"])
def test_backends_agree_with_daqp_on_hard_controller_qps(name: str) -> None:
    """On the hard QPs of nominal cycles every backend finds DAQP's solution to 1e-6, and it
    meets the task equalities and the bound rows."""
    pytest.importorskip({"qpoases": "casadi", "osqp": "osqp", "proxqp": "proxsuite"}[name])
    from predik.bench.solvers import SETTINGS, hard_problems

    problems, statuses = controller_qps(2, 90, 30)
    kept, _ = hard_problems(problems, statuses)
    assert kept
    daqp_solver, other = make_solver("daqp"), make_solver(name, SETTINGS.get(name))
    for problem in kept:
        x, y = daqp_solver.solve(problem).x, other.solve(problem).x
        assert x is not None
        assert y is not None
        scale = max(1.0, float(np.abs(x).max()))
        assert float(np.abs(y - x).max()) <= 1e-6 * scale
        violations = problem.violations(y)
        assert violations["equality"] <= 1e-6 * scale
        assert violations["inequality_hard"] <= 1e-6 * scale
