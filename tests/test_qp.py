"""The QP object and the DAQP backend on problems with known answers."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from predik import InfeasibleProblemError, InvalidInputError, QuadraticProgram, solve_qp
from predik.qp import DaqpSolver, available_solvers, make_solver


def spd(rng: np.random.Generator, nv: int) -> np.ndarray:
    M = rng.standard_normal((nv, nv))
    return M @ M.T + nv * np.eye(nv)


def kkt(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solution of min ½xᵀHx + gᵀx s.t. Ax = b from the KKT system, solved with numpy."""
    nv, ne = H.shape[0], A.shape[0]
    K = np.block([[H, A.T], [A, np.zeros((ne, ne))]])
    return np.linalg.solve(K, np.concatenate((-g, b)))[:nv]


def test_equality_constrained_least_norm(rng: np.random.Generator) -> None:
    A = rng.standard_normal((3, 7))
    b = rng.standard_normal(3)
    problem = QuadraticProgram.from_matrices(np.eye(7), np.zeros(7), A, b)
    x = solve_qp(problem)
    np.testing.assert_allclose(x, A.T @ np.linalg.solve(A @ A.T, b), atol=1e-10)
    np.testing.assert_allclose(x, np.linalg.pinv(A) @ b, atol=1e-10)


def test_equality_constrained_general(rng: np.random.Generator) -> None:
    H, g = spd(rng, 8), rng.standard_normal(8)
    A, b = rng.standard_normal((4, 8)), rng.standard_normal(4)
    problem = QuadraticProgram.from_matrices(
        H,
        g,
        A,
        b,
        G=rng.standard_normal((5, 8)),
        h_lower=-1e6 * np.ones(5),
        h_upper=1e6 * np.ones(5),
    )
    x = solve_qp(problem)
    np.testing.assert_allclose(x, kkt(H, g, A, b), atol=1e-9)
    assert problem.violations(x)["equality"] < 1e-10


def test_box_active() -> None:
    """min ½‖x - c‖² over a box: x = clip(c)."""
    c = np.array([2.0, -3.0, 0.5, 0.0])
    lb, ub = -np.ones(4), np.ones(4)
    problem = QuadraticProgram.from_matrices(np.eye(4), -c, lb=lb, ub=ub)
    solution = DaqpSolver().solve(problem)
    assert solution.status == "optimal"
    assert solution.x is not None
    np.testing.assert_allclose(solution.x, np.clip(c, lb, ub), atol=1e-12)
    assert solution.objective == pytest.approx(problem.objective(solution.x))


def test_inequality_active_halfspace_projection(rng: np.random.Generator) -> None:
    """min ½‖x - c‖² s.t. aᵀx <= β with c outside: x = c - (aᵀc - β) a / ‖a‖²."""
    a, c = rng.standard_normal(5), rng.standard_normal(5)
    beta = float(a @ c) - 1.0
    problem = QuadraticProgram.from_matrices(np.eye(5), -c, G=a[None, :], h_upper=[beta])
    x = solve_qp(problem)
    np.testing.assert_allclose(x, c - (a @ c - beta) * a / (a @ a), atol=1e-12)


def test_box_plus_equality_active() -> None:
    """min ½‖x‖² s.t. x1 + x2 + x3 = 3, x1 <= 0.5: x = (0.5, 1.25, 1.25)."""
    problem = QuadraticProgram.from_matrices(
        np.eye(3), np.zeros(3), [[1.0, 1.0, 1.0]], [3.0], ub=[0.5, np.inf, np.inf]
    )
    np.testing.assert_allclose(solve_qp(problem), [0.5, 1.25, 1.25], atol=1e-12)


def infeasible_problem() -> QuadraticProgram:
    """x1 + x2 = 3 with 0 <= x <= 1."""
    return QuadraticProgram.from_matrices(
        np.eye(2), np.zeros(2), [[1.0, 1.0]], [3.0], lb=np.zeros(2), ub=np.ones(2)
    )


def test_infeasible_status_and_error() -> None:
    problem = infeasible_problem()
    solution = DaqpSolver().solve(problem)
    assert solution.status == "infeasible"
    assert solution.x is None
    assert not solution.found
    assert np.isnan(solution.objective)
    with pytest.raises(InfeasibleProblemError, match="QP with 2 variables is infeasible") as info:
        solve_qp(problem)
    assert info.value.problem is problem
    assert info.value.solver_output["exitflag"] == -1


def test_soft_rows_are_relaxed() -> None:
    """A soft row in conflict with a hard equality is relaxed; the hard rows still hold."""
    problem = QuadraticProgram.from_matrices(
        np.eye(2),
        np.zeros(2),
        [[1.0, 1.0]],
        [3.0],
        G=[[1.0, 0.0], [0.0, 1.0]],
        h_lower=[-1.0, -1.0],
        h_upper=[1.0, 1.0],
    )
    hard = DaqpSolver().solve(problem)
    assert hard.status == "infeasible"
    problem.soft[1:] = True  # both inequality rows soft
    solution = DaqpSolver().solve(problem)
    assert solution.status == "soft"
    assert solution.x is not None
    violations = problem.violations(solution.x)
    assert violations["equality"] < 1e-9
    assert violations["inequality_hard"] == 0.0
    assert violations["inequality_soft"] > 0.1
    # By symmetry the relaxation is shared: x = (1.5, 1.5).
    np.testing.assert_allclose(solution.x, [1.5, 1.5], atol=1e-9)


def test_solver_warm_start_reuses_model(rng: np.random.Generator) -> None:
    """Same structure, new data: the reused DAQP model still gives the KKT answer."""
    solver = DaqpSolver()
    A = rng.standard_normal((2, 5))
    for _ in range(3):
        H, g, b = spd(rng, 5), rng.standard_normal(5), rng.standard_normal(2)
        problem = QuadraticProgram.from_matrices(
            H, g, A, b, lb=-1e3 * np.ones(5), ub=1e3 * np.ones(5)
        )
        solution = solver.solve(problem)
        assert solution.x is not None
        np.testing.assert_allclose(solution.x, kkt(H, g, A, b), atol=1e-9)


def test_save_load_roundtrip(tmp_path: Path, rng: np.random.Generator) -> None:
    problem = QuadraticProgram.from_matrices(
        spd(rng, 4),
        rng.standard_normal(4),
        rng.standard_normal((1, 4)),
        [0.3],
        G=rng.standard_normal((2, 4)),
        h_lower=[-np.inf, -1.0],
        h_upper=[2.0, np.inf],
        lb=-np.ones(4),
        ub=np.ones(4),
    )
    problem.soft[2] = True
    path = tmp_path / "cycle.npz"
    problem.save(path)
    loaded = QuadraticProgram.load(path)
    for name in ("H", "g", "A", "lower", "upper", "lb", "ub", "soft"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(problem, name))
    assert loaded.n_eq == problem.n_eq == 1
    assert loaded.soft.dtype == bool
    np.testing.assert_array_equal(solve_qp(loaded), solve_qp(problem))


def test_views_and_copy() -> None:
    problem = QuadraticProgram.from_matrices(
        np.eye(2), [1.0, 0.0], [[1.0, 0.0]], [2.0], G=[[0.0, 1.0]], h_upper=[5.0]
    )
    np.testing.assert_array_equal(problem.A_eq, [[1.0, 0.0]])
    np.testing.assert_array_equal(problem.b_eq, [2.0])
    np.testing.assert_array_equal(problem.G, [[0.0, 1.0]])
    np.testing.assert_array_equal(problem.h_lower, [-np.inf])
    assert problem.n_inequalities == 1
    G1, h1 = problem.one_sided()
    np.testing.assert_array_equal(G1, [[0.0, 1.0]])
    np.testing.assert_array_equal(h1, [5.0])
    clone = problem.copy()
    clone.g[0] = 7.0
    assert problem.g[0] == 1.0


def test_from_matrices_copies_inputs() -> None:
    H = np.eye(2)
    problem = QuadraticProgram.from_matrices(H, np.zeros(2))
    H[0, 0] = 5.0
    assert problem.H[0, 0] == 1.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"H": np.ones((2, 3)), "g": np.zeros(2)}, "H must be square, got shape (2, 3)"),
        ({"H": [[1.0, 2.0], [0.0, 1.0]], "g": np.zeros(2)}, "H must be symmetric"),
        ({"H": np.eye(2), "g": np.zeros(3)}, "g must have shape (2,), got (3,)"),
        ({"H": np.eye(2), "g": [0.0, np.nan]}, "g contains NaN at index (1,)"),
        (
            {"H": np.eye(2), "g": np.zeros(2), "A_eq": np.ones((1, 3)), "b_eq": [1.0]},
            "A_eq must have shape (*, 2), got (1, 3)",
        ),
        (
            {"H": np.eye(2), "g": np.zeros(2), "A_eq": np.ones((1, 2)), "b_eq": [1.0, 2.0]},
            "b_eq must have shape (1,), got (2,)",
        ),
        (
            {
                "H": np.eye(2),
                "g": np.zeros(2),
                "G": np.ones((1, 2)),
                "h_lower": [2.0],
                "h_upper": [1.0],
            },
            "h_lower[0] = 2.0 exceeds its upper bound 1.0",
        ),
        (
            {"H": np.eye(2), "g": np.zeros(2), "lb": [0.0, 3.0], "ub": [1.0, 2.0]},
            "lb[1] = 3.0 exceeds its upper bound 2.0",
        ),
        ({"H": np.eye(2), "g": np.zeros(2), "ub": [1.0]}, "ub must have shape (2,), got (1,)"),
        ({"H": [[np.inf, 0.0], [0.0, 1.0]], "g": np.zeros(2)}, "H must be finite, got inf"),
    ],
)
def test_from_matrices_validation(kwargs: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(InvalidInputError, match=re.escape(message)):
        QuadraticProgram.from_matrices(**kwargs)


def test_unknown_solver() -> None:
    assert "daqp" in available_solvers()
    with pytest.raises(InvalidInputError, match=re.escape("unknown QP solver 'cplex'; available:")):
        make_solver("cplex")


def test_daqp_reports_a_zero_equality_row_with_a_nonzero_right_hand_side_infeasible() -> None:
    """0·x = 0.3 has no solution. Set up with a regular row, then updated to a zero row (what a
    singular Jacobian row does in the controller), DAQP itself returns "optimal" with an x that
    misses both equalities; the backend must say infeasible."""
    from predik.qp import DaqpSolver, QuadraticProgram

    problem = QuadraticProgram.from_matrices(
        np.eye(3),
        np.ones(3),
        A_eq=[[1.0, 1.0, 0.0], [1.0, -1.0, 0.0]],
        b_eq=[0.5, 0.1],
        lb=-np.ones(3),
        ub=np.ones(3),
    )
    solver = DaqpSolver().workspace()  # the update path, as in the controller's cycle
    np.testing.assert_allclose(solver.solve(problem).x, [0.3, 0.2, -1.0], atol=1e-9)
    problem.A[1] = 0.0
    problem.lower[1] = problem.upper[1] = 0.3
    solution = solver.solve(problem)
    assert solution.status == "infeasible"
    assert solution.x is None


@pytest.mark.parametrize("demand", [3e-6, 0.3])
def test_a_small_miss_of_one_equality_among_many_is_reported(demand: float) -> None:
    """One zero row among 16 asking for 3e-6 (above the 1e-6 tolerance): infeasible, however
    many rows the residual is spread over."""
    from predik.qp import DaqpSolver, QuadraticProgram

    rng = np.random.default_rng(3)
    A_eq = rng.standard_normal((16, 24))
    problem = QuadraticProgram.from_matrices(np.eye(24), np.zeros(24), A_eq, np.zeros(16))
    solver = DaqpSolver().workspace()
    assert solver.solve(problem).found
    problem.A[5] = 0.0
    problem.lower[5] = problem.upper[5] = demand
    assert solver.solve(problem).status == "infeasible"


@pytest.mark.parametrize("path", ["stateless", "workspace-updated"])
def test_daqp_solution_carries_the_kkt_multipliers_and_the_equality_residual(path: str) -> None:
    """Stationarity H x + g + [I; A]ᵀ λ = 0 and complementarity (λ ≠ 0 only on active rows)
    from the multipliers DAQP returns, in x (DAQP solves the LDP form in v = R x); the residual
    is ‖A_eq x − b_eq‖ computed here. Also after an explicit update of the changed rows."""
    from predik.qp import DaqpSolver, QuadraticProgram

    rng = np.random.default_rng(1)
    nv = 5
    B = rng.standard_normal((nv, nv))
    H = B @ B.T + np.eye(nv)
    G = rng.standard_normal((3, nv))

    def qp(seed: int) -> QuadraticProgram:
        local = np.random.default_rng(seed)
        return QuadraticProgram.from_matrices(
            H, 5.0 * local.standard_normal(nv), local.standard_normal((1, nv)), [0.2], G,
            -0.1 * np.ones(3), 0.1 * np.ones(3), -0.3 * np.ones(nv), 0.3 * np.ones(nv),
        )  # fmt: skip

    problem = qp(2)
    if path == "stateless":
        solution = DaqpSolver().solve(problem)
    else:
        workspace = DaqpSolver().workspace()
        assert workspace.solve(qp(3)).found
        solution = workspace.solve(problem, changed_rows=problem.n_eq)
    x, lam = solution.x, solution.multipliers
    assert x is not None
    assert lam is not None
    rows = np.vstack((np.eye(nv), problem.A))
    np.testing.assert_allclose(H @ x + problem.g + rows.T @ lam, 0.0, atol=1e-9)
    values = rows @ x
    lower = np.concatenate((problem.lb, problem.lower))
    upper = np.concatenate((problem.ub, problem.upper))
    active = (np.abs(values - lower) < 1e-9) | (np.abs(values - upper) < 1e-9)
    assert (np.abs(lam[~active]) < 1e-12).all()
    assert np.abs(lam[active]).max() > 0.1  # some bound binds in this problem
    expected = float(np.linalg.norm(problem.A_eq @ x - problem.b_eq))
    assert solution.residual == pytest.approx(expected, abs=1e-15)
