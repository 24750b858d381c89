r"""Soft rows as explicit slack variables, for backends that have no soft constraints.

DAQP relaxes a soft row :math:`l_i \le a_i^T x \le u_i` with the penalty
:math:`w\,|s_i| + s_i^2 / (2\rho)` on its violation :math:`s_i`. The same problem for any QP
solver: add :math:`s_i = s_i^+ - s_i^-` with :math:`s_i^\pm \ge 0` and the rows
:math:`l_i \le a_i^T x - s_i^+ + s_i^- \le u_i`, and the cost
:math:`w (s_i^+ + s_i^-) + ((s_i^+)^2 + (s_i^-)^2) / (2\rho)` (at the optimum one of the two is 0,
so the cost is the penalty of the violation). Hard problems pass through unchanged.
"""

from __future__ import annotations

import numpy as np

from ..problem import QuadraticProgram


def expand_soft_rows(
    problem: QuadraticProgram, w_soft: float = 10.0, rho_soft: float = 1e-3
) -> QuadraticProgram:
    """The QP with slacks on its soft rows (DAQP's default penalty ``w_soft``, ``rho_soft``).

    The variables are ``[x; s⁺; s⁻]``: x is the first ``problem.n_variables`` entries of the
    solution. Every row of the result is hard; a hard problem is returned unchanged.
    """
    nx = problem.n_variables
    soft = np.flatnonzero(problem.soft)
    ns = soft.size
    if ns == 0:
        return problem
    nv = nx + 2 * ns
    H = np.zeros((nv, nv))
    H[:nx, :nx] = problem.H
    H[nx:, nx:] = np.eye(2 * ns) / rho_soft
    g = np.concatenate((problem.g, np.full(2 * ns, w_soft)))
    A = np.zeros((problem.A.shape[0], nv))
    A[:, :nx] = problem.A
    A[soft, nx + np.arange(ns)] = -1.0  # s⁺
    A[soft, nx + ns + np.arange(ns)] = 1.0  # s⁻
    lb = np.concatenate((problem.lb, np.zeros(2 * ns)))
    ub = np.concatenate((problem.ub, np.full(2 * ns, np.inf)))
    hard = np.zeros(problem.A.shape[0], dtype=bool)
    return QuadraticProgram(H, g, A, problem.lower, problem.upper, lb, ub, problem.n_eq, hard)
