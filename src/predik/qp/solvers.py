"""QP backends behind one small interface.

:class:`DaqpSolver` (the default) keeps one ``daqp.Model`` workspace for the whole run: the first
call sets it up, later calls only update the data, which keeps the active set of the previous
cycle as the warm start. Other backends implement :class:`QPSolver` the same way.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..exceptions import InfeasibleProblemError, InvalidInputError, SolverError
from ..validation import FloatArray
from .problem import QuadraticProgram

Status = Literal["optimal", "soft", "infeasible", "failed"]


@dataclass
class QPSolution:
    """What a backend returns.

    Attributes:
        x: The solution, or ``None`` when ``status`` is ``"infeasible"`` or ``"failed"``.
        status: ``"optimal"``; ``"soft"`` (optimal after relaxing some soft rows);
            ``"infeasible"``; ``"failed"`` (iteration limit, numerical trouble, exception).
        iterations: Solver iterations.
        solve_time: Wall-clock time of the backend call [s].
        objective: ½xᵀHx + gᵀx at x (NaN without x).
        raw: Backend-specific output (exit flag, message), for investigation.
    """

    x: FloatArray | None
    status: Status
    iterations: int
    solve_time: float
    objective: float
    raw: dict[str, Any]

    @property
    def found(self) -> bool:
        """True when ``x`` is a solution (``"optimal"`` or ``"soft"``)."""
        return self.x is not None


class QPSolver(ABC):
    """A QP backend. ``solve`` never raises on infeasibility: it reports it in the status."""

    name: str = "abstract"

    @abstractmethod
    def solve(self, problem: QuadraticProgram) -> QPSolution:
        """Solve ``problem``; soft rows (``problem.soft``) may be relaxed if the backend can."""

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless backends need nothing
        """Forget any warm-start state."""


_DAQP_INF = 1e30
_DAQP_STATUS: dict[int, Status] = {1: "optimal", 2: "soft", -1: "infeasible"}
_SENSE_EQUALITY, _SENSE_SOFT = 5, 8


class DaqpSolver(QPSolver):
    """DAQP (dual active set) through its reusable ``daqp.Model``.

    Args:
        settings: DAQP settings (``primal_tol``, ``iter_limit``, …). Soft rows are relaxed
            with the penalty ``w_soft·|s| + s²/(2·rho_soft)`` on their violation s. The default
            ``w_soft = 10``, ``rho_soft = 1e-3`` makes relaxation exact for multipliers below 10
            (a soft row is then violated only when nothing satisfies it) while keeping the
            solution smooth from cycle to cycle: with an exact penalty 1e3 times larger the
            paper's k = 2 run chatters between ±100 rad/s² (DESIGN.md §3, measured).
    """

    name = "daqp"

    def __init__(self, settings: dict[str, Any] | None = None) -> None:
        import daqp

        self._daqp = daqp
        self.settings: dict[str, Any] = {"w_soft": 10.0, "rho_soft": 1e-3}
        self.settings.update(settings or {})
        self._model: Any = None
        self._signature: tuple[Any, ...] | None = None

    def reset(self) -> None:
        """Drop the workspace; the next call sets DAQP up from scratch."""
        self._model = None
        self._signature = None

    def solve(self, problem: QuadraticProgram) -> QPSolution:
        """Set up (first call, or a new structure) or update, then solve."""
        nv = problem.n_variables
        bupper = np.minimum(np.concatenate((problem.ub, problem.upper)), _DAQP_INF)
        blower = np.maximum(np.concatenate((problem.lb, problem.lower)), -_DAQP_INF)
        signature = (nv, problem.A.shape[0], problem.n_eq, problem.soft.tobytes())
        start = time.perf_counter()
        try:
            if signature != self._signature or self._model is None:
                sense = np.zeros(nv + problem.A.shape[0], dtype=np.int32)
                sense[nv : nv + problem.n_eq] = _SENSE_EQUALITY
                sense[nv:][problem.soft] = _SENSE_SOFT
                self._model = self._daqp.Model()
                self._model.settings = self.settings
                flag = self._model.setup(problem.H, problem.g, problem.A, bupper, blower, sense)
                flag = flag[0] if isinstance(flag, tuple) else flag
                if flag < 0:
                    self.reset()
                    return self._failure(start, {"setup_exitflag": int(flag)})
                self._signature = signature
            else:
                self._model.update(
                    H=problem.H, f=problem.g, A=problem.A, bupper=bupper, blower=blower
                )
            x, fval, exitflag, info = self._model.solve()
        except (ValueError, RuntimeError, TypeError) as error:
            self.reset()
            return self._failure(start, {"exception": repr(error)})
        elapsed = time.perf_counter() - start
        status = _DAQP_STATUS.get(int(exitflag), "failed")
        raw = {"exitflag": int(exitflag), "iterations": int(info["iterations"])}
        if status in ("optimal", "soft"):
            solution = np.array(x, dtype=float)
            if np.isfinite(solution).all():
                return QPSolution(solution, status, raw["iterations"], elapsed, float(fval), raw)
            status = "failed"
        self.reset()
        return QPSolution(None, status, raw["iterations"], elapsed, float("nan"), raw)

    @staticmethod
    def _failure(start: float, raw: dict[str, Any]) -> QPSolution:
        return QPSolution(None, "failed", 0, time.perf_counter() - start, float("nan"), raw)


_SOLVERS: dict[str, type[QPSolver]] = {"daqp": DaqpSolver}


def register_solver(name: str, factory: type[QPSolver]) -> None:
    """Make a backend available by name to :func:`make_solver` and the scenario files."""
    _SOLVERS[name] = factory


def available_solvers() -> tuple[str, ...]:
    """Names accepted by :func:`make_solver`."""
    return tuple(sorted(_SOLVERS))


def make_solver(name: str = "daqp", settings: dict[str, Any] | None = None) -> QPSolver:
    """Instantiate a backend by name."""
    if name not in _SOLVERS:
        raise InvalidInputError(
            f"unknown QP solver {name!r}; available: {', '.join(available_solvers())}"
        )
    return _SOLVERS[name](settings)  # type: ignore[call-arg]


def solve_qp(problem: QuadraticProgram, solver: str | QPSolver = "daqp") -> FloatArray:
    """Solve a QP once and return x, raising on failure.

    Raises:
        InfeasibleProblemError: The hard constraints admit no solution (carries the problem).
        SolverError: The backend failed otherwise.
    """
    backend = make_solver(solver) if isinstance(solver, str) else solver
    solution = backend.solve(problem)
    if solution.x is not None:
        return solution.x
    if solution.status == "infeasible":
        raise InfeasibleProblemError(
            f"QP with {problem.n_variables} variables is infeasible ({backend.name}: "
            f"{solution.raw})",
            problem,
            solution.raw,
        )
    raise SolverError(f"{backend.name} failed: {solution.raw}", problem, solution.raw)
