"""QP backends behind one small interface: a stateless ``solve`` and a warm workspace.

- :meth:`QPSolver.solve` is stateless, as in qpsolvers: every call starts from scratch.
- :meth:`QPSolver.workspace` returns a :class:`SolverWorkspace`, the warm path: it keeps the
  backend's data between calls, so that a sequence of similar problems (one per control cycle)
  costs an update and starts from the previous active set. Its ``solve`` takes an explicit
  ``changed_rows``: the caller states which constraint rows changed since the last call.

:class:`DaqpSolver` is the default backend; the optional ones live in :mod:`predik.qp.backends`
and are imported when first asked for by name.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import import_module
from typing import Any, Literal

import numpy as np
from scipy.linalg import lapack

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
        residual: ``‖A_eq x − b_eq‖`` (Euclidean) at x, the equality residual every backend
            checks before it accepts x (NaN without x). The residuals of the other rows:
            :meth:`QuadraticProgram.violations`.
        multipliers: Lagrange multipliers ``[box (nv); rows (n_eq + n_in)]`` where the backend
            gives them (DAQP does; the sign is positive on an active upper bound), else ``None``.
    """

    x: FloatArray | None
    status: Status
    iterations: int
    solve_time: float
    objective: float
    raw: dict[str, Any]
    residual: float = math.nan
    multipliers: FloatArray | None = field(default=None, repr=False)

    @property
    def found(self) -> bool:
        """True when ``x`` is a solution (``"optimal"`` or ``"soft"``)."""
        return self.x is not None


class SolverWorkspace(ABC):
    """The warm path of a backend: one workspace kept over a sequence of problems.

    A workspace compares each problem with the previous one and updates only what changed,
    starting from the previous solution or active set where the backend can.
    """

    @abstractmethod
    def solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> QPSolution:
        """Solve ``problem``, warm from the previous call.

        Args:
            problem: The QP. Soft rows (``problem.soft``) may be relaxed if the backend can.
            changed_rows: ``r``: the caller states that, since this workspace's previous call,
                only ``g``, ``lower``, ``upper`` and the rows ``A[:r]`` changed (``H``, the box,
                ``A[r:]`` and the soft mask did not), so the backend may skip comparing them.
                ``None`` (default): anything may have changed; the backend compares.
        """

    def reset(self) -> None:  # noqa: B027 - optional: workspaces without state need nothing
        """Forget the warm start: the next call starts from scratch."""


class QPSolver(ABC):
    """A QP backend. Neither ``solve`` nor a workspace raises on infeasibility: it is a status.

    Attributes:
        name: The backend's name in scenario files and :func:`make_solver`.
        settings: Backend options.
    """

    name: str = "abstract"
    settings: dict[str, Any]

    @abstractmethod
    def workspace(self) -> SolverWorkspace:
        """A new warm workspace of this backend, with its settings."""

    def solve(self, problem: QuadraticProgram) -> QPSolution:
        """Solve ``problem`` from scratch (stateless: a fresh workspace each call)."""
        return self.workspace().solve(problem)


_DAQP_INF = 1e30
_DAQP_STATUS: dict[int, Status] = {1: "optimal", 2: "soft", -1: "infeasible"}
_SENSE_EQUALITY, _SENSE_SOFT = 5, 8


class DaqpSolver(QPSolver):
    """DAQP, the dual active-set solver, in its least-distance form (:class:`DaqpWorkspace`).

    Args:
        settings: DAQP settings (``primal_tol``, ``iter_limit``, …). Soft rows are relaxed
            with the penalty ``w_soft·|s| + s²/(2·rho_soft)`` on their violation s. The default
            ``w_soft = 10``, ``rho_soft = 1e-3`` makes relaxation exact for multipliers below 10
            (a soft row is then violated only when nothing satisfies it) while keeping the
            solution smooth from cycle to cycle (docs/design.md, "Soft rows"). The default
            ``primal_tol = 1e-9`` (DAQP's own is 1e-6) keeps a joint that rests on a bound
            within it to rounding: with 1e-6 it may sit 3e-7 rad beyond.
    """

    name = "daqp"

    def __init__(self, settings: dict[str, Any] | None = None) -> None:
        import daqp

        self._daqp = daqp
        self.settings = {"w_soft": 10.0, "rho_soft": 1e-3, "primal_tol": 1e-9}
        self.settings.update(settings or {})

    def workspace(self) -> DaqpWorkspace:
        """A reusable ``daqp.Model`` with this solver's settings."""
        return DaqpWorkspace(self._daqp, self.settings)


class DaqpWorkspace(SolverWorkspace):
    r"""One ``daqp.Model`` kept over a sequence of QPs, fed in least-distance (LDP) form.

    DAQP works on the least-distance problem of the QP: with the Cholesky factor
    :math:`H = R^T R` and :math:`v = R x`, the QP is
    :math:`\min \tfrac12 \|v\|^2 + (R^{-T} g)^T v` subject to the rows
    :math:`[R^{-1}; A R^{-1}]\,v` within ``[lb; lower]``, ``[ub; upper]``. DAQP recomputes
    :math:`A R^{-1}` in full (``O(m n²)``) whenever ``A`` or ``H`` changes; this class does the
    transformation itself and passes DAQP the identity Hessian, for which DAQP's update is only
    ``O(m n)``. ``H`` is factorised once and kept while it does not change; only the rows of ``A``
    that changed are transformed again (for the predictive controller, the task rows (33)). The
    active set of the previous call is the warm start, also after an infeasible call (a fallback
    ladder meets an infeasible QP every cycle of a fallback stretch: setting DAQP up again each
    time cost more than the solve, and its last working set makes the next verdict quicker).
    Any other failure drops the workspace.
    """

    def __init__(self, daqp: Any, settings: dict[str, Any]) -> None:
        self._daqp = daqp
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        """Drop the ``daqp.Model``; the next call sets DAQP up from scratch."""
        self._model: Any = None
        self._signature: tuple[Any, ...] | None = None
        self._stale = 0  # leading rows of self._A not mirrored (transformed without a copy)

    def solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> QPSolution:
        """Set up (first call, or a new structure) or update, then solve."""
        start = time.perf_counter()
        try:
            if changed_rows is not None and self._model is not None:
                self._update_rows(problem, changed_rows)
            else:
                signature = (
                    problem.n_variables,
                    problem.A.shape[0],
                    problem.n_eq,
                    problem.soft.tobytes(),
                )
                if signature != self._signature or self._model is None:
                    flag = self._setup(problem)
                    if flag < 0:
                        self.reset()
                        return _failure(start, {"setup_exitflag": int(flag)})
                    self._signature = signature
                else:
                    self._update(problem)
            v, fval, exitflag, info = self._model.solve()
        except (ValueError, RuntimeError, TypeError, np.linalg.LinAlgError) as error:
            self.reset()
            return _failure(start, {"exception": repr(error)})
        status = _DAQP_STATUS.get(exitflag, "failed")
        iterations = info["iterations"]
        raw = {"exitflag": exitflag, "iterations": iterations}
        if status == "optimal" or status == "soft":
            solution = self._Rinv @ v  # x = R^{-1} v
            elapsed = time.perf_counter() - start
            residual = equality_residual(problem, solution)
            missed = _equality_status(problem, solution, residual)
            if missed is None:
                # The rows of the LDP form are those of the QP in v = R x: same multipliers.
                return QPSolution(
                    solution, status, iterations, elapsed, fval, raw, residual, info["lam"]
                )
            status = missed
        if status != "infeasible":  # infeasible: DAQP's workspace stays valid
            self.reset()
        return QPSolution(None, status, iterations, time.perf_counter() - start, math.nan, raw)

    def _setup(self, problem: QuadraticProgram) -> int:
        """Factorise H, transform every row, allocate the buffers and set DAQP up."""
        nv, n_rows = problem.n_variables, problem.A.shape[0]
        self._H = problem.H.copy()
        R = np.linalg.cholesky(self._H).T  # upper triangular, H = R^T R
        self._Rinv = _inverse_upper(R)  # (nv, nv), upper triangular
        self._A = problem.A.copy()
        self._M = np.empty((nv + n_rows, nv))  # LDP rows: box first, then A
        self._M[:nv] = self._Rinv
        np.matmul(self._A, self._Rinv, out=self._M[nv:])
        self._f = problem.g @ self._Rinv  # R^{-T} g, (nv,)
        self._bupper = np.empty(nv + n_rows)
        self._blower = np.empty(nv + n_rows)
        self._bupper_rows, self._blower_rows = self._bupper[nv:], self._blower[nv:]  # views
        self._stale = 0  # every row of self._A mirrors M again
        self._write_bounds(problem)
        sense = np.zeros(nv + n_rows, dtype=np.int32)
        sense[nv : nv + problem.n_eq] = _SENSE_EQUALITY
        sense[nv:][problem.soft] = _SENSE_SOFT
        self._model = self._daqp.Model()
        self._model.settings = self.settings
        flag = self._model.setup(np.eye(nv), self._f, self._M, self._bupper, self._blower, sense)
        return int(flag[0] if isinstance(flag, tuple) else flag)

    def _update_rows(self, problem: QuadraticProgram, changed_rows: int) -> None:
        """The explicit update: only ``g``, the rows' bounds and ``A[:changed_rows]`` changed.

        Those rows are transformed without comparing them first (they change every cycle), and
        ``self._A`` is then not their mirror: a later compared update transforms them again.
        The box is unchanged: only the rows' bounds are written.
        """
        if changed_rows:
            nv = self._f.shape[0]
            np.matmul(problem.A[:changed_rows], self._Rinv, out=self._M[nv : nv + changed_rows])
            self._stale = max(self._stale, changed_rows)
        self._send(problem, bool(changed_rows), box=False)

    def _update(self, problem: QuadraticProgram) -> None:
        """Compare with the previous problem; pass DAQP what changed (LDP rows where A did)."""
        nv = problem.n_variables
        if self._stale:  # rows transformed without a copy: transform them again
            stale, self._stale = self._stale, 0
            self._A[:stale] = problem.A[:stale]
            np.matmul(self._A[:stale], self._Rinv, out=self._M[nv : nv + stale])
            forced = True
        else:
            forced = False
        if not np.array_equal(problem.H, self._H):
            self._H[:] = problem.H
            R = np.linalg.cholesky(self._H).T
            self._Rinv[:] = _inverse_upper(R)
            self._A[:] = problem.A
            self._M[:nv] = self._Rinv
            np.matmul(self._A, self._Rinv, out=self._M[nv:])
            changed = True
        else:
            changed = self._refresh_rows(problem) or forced
        self._send(problem, changed)

    def _send(self, problem: QuadraticProgram, changed: bool, box: bool = True) -> None:
        """Transform the gradient, write the bounds and update DAQP (with M if ``changed``).

        ``box=False``: the box is unchanged, only the rows' bounds are written.
        """
        np.matmul(problem.g, self._Rinv, out=self._f)
        self._write_bounds(problem, box)
        if changed:
            self._model.update(f=self._f, A=self._M, bupper=self._bupper, blower=self._blower)
        else:
            self._model.update(f=self._f, bupper=self._bupper, blower=self._blower)

    def _refresh_rows(self, problem: QuadraticProgram) -> bool:
        """Transform again the rows of A that changed since the last call; True if any did.

        The equality rows (the task rows of the predictive controller) are compared and
        transformed as one block; the inequality rows are compared as a whole first, which is
        the cheap test that they did not change.
        """
        A, nv, n_eq = problem.A, problem.n_variables, problem.n_eq
        changed = False
        if n_eq and not np.array_equal(A[:n_eq], self._A[:n_eq]):
            self._A[:n_eq] = A[:n_eq]
            np.matmul(self._A[:n_eq], self._Rinv, out=self._M[nv : nv + n_eq])
            changed = True
        if np.array_equal(A[n_eq:], self._A[n_eq:]):
            return changed
        rows = n_eq + np.flatnonzero(np.not_equal(A[n_eq:], self._A[n_eq:]).any(axis=1))
        self._A[rows] = A[rows]
        self._M[nv + rows] = self._A[rows] @ self._Rinv
        return True

    def _write_bounds(self, problem: QuadraticProgram, box: bool = True) -> None:
        """``[lb; lower]`` and ``[ub; upper]`` with infinities clipped to DAQP's 1e30.

        ``box=False`` writes only the rows' part (the box is known to be unchanged).
        """
        if box:
            nv = problem.n_variables
            np.minimum(problem.ub, _DAQP_INF, out=self._bupper[:nv])
            np.maximum(problem.lb, -_DAQP_INF, out=self._blower[:nv])
        np.minimum(problem.upper, _DAQP_INF, out=self._bupper_rows)
        np.maximum(problem.lower, -_DAQP_INF, out=self._blower_rows)


def _inverse_upper(R: FloatArray) -> FloatArray:
    """R^{-1} of an upper triangular R, by LAPACK's triangular inverse.

    A fifth of the time of a general solve against I for 70 variables: the fallback rung with
    the task as a penalty changes H, and pays it, every cycle.
    """
    inverse, info = lapack.dtrtri(R, lower=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"the Cholesky factor of H is singular (dtrtri info {info})")
    return np.asarray(inverse)


def _failure(start: float, raw: dict[str, Any]) -> QPSolution:
    return QPSolution(None, "failed", 0, time.perf_counter() - start, math.nan, raw)


def equality_residual(problem: QuadraticProgram, x: FloatArray) -> float:
    """``‖A_eq x − b_eq‖`` (Euclidean; NaN if x is not finite), 0 without equality rows."""
    n_eq = problem.n_eq
    if n_eq == 0:
        return 0.0 if math.isfinite(x.sum()) else math.nan
    residual = problem.A[:n_eq] @ x
    residual -= problem.upper[:n_eq]
    return math.sqrt(residual @ residual)


def _equality_status(problem: QuadraticProgram, x: FloatArray, residual: float) -> Status | None:
    """``"infeasible"`` if x misses the equality rows, ``"failed"`` if x is not finite, else None.

    Missing means ``‖A_eq x - b‖ > 1e-6 sqrt(1 + ‖b‖²)`` (Euclidean norms), which bounds every
    row's residual by the same. DAQP reports an equality row whose left-hand side is zero (in
    the predictive controller, a singular Jacobian row, e.g. an arm stretched straight) as met
    whatever its right-hand side; the problem is then infeasible, and must be reported so. A NaN
    in x makes the residual NaN, which fails the test too.
    """
    if problem.n_eq == 0:
        return None if math.isfinite(residual) else "failed"
    rhs = problem.upper[: problem.n_eq]
    if residual * residual <= 1e-12 * (1.0 + rhs @ rhs):
        return None
    return "infeasible" if np.isfinite(x).all() else "failed"


# Every backend by name, as "module:class" (the optional ones are imported on first use, so
# the core of predik needs none of their libraries); register_solver adds user backends.
_BACKENDS: dict[str, str] = {
    "daqp": "predik.qp.solvers:DaqpSolver",
    "osqp": "predik.qp.backends.osqp:OsqpSolver",
    "proxqp": "predik.qp.backends.proxqp:ProxqpSolver",
    "qpoases": "predik.qp.backends.qpoases:QpoasesSolver",
}
_REGISTERED: dict[str, type[QPSolver]] = {}


def register_solver(name: str, factory: type[QPSolver]) -> None:
    """Make a backend available by name to :func:`make_solver` and the scenario files."""
    _REGISTERED[name] = factory


def available_solvers() -> tuple[str, ...]:
    """Names accepted by :func:`make_solver`."""
    return tuple(sorted({*_BACKENDS, *_REGISTERED}))


def make_solver(name: str = "daqp", settings: dict[str, Any] | None = None) -> QPSolver:
    """Instantiate a backend by name.

    Raises:
        InvalidInputError: The name is unknown, or a setting (:func:`check_settings`).
        ImportError: The backend's library is not installed (the ``bench`` extra has them).
    """
    check_settings(name, settings or {})
    factory = _REGISTERED.get(name)
    if factory is None:
        module, attribute = _BACKENDS[name].split(":")
        factory = getattr(import_module(module), attribute)
    return factory(settings)  # type: ignore[call-arg]


# The settings of predik's backends: name -> the Python types its value may take (an empty
# tuple: not checked). Read from each library where it lists them, so that a new release's
# settings are known; w_soft and rho_soft are the soft-row penalty of every backend.
SettingTypes = dict[str, tuple[type, ...]]
_NUMBER: tuple[type, ...] = (int, float)
_PENALTY: SettingTypes = {"w_soft": _NUMBER, "rho_soft": _NUMBER}
_WANTED = {
    _NUMBER: "a number",
    (int,): "an integer",
    (int, bool): "an integer or true/false",
    (bool,): "true or false",
    (str,): "a string",
}


def _types_of(default: Any, integer: tuple[type, ...] = (int,)) -> tuple[type, ...]:
    """The accepted types of a setting whose default is ``default`` (() for an enum)."""
    if isinstance(default, bool):
        return (bool,)
    if isinstance(default, int):
        return integer
    if isinstance(default, float):
        return _NUMBER
    return (str,) if isinstance(default, str) else ()


def _daqp_settings() -> SettingTypes:
    import daqp

    return {key: _types_of(value) for key, value in daqp.Model().settings.items()}


def _osqp_settings() -> SettingTypes:
    import osqp

    solver = osqp.OSQP()
    defaults = solver.ext.OSQPSettings()
    solver.ext.osqp_set_default_settings(defaults)
    names = (name for name in dir(defaults) if not name.startswith("_"))
    # OSQP's flags (polishing, verbose, …) are integers: true and false are accepted too.
    found = {name: _types_of(getattr(defaults, name), (int, bool)) for name in names}
    return {**found, **_PENALTY, "warm": (bool,)}


def _proxqp_settings() -> SettingTypes:
    return {"eps_abs": _NUMBER, **_PENALTY, "warm": (bool,)}


def _qpoases_settings() -> SettingTypes:
    import casadi

    kinds = {"OT_DOUBLE": _NUMBER, "OT_INT": (int,), "OT_BOOL": (bool,), "OT_STRING": (str,)}
    found = {
        name: kinds.get(casadi.conic_option_type("qpoases", name), ())
        for name in casadi.conic_options("qpoases")
    }
    return {**found, "error_on_fail": (bool,), **_PENALTY}


_SETTINGS: dict[str, Callable[[], SettingTypes]] = {
    "daqp": _daqp_settings,
    "osqp": _osqp_settings,
    "proxqp": _proxqp_settings,
    "qpoases": _qpoases_settings,
}


def check_settings(name: str, settings: Mapping[str, Any]) -> None:
    """Refuse an unknown backend, or a setting it does not take or of the wrong type.

    The settings of a backend added with :func:`register_solver`, or whose library is not
    installed (:func:`make_solver` says so), are not checked.

    Raises:
        InvalidInputError: The message names the backend, the setting and the allowed ones.
    """
    if name not in _REGISTERED and name not in _BACKENDS:
        raise InvalidInputError(
            f"unknown QP solver {name!r}; available: {', '.join(available_solvers())}"
        )
    if name in _REGISTERED or not settings:
        return
    try:
        known = _SETTINGS[name]()
    except ImportError:
        return
    for key, value in settings.items():
        if key not in known:
            raise InvalidInputError(
                f"unknown key {key!r} in solver_settings of the QP solver {name!r}; its "
                f"settings: {', '.join(sorted(known))}"
            )
        types = known[key]
        # bool is an int in Python: a flag is accepted only where the setting is one.
        wrong = not isinstance(value, types) or (isinstance(value, bool) and bool not in types)
        if types and (wrong or (isinstance(value, float) and math.isnan(value))):
            raise InvalidInputError(
                f"solver_settings.{key} of the QP solver {name!r} must be {_WANTED[types]}, "
                f"got {value!r}"
            )
        _check_setting_range(name, key, value)


_C_INT = (-(2**31), 2**31 - 1)  # the backends' integer settings are C ints
_ITERATION_LIMITS = {"daqp": "iter_limit", "osqp": "max_iter"}


def _check_setting_range(name: str, key: str, value: Any) -> None:
    """Refuse an integer setting a C int cannot hold, and an iteration limit below 1.

    Both would run and solve nothing: the backend wraps 2**40 round to 0, and a solver that
    may take no iteration fails every cycle (every cycle a FAULT, the arm held still).
    """
    if isinstance(value, bool) or not isinstance(value, int):
        return
    lo, hi = _C_INT
    if not lo <= value <= hi:
        raise InvalidInputError(
            f"solver_settings.{key} of the QP solver {name!r} must be an integer in "
            f"[{lo}, {hi}] (a C int), got {value!r}"
        )
    if _ITERATION_LIMITS.get(name) == key and value < 1:
        raise InvalidInputError(
            f"solver_settings.{key} of the QP solver {name!r} must be at least 1 (the "
            f"iterations a solve may take), got {value!r}: no cycle would be solved"
        )


def solve_qp(problem: QuadraticProgram, solver: str | QPSolver = "daqp") -> FloatArray:
    """Solve a QP once with ``solver`` (a name or a backend instance) and return x.

    Raises:
        InfeasibleProblemError: The hard constraints admit no solution (carries the problem).
        SolverError: The backend failed otherwise.
        InvalidInputError: ``problem`` is not a :class:`QuadraticProgram`.
    """
    if not isinstance(problem, QuadraticProgram):
        raise InvalidInputError(
            f"problem must be a QuadraticProgram, got {type(problem).__name__}; build one with "
            "QuadraticProgram.from_matrices(...)"
        )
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
