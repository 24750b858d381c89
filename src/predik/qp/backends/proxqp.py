"""ProxQP (proximal augmented Lagrangian, dense) through proxsuite's own API."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..problem import QuadraticProgram
from ..solvers import QPSolution, QPSolver, SolverWorkspace, Status, equality_residual
from .soft import expand_soft_rows

_PROXQP_INF = 1e20


class ProxqpSolver(QPSolver):
    """ProxQP's dense solver; the box on x is passed as inequality rows.

    Args:
        settings: ``eps_abs`` (default 1e-9), ``w_soft``, ``rho_soft`` (soft rows, see
            :mod:`predik.qp.backends.soft`) and ``warm`` (default True: keep the workspace and
            start from the previous solution).
    """

    name = "proxqp"

    def __init__(self, settings: dict[str, Any] | None = None) -> None:
        from proxsuite import proxqp

        self._proxqp = proxqp
        options: dict[str, Any] = {"eps_abs": 1e-9}
        options.update(settings or {})
        self.w_soft = float(options.pop("w_soft", 10.0))
        self.rho_soft = float(options.pop("rho_soft", 1e-3))
        self.warm = bool(options.pop("warm", True))
        self.eps_abs = float(options.pop("eps_abs"))
        self.settings = {"eps_abs": self.eps_abs, "warm": self.warm}

    def workspace(self) -> ProxqpWorkspace:
        """A ProxQP dense problem kept between calls (initialised once per shape)."""
        return ProxqpWorkspace(self)


class ProxqpWorkspace(SolverWorkspace):
    """One ProxQP dense problem over QPs of one shape, warm-started from the previous result.

    ``changed_rows`` is not used: ProxQP's update takes every matrix anyway.
    """

    def __init__(self, solver: ProxqpSolver) -> None:
        self._proxqp = solver._proxqp
        self.w_soft, self.rho_soft = solver.w_soft, solver.rho_soft
        self.warm, self.eps_abs = solver.warm, solver.eps_abs
        self.reset()

    def reset(self) -> None:
        """Drop the ProxQP problem."""
        self._qp: Any = None
        self._shape: tuple[int, int, int] | None = None

    def solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> QPSolution:
        """Solve (initialise on the first call or a new shape, else update and warm start)."""
        start = time.perf_counter()
        qp = expand_soft_rows(problem, self.w_soft, self.rho_soft)
        nv, n_eq = qp.H.shape[0], qp.n_eq
        C = np.vstack((np.eye(nv), qp.A[n_eq:]))
        lower = np.maximum(np.concatenate((qp.lb, qp.lower[n_eq:])), -_PROXQP_INF)
        upper = np.minimum(np.concatenate((qp.ub, qp.upper[n_eq:])), _PROXQP_INF)
        A_eq, b_eq = qp.A[:n_eq], qp.upper[:n_eq]
        shape = (nv, n_eq, C.shape[0])
        proxqp = self._proxqp
        if not self.warm or self._qp is None or self._shape != shape:
            self._qp = proxqp.dense.QP(nv, n_eq, C.shape[0])
            self._qp.settings.eps_abs = self.eps_abs
            self._qp.settings.verbose = False
            self._qp.init(qp.H, qp.g, A_eq, b_eq, C, lower, upper)
            self._shape = shape
        else:
            self._qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qp.update(qp.H, qp.g, A_eq, b_eq, C, lower, upper)
        self._qp.solve()
        elapsed = time.perf_counter() - start
        info = self._qp.results.info
        outputs = proxqp.QPSolverOutput
        status: Status
        if info.status == outputs.PROXQP_SOLVED:
            status = "optimal"
        elif info.status == outputs.PROXQP_PRIMAL_INFEASIBLE:
            status = "infeasible"
        else:
            status = "failed"
        iterations = int(info.iter)
        raw: dict[str, Any] = {"status": str(info.status), "iterations": iterations}
        x_all = np.array(self._qp.results.x, dtype=float)
        if status == "optimal" and np.isfinite(x_all).all():
            x = x_all[: problem.n_variables]
            residual = equality_residual(problem, x)
            return QPSolution(x, status, iterations, elapsed, problem.objective(x), raw, residual)
        self.reset()
        return QPSolution(None, status, iterations, elapsed, float("nan"), raw)
