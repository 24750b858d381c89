"""Optional QP backends, for comparison with DAQP: qpOASES (through CasADi), OSQP and ProxQP.

Importing this package registers them with :func:`~predik.qp.solvers.register_solver`; it
imports none of the solvers themselves, which happens when a backend is first instantiated, so
the core of predik needs none of them (install the ``bench`` extra).
"""

from __future__ import annotations

from ..solvers import register_solver
from .osqp import OsqpSolver
from .proxqp import ProxqpSolver
from .qpoases import QpoasesSolver
from .soft import expand_soft_rows

register_solver(QpoasesSolver.name, QpoasesSolver)
register_solver(OsqpSolver.name, OsqpSolver)
register_solver(ProxqpSolver.name, ProxqpSolver)

__all__ = ["OsqpSolver", "ProxqpSolver", "QpoasesSolver", "expand_soft_rows"]
