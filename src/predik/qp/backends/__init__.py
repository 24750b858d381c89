"""Optional QP backends, for comparison with DAQP: qpOASES (through CasADi), OSQP and ProxQP.

:func:`~predik.qp.solvers.make_solver` imports them by name on first use; none of their
libraries is imported before a backend is instantiated, so the core of predik needs none of
them (install the ``bench`` extra).
"""

from __future__ import annotations

from .osqp import OsqpSolver, OsqpWorkspace
from .proxqp import ProxqpSolver, ProxqpWorkspace
from .qpoases import QpoasesSolver, QpoasesWorkspace
from .soft import expand_soft_rows

__all__ = [
    "OsqpSolver",
    "OsqpWorkspace",
    "ProxqpSolver",
    "ProxqpWorkspace",
    "QpoasesSolver",
    "QpoasesWorkspace",
    "expand_soft_rows",
]
