"""The QP data object and its solver backends."""

from .problem import QuadraticProgram
from .solvers import (
    DaqpSolver,
    QPSolution,
    QPSolver,
    available_solvers,
    make_solver,
    register_solver,
    solve_qp,
)

__all__ = [
    "DaqpSolver",
    "QPSolution",
    "QPSolver",
    "QuadraticProgram",
    "available_solvers",
    "make_solver",
    "register_solver",
    "solve_qp",
]
