"""OSQP (ADMM, sparse) through its own Python API, warm-started between calls."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..problem import QuadraticProgram
from ..solvers import QPSolution, QPSolver, SolverWorkspace, Status, equality_residual
from .soft import expand_soft_rows

_OSQP_INF = 1e30


class OsqpSolver(QPSolver):
    """OSQP with dense sparsity patterns, so that every call after the first is an update.

    Args:
        settings: OSQP settings; the defaults here are ``eps_abs = eps_rel = 1e-7``, polishing on,
            ``verbose`` off. ``w_soft`` and ``rho_soft`` set the penalty of soft rows (see
            :mod:`predik.qp.backends.soft`); ``warm`` (default True) reuses the workspace and the
            last solution.
    """

    name = "osqp"

    def __init__(self, settings: dict[str, Any] | None = None) -> None:
        import osqp
        import scipy.sparse as sparse

        self._osqp, self._sparse = osqp, sparse
        options: dict[str, Any] = {"eps_abs": 1e-7, "eps_rel": 1e-7, "polishing": True}
        options.update(settings or {})
        self.w_soft = float(options.pop("w_soft", 10.0))
        self.rho_soft = float(options.pop("rho_soft", 1e-3))
        self.warm = bool(options.pop("warm", True))
        options["verbose"] = False
        self.settings = options

    def workspace(self) -> OsqpWorkspace:
        """An OSQP object kept between calls (set up once per shape, then updated)."""
        return OsqpWorkspace(self)


class OsqpWorkspace(SolverWorkspace):
    """One OSQP object over a sequence of QPs of one shape, warm-started from the last solution.

    ``changed_rows`` is not used: OSQP's update takes every value anyway.
    """

    def __init__(self, solver: OsqpSolver) -> None:
        self._osqp, self._sparse = solver._osqp, solver._sparse
        self.settings, self.warm = solver.settings, solver.warm
        self.w_soft, self.rho_soft = solver.w_soft, solver.rho_soft
        self.reset()

    def reset(self) -> None:
        """Drop the OSQP object."""
        self._solver: Any = None
        self._shape: tuple[int, int] | None = None

    def _dense_csc(self, M: np.ndarray) -> Any:
        """CSC matrix that stores every entry (zeros too), so the pattern never changes."""
        rows, cols = M.shape
        indptr = np.arange(0, rows * cols + 1, rows)
        indices = np.tile(np.arange(rows), cols)
        return self._sparse.csc_matrix((M.T.ravel(), indices, indptr), shape=(rows, cols))

    def _upper_csc(self, H: np.ndarray) -> Any:
        """The upper triangle of H (diagonal included) as CSC, every entry stored."""
        n = H.shape[0]
        cols = np.repeat(np.arange(n), np.arange(1, n + 1))
        rows = np.concatenate([np.arange(j + 1) for j in range(n)])
        indptr = np.concatenate(([0], np.cumsum(np.arange(1, n + 1))))
        return self._sparse.csc_matrix((H[rows, cols], rows, indptr), shape=(n, n))

    def solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> QPSolution:
        """Solve (set up on the first call or a new shape, else update the values)."""
        start = time.perf_counter()
        qp = expand_soft_rows(problem, self.w_soft, self.rho_soft)
        nv = qp.H.shape[0]
        A = np.vstack((np.eye(nv), qp.A))
        lower = np.maximum(np.concatenate((qp.lb, qp.lower)), -_OSQP_INF)
        upper = np.minimum(np.concatenate((qp.ub, qp.upper)), _OSQP_INF)
        if not self.warm or self._solver is None or self._shape != A.shape:
            self._solver = self._osqp.OSQP()
            self._solver.setup(
                self._upper_csc(qp.H), qp.g, self._dense_csc(A), lower, upper, **self.settings
            )
            self._shape = A.shape
        else:
            self._solver.update(
                q=qp.g, l=lower, u=upper, Px=self._upper_csc(qp.H).data, Ax=A.T.ravel()
            )
        result = self._solver.solve(raise_error=False)
        elapsed = time.perf_counter() - start
        status_value = result.info.status_val
        statuses = self._osqp.SolverStatus
        status: Status
        if status_value in (statuses.OSQP_SOLVED, statuses.OSQP_SOLVED_INACCURATE):
            status = "optimal"
        elif status_value == statuses.OSQP_PRIMAL_INFEASIBLE:
            status = "infeasible"
        else:
            status = "failed"
        iterations = int(result.info.iter)
        raw: dict[str, Any] = {"status": str(result.info.status), "iterations": iterations}
        if status == "optimal" and result.x is not None and np.isfinite(result.x).all():
            x = np.array(result.x[: problem.n_variables], dtype=float)
            residual = equality_residual(problem, x)
            return QPSolution(x, status, iterations, elapsed, problem.objective(x), raw, residual)
        self.reset()
        return QPSolution(None, status, iterations, elapsed, float("nan"), raw)
