"""The QP data object and its solver backends."""

from .problem import QuadraticProgram
from .solvers import (
    DaqpSolver,
    DaqpWorkspace,
    QPSolution,
    QPSolver,
    SolverWorkspace,
    available_solvers,
    make_solver,
    register_solver,
    solve_qp,
)

__all__ = [
    "DaqpSolver",
    "DaqpWorkspace",
    "QPSolution",
    "QPSolver",
    "QuadraticProgram",
    "SolverWorkspace",
    "available_solvers",
    "make_solver",
    "register_solver",
    "solve_qp",
]
