r"""Task scaling in time: slow the progress along the path instead of deforming it.

Beyond the paper (its authors' later work and Drake's DifferentialInverseKinematics do a form
of it). When the cycle's QP is infeasible, the feed-forward velocity of the task constraint (33)
at each control instant is multiplied by a scaling variable :math:`s_i \in [0, 1]`:

.. math::

    J(\hat q_i)\,(F_{1c} u + L_{1c}\xi_0)_i = s_i\,\dot x_d(\sigma_0 + b_i)
        + K e_0 e^{-K b_i},

which is linear in ``[u; s]``. The path (and the CLIK correction toward it) is kept; only the
speed along it drops. The cost gains :math:`w \sum_i \Delta\bar t_i (1 - s_i)` (an exact
penalty, so s stays 1 whenever the bounds allow it) plus a small quadratic term for strict
convexity. The controller advances its task clock σ by :math:`s_1 T` per cycle, so the delay
accumulates while scaled and the task resumes at nominal speed afterwards.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..qp.problem import QuadraticProgram
from ..validation import FloatArray


class ScalingWeights(NamedTuple):
    """Penalties on slowing down.

    Attributes:
        linear: w of the exact penalty ``w Σ Δt̄_i (1 - s_i)`` [cost per second of lost time].
        quadratic: Weight of ``Σ Δt̄_i (1 - s_i)²`` (strict convexity).
    """

    linear: float = 1e4
    quadratic: float = 1e2


def scaled_problem(
    problem: QuadraticProgram,
    feedforward: FloatArray,
    durations: FloatArray,
    soft: np.ndarray,
    weights: ScalingWeights | None = None,
) -> QuadraticProgram:
    """The cycle's QP with one scaling variable per control instant appended to u.

    Args:
        problem: The nominal QP of the cycle (equality rows first, c m of them).
        feedforward: ẋ_d at the control instants, shape ``(c, m)``.
        durations: Δt̄, shape ``(c,)`` [s].
        soft: Soft mask of the rows of the new problem, shape ``(problem.A.shape[0],)``.
        weights: Penalties on ``1 - s``; default :class:`ScalingWeights()`.

    Returns:
        A QP in ``[u; s]`` (``n c + c`` variables) whose solution's last c entries are s.
    """
    weights = ScalingWeights() if weights is None else weights
    c, m = feedforward.shape
    nv, n_eq = problem.n_variables, problem.n_eq
    rows = problem.A.shape[0]
    H = np.zeros((nv + c, nv + c))
    H[:nv, :nv] = problem.H
    H[nv:, nv:] = np.diag(2.0 * weights.quadratic * durations)
    # Gradient of w Σ Δt̄ (1 - s) + q Σ Δt̄ (1 - s)² at s, linear part: -(w + 2q) Δt̄.
    g = np.concatenate((problem.g, -(weights.linear + 2.0 * weights.quadratic) * durations))
    A = np.zeros((rows, nv + c))
    A[:, :nv] = problem.A
    # Equality row (i, a) gets -ẋ_d[i, a] in the column of s_i.
    A[:n_eq, nv:] = -(feedforward[:, :, None] * np.eye(c)[:, None, :]).reshape(c * m, c)
    lower = problem.lower.copy()
    upper = problem.upper.copy()
    lower[:n_eq] -= feedforward.ravel()
    upper[:n_eq] -= feedforward.ravel()
    lb = np.concatenate((problem.lb, np.zeros(c)))
    ub = np.concatenate((problem.ub, np.ones(c)))
    return QuadraticProgram(H, g, A, lower, upper, lb, ub, n_eq, soft)
