r"""Distance rows: the predicted configurations kept clear of obstacles (and of the robot itself).

At every control instant :math:`b_i` the scene's pairs are evaluated at the configuration
:math:`\hat q_i` predicted by the previous cycle (where the task (33) is linearised too), at
the time :math:`t + b_i` (moving obstacles), and the nearest pairs give the rows

.. math::  d(\hat q_i) + \nabla d(\hat q_i)^T\,(q(b_i) - \hat q_i) \ge d_{margin},
    \qquad q(b_i) = (L_{0c}\,\xi_0 + F_{0c}\,u)_i,

linear in the QP's variables. A fixed number of rows per instant keeps the QP's structure from
cycle to cycle: the ``pairs_per_instant`` nearest pairs within the scene's reach get a row, the
rest of the block is unbounded (a row the solver ignores).
"""

from __future__ import annotations

import numpy as np

from ..collision.scene import CollisionScene
from ..exceptions import InvalidInputError
from ..model import PredictionModel
from .terms import Cycle, CycleRows, RowBlock


class DistanceRows(CycleRows):
    """Keep every checked pair at least ``margin`` apart at the control instants.

    Args:
        scene: The robot's bodies, the obstacles and the pairs.
        margin: d_margin [m].
        pairs_per_instant: Rows per control instant: the nearest pairs get them.
    """

    def __init__(self, scene: CollisionScene, margin: float, pairs_per_instant: int = 4) -> None:
        if not isinstance(scene, CollisionScene):
            raise InvalidInputError(f"scene must be a CollisionScene, got {type(scene).__name__}")
        margin = float(margin)
        if not (np.isfinite(margin) and margin >= 0.0):
            raise InvalidInputError(f"margin must be a non-negative distance [m], got {margin!r}")
        if (
            isinstance(pairs_per_instant, bool)
            or not isinstance(pairs_per_instant, int)
            or (pairs_per_instant < 1)
        ):
            raise InvalidInputError(
                f"pairs_per_instant must be a positive integer, got {pairs_per_instant!r}"
            )
        self.scene, self.margin = scene, margin
        self.pairs_per_instant = min(pairs_per_instant, scene.n_pairs)

    def __repr__(self) -> str:
        return (
            f"DistanceRows({self.scene.n_pairs} pairs, margin={self.margin}, "
            f"pairs_per_instant={self.pairs_per_instant})"
        )

    def count(self, model: PredictionModel) -> int:
        """C × pairs_per_instant."""
        return model.grid.n_control * self.pairs_per_instant

    def rows(self, cycle: Cycle, model: PredictionModel) -> RowBlock:
        """Row r of block i: ``∇dᵀ (F_0c u)_i ≥ margin − d + ∇dᵀ q̂_i − ∇dᵀ (L_0c ξ0)_i``."""
        ends = model.grid.control_ends
        c, n, per = ends.size, model.n_joints, self.pairs_per_instant
        L0c, F0c = model.at(ends, 0)
        free = L0c @ cycle.state.T  # (c, n): q(b_i) without input
        A = np.zeros((c * per, c * n))
        lower = np.full(c * per, -np.inf)
        q_hat = cycle.linearization  # (c, n)
        found = self.scene.distances(q_hat, cycle.time + ends)  # (c, P), (c, P, n)
        nearest = np.argsort(found.distance, axis=1)[:, :per]  # (c, per): the nearest pairs
        finite = np.isfinite(np.take_along_axis(found.distance, nearest, axis=1))
        for i, r in zip(*np.nonzero(finite), strict=True):
            pair, row = nearest[i, r], i * per + r
            gradient = found.gradient[i, pair]
            A[row] = np.kron(F0c[i], gradient)
            lower[row] = self.margin - found.distance[i, pair] + gradient @ (q_hat[i] - free[i])
        return RowBlock(A, lower, np.full(c * per, np.inf), np.zeros(c * per, bool))
