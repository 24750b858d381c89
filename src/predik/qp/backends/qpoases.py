"""qpOASES (online active set, dense) through CasADi's ``conic`` interface, plugin ``qpoases``."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..problem import QuadraticProgram
from ..solvers import QPSolution, QPSolver, SolverWorkspace, Status, equality_residual
from .soft import expand_soft_rows

_QPOASES_INF = 1e20


class QpoasesSolver(QPSolver):
    """qpOASES through ``casadi.conic``; the solver object is kept while the shape is unchanged.

    CasADi's interface starts qpOASES from the primal and dual guesses given to each call (here
    the previous solution), so every call is an initialisation of qpOASES, not a hot start of
    its active set: the times include that and CasADi's call overhead.

    Args:
        settings: qpOASES options passed to CasADi (default ``printLevel = "none"``), plus
            ``w_soft``, ``rho_soft`` (soft rows, see :mod:`predik.qp.backends.soft`).
    """

    name = "qpoases"

    def __init__(self, settings: dict[str, Any] | None = None) -> None:
        import casadi

        self._casadi = casadi
        options: dict[str, Any] = {"printLevel": "none", "error_on_fail": False}
        options.update(settings or {})
        self.w_soft = float(options.pop("w_soft", 10.0))
        self.rho_soft = float(options.pop("rho_soft", 1e-3))
        self.options = self.settings = options

    def workspace(self) -> QpoasesWorkspace:
        """A CasADi conic solver kept between calls, started from the previous solution."""
        return QpoasesWorkspace(self)


class QpoasesWorkspace(SolverWorkspace):
    """One CasADi ``conic`` object per shape, with the previous primal and dual as the guess.

    ``changed_rows`` is not used: CasADi takes every matrix at each call.
    """

    def __init__(self, solver: QpoasesSolver) -> None:
        self._casadi, self.options = solver._casadi, solver.options
        self.w_soft, self.rho_soft = solver.w_soft, solver.rho_soft
        self.reset()

    def reset(self) -> None:
        """Drop the solver object and the warm-start guesses."""
        self._solver: Any = None
        self._shape: tuple[int, int] | None = None
        self._x0: np.ndarray | None = None
        self._lam: tuple[np.ndarray, np.ndarray] | None = None

    def solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> QPSolution:
        """Solve through ``casadi.conic``."""
        start = time.perf_counter()
        ca = self._casadi
        qp = expand_soft_rows(problem, self.w_soft, self.rho_soft)
        nv, m = qp.H.shape[0], qp.A.shape[0]
        if self._solver is None or self._shape != (nv, m):
            structure = {"h": ca.Sparsity.dense(nv, nv), "a": ca.Sparsity.dense(m, nv)}
            self._solver = ca.conic("qp", "qpoases", structure, self.options)
            self._shape = (nv, m)
            self._x0, self._lam = None, None
        arguments: dict[str, Any] = {
            "h": qp.H,
            "g": qp.g,
            "a": qp.A,
            "lba": np.maximum(qp.lower, -_QPOASES_INF),
            "uba": np.minimum(qp.upper, _QPOASES_INF),
            "lbx": np.maximum(qp.lb, -_QPOASES_INF),
            "ubx": np.minimum(qp.ub, _QPOASES_INF),
        }
        if self._x0 is not None and self._lam is not None:
            arguments.update(x0=self._x0, lam_x0=self._lam[0], lam_a0=self._lam[1])
        result = self._solver(**arguments)
        elapsed = time.perf_counter() - start
        stats = self._solver.stats()
        status: Status = "optimal" if stats.get("success", False) else "failed"
        if "infeasib" in str(stats.get("return_status", "")).lower():
            status = "infeasible"
        raw = {"return_status": str(stats.get("return_status", "")), "iterations": 0}
        x_all = np.array(result["x"], dtype=float).ravel()
        if status == "optimal" and np.isfinite(x_all).all():
            self._x0 = x_all
            self._lam = (
                np.array(result["lam_x"], dtype=float).ravel(),
                np.array(result["lam_a"], dtype=float).ravel(),
            )
            x = x_all[: problem.n_variables]
            residual = equality_residual(problem, x)
            lam = np.concatenate(self._lam)
            return QPSolution(x, status, 0, elapsed, problem.objective(x), raw, residual, lam)
        self.reset()
        return QPSolution(None, status, 0, elapsed, float("nan"), raw)
