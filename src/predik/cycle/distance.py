r"""Distance rows: the predicted configurations kept clear of obstacles (and of the robot itself).

At every control instant :math:`b_i` the scene's pairs are evaluated at the configuration
:math:`\hat q_i` predicted by the previous cycle (where the task (33) is linearised too), at
the time :math:`t + b_i` (moving obstacles), and the nearest pairs give the rows

.. math::  d(\hat q_i) + \nabla d(\hat q_i)^T\,(q(b_i) - \hat q_i) \ge d_{margin},
    \qquad q(b_i) = (L_{0c}\,\xi_0 + F_{0c}\,u)_i,

linear in the QP's variables. Rows at chosen instants τ between and after the control instants
guard the stretches the control instants do not see (a long input step can carry a link through
an obstacle and out again between two of them). They are linearised on the previous cycle's
plan too, read through the control instants: the steps :math:`\hat u = F_{0c}^{-1}(\hat q -
L_{0c}\xi_0)` that reach q̂ from the measured state give :math:`\check q(τ) = L(τ)\xi_0 +
F(τ)\hat u` (for k = 1 the straight line between the q̂; the previous plan itself when the
plant followed it). Rows after the control horizon are soft, as the far bound rows are.

A fixed number of rows per instant keeps the QP's structure from cycle to cycle: the
``pairs_per_instant`` nearest pairs within the scene's reach get a row, the rest of the block
is unbounded (a row the solver ignores).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import compiled as _compiled
from ..collision.bodies import IntArray
from ..collision.scene import CollisionScene
from ..exceptions import InvalidInputError
from ..model import PredictionModel
from ..validation import FloatArray
from .terms import Cycle, CycleRows, RowBlock


class DistanceRows(CycleRows):
    """Keep every checked pair at least ``margin`` apart at the control instants (and others).

    Args:
        scene: The robot's bodies, the obstacles and the pairs.
        margin: d_margin [m].
        pairs_per_instant: Rows per instant: the nearest pairs get them.
        instants: Further instants τ [s] (after now, within the prediction horizon) whose
            predicted configurations get rows too; those after the control horizon are soft.

    Attributes:
        asked: Whether the last :meth:`write` asked the scene (some instant's certificate had
            run out) rather than finding every instant still clear; a cycle that relinearises
            writes more than once, and this is its last write's.
        compiled: Whether :meth:`write` runs the kernels of :mod:`predik.compiled` (numba
            installed and ``scene.compiled``), else NumPy.
    """

    def __init__(
        self,
        scene: CollisionScene,
        margin: float,
        pairs_per_instant: int = 4,
        instants: Sequence[float] = (),
    ) -> None:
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
        extra = np.asarray(instants, dtype=float).ravel()
        if not (np.isfinite(extra).all() and (extra > 0.0).all()):
            raise InvalidInputError(
                f"distance-row instants must be positive times [s], got {list(instants)!r}"
            )
        self.scene, self.margin = scene, margin
        self.pairs_per_instant = min(pairs_per_instant, scene.n_pairs)
        self.instants: FloatArray = np.unique(extra)
        self._model: PredictionModel | None = None
        self.asked = False
        self.compiled = scene.compiled and _compiled.AVAILABLE
        if self.compiled:  # compile (or load numba's cache) now, not in a control cycle
            _warm_up()
        lever_bounds = getattr(scene.bodies, "lever_bounds", None)
        levers = None if lever_bounds is None else lever_bounds()  # (B, n) or None
        shape = (len(scene.bodies.names), scene.bodies.n_joints)
        if levers is not None and np.shape(levers) != shape:
            raise InvalidInputError(
                f"the bodies' lever_bounds() must be one row per body and one column per "
                f"joint {shape}, got shape {np.shape(levers)}"
            )
        # Per pair: how far its two objects can have come closer, per radian of each joint
        # (both bodies' levers for a self pair) and per second (the obstacle's speed bound).
        # The columns: the n joints [m/rad], then the time [m/s]; None: no certificates.
        self._levers: FloatArray | None = None
        if levers is not None:
            self._levers = np.array(
                [
                    [
                        *(levers[p.body] + (0.0 if p.other is None else levers[p.other])),
                        0.0 if p.obstacle is None else scene.obstacles[p.obstacle].speed_bound,
                    ]
                    for p in scene.pairs
                ]
            ).reshape(scene.n_pairs, scene.bodies.n_joints + 1)

    def __repr__(self) -> str:
        return (
            f"DistanceRows({self.scene.n_pairs} pairs, margin={self.margin}, "
            f"pairs_per_instant={self.pairs_per_instant}, instants={self.instants.tolist()})"
        )

    def times(self, model: PredictionModel) -> FloatArray:
        """The instants with rows: the control ends b_i, then :attr:`instants` [s]."""
        horizon = model.grid.prediction_horizon
        if self.instants.size and self.instants[-1] > horizon + 1e-12:
            raise InvalidInputError(
                f"distance-row instant {self.instants[-1]!r} s lies beyond the prediction "
                f"horizon {horizon!r} s; choose instants within it"
            )
        return np.concatenate((model.grid.control_ends, self.instants))

    def count(self, model: PredictionModel) -> int:
        """(C + number of instants) × pairs_per_instant."""
        return self.times(model).size * self.pairs_per_instant

    def soft(self, model: PredictionModel) -> np.ndarray:
        """The rows of instants after the control horizon b_c."""
        after = self.times(model) > model.grid.control_ends[-1] * (1.0 + 1e-12)
        return np.repeat(after, self.pairs_per_instant)

    def _prepare(self, model: PredictionModel) -> None:
        """The model's constant responses at the row instants (once per model)."""
        if self._model is model:
            return
        c = model.grid.n_control
        self._L, self._F = model.at(self.times(model), 0)  # (r, k), (r, c)
        self._L, self._F = np.ascontiguousarray(self._L), np.ascontiguousarray(self._F)
        # q̂ = L_0c ξ0 + F_0c û: F_0c is lower triangular with a positive diagonal.
        self._to_steps = np.linalg.inv(self._F[:c])
        self._times, self._model = self.times(model), model
        self._soft = self.soft(model)
        self._blocks = self._F[:, None, :, None]  # (r, 1, c, 1): F_0c's row of each instant
        self._picks = np.arange(self._times.size)[:, None]
        rows = self._times.size
        self._written = True  # whether the rows' matrix may hold nonzeros
        # Per instant, the last cycle that found no pair within reach: where and when (q, t),
        # and per pair how much closer its objects may come before one is within reach.
        self._certified_at = np.zeros((rows, model.n_joints + 1))
        self._slack = np.full((rows, self.scene.n_pairs), -np.inf)
        self._where = np.empty((rows, model.n_joints + 1))  # (q, t) of each instant
        self._views: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None

    def linearization_points(self, cycle: Cycle, model: PredictionModel) -> FloatArray:
        """q̂_i at the control instants, then q̌(τ) at the further instants, ``(r, n)``."""
        self._prepare(model)
        c = model.grid.n_control
        if not self.instants.size:
            return np.asarray(cycle.linearization)
        free = self._L @ cycle.state.T  # (r, n): q without input
        steps = self._to_steps @ (cycle.linearization - free[:c])  # û, (c, n)
        return np.vstack((cycle.linearization, free[c:] + self._F[c:] @ steps))

    def rows(self, cycle: Cycle, model: PredictionModel) -> RowBlock:
        """Row r of instant i: ``∇dᵀ (F u)_i ≥ margin − d + ∇dᵀ q̂_i − ∇dᵀ (L ξ0)_i``."""
        self._prepare(model)
        rows = self.count(model)
        block = RowBlock(
            np.zeros((rows, model.n_input)),
            np.full(rows, -np.inf),
            np.full(rows, np.inf),
            self._soft,
        )
        self.write(cycle, model, block)
        return block

    def write(self, cycle: Cycle, model: PredictionModel, out: RowBlock) -> None:
        """Write the rows into ``out`` in place (every row unbounded above).

        An instant with no pair within the scene's reach gets rows unbounded below too (rows
        the solver ignores) with a zero matrix. While its configuration and the obstacles have
        moved too little since such a cycle for any pair to have come within reach
        (:meth:`_clear_instants`), the scene is not asked about it again.
        """
        self._prepare(model)
        self.asked = False
        # The workspace writes the changing rows' bounds every cycle: all are rewritten here.
        out.upper[:] = np.inf
        if self.compiled:
            self._write_compiled(cycle, model, out)
            return
        out.lower[:] = -np.inf
        per, n, c = self.pairs_per_instant, model.n_joints, model.grid.n_control
        points = self.linearization_points(cycle, model)  # (r, n)
        where = np.empty((self._times.size, n + 1))  # (q, t) of each instant
        where[:, :n], where[:, n] = points, cycle.time + self._times
        A = out.A.reshape(-1, per, c, n)
        if self._clear_instants(where).all():
            if self._written:
                A[...], self._written = 0.0, False
            return
        # One instant's certificate has run out: the scene is asked about every instant,
        # which renews all certificates at once (a batched evaluation costs about the same
        # for one configuration as for all, so the asking cycles become fewer).
        self.asked = True
        found = self.scene.distances(points, where[:, n])  # (r, P), (r, P, n)
        within = np.isfinite(found.distance).any(axis=1)
        near: slice | IntArray = slice(None)  # every instant, or those with a pair within reach
        distance, gradient = found.distance, found.gradient
        if not within.all():  # certify the others: where they are now, their pairs' bounds
            clear = ~within
            self._certified_at[clear] = where[clear]
            self._slack[clear] = found.separation[clear] - self.scene.reach
            near = np.flatnonzero(within)
            distance, gradient = distance[within], gradient[within]
            if self._written:
                A[...] = 0.0
        self._slack[near] = -np.inf
        self._written = bool(distance.shape[0])
        if not self._written:
            return
        if per < distance.shape[1]:  # the nearest pairs of each instant
            # stable: pairs at the same distance keep the scene's order (as the kernel)
            nearest = np.argsort(distance, axis=1, kind="stable")[:, :per]  # (b, per)
            picks = self._picks[: nearest.shape[0]]
            distance, gradient = distance[picks, nearest], gradient[picks, nearest]
        # Pairs beyond reach have distance inf and a zero gradient (the scene's contract):
        # their rows read lower = −inf, rows the solver ignores.
        A[near] = self._blocks[near] * gradient[:, :, None, :]
        offset = points[near] - self._L[near] @ cycle.state.T  # q̂ − L ξ0, (b, n)
        slack = (gradient @ offset[:, :, None])[..., 0]  # ∇dᵀ(q̂ − L ξ0)
        out.lower.reshape(-1, per)[near] = self.margin - distance + slack

    def _write_compiled(self, cycle: Cycle, model: PredictionModel, out: RowBlock) -> None:
        """:meth:`write` by the kernels of :mod:`predik.compiled` (the same rows)."""
        n = model.n_joints
        if self.instants.size:
            points = _compiled.as_argument(self.linearization_points(cycle, model))
        else:  # the control instants only: q̂ itself
            points = _compiled.as_argument(cycle.linearization)
        where = self._where
        A, lower = self._row_views(out, model)
        if self._levers is None:  # no certificates: the scene is asked every cycle
            where[:, :n], where[:, n] = points, cycle.time + self._times
        elif _compiled.certify(
            points,
            float(cycle.time),  # an int or float32 time would compile another certify
            self._times,
            self._certified_at,
            self._levers,
            self._slack,
            where,
        ):
            lower[...] = -np.inf
            if self._written:
                A[...], self._written = 0.0, False
            return
        self.asked = True
        found = self.scene.distances(points, where[:, n])  # (r, P), (r, P, n)
        self._written = _compiled.distance_rows(
            # as the kernel's arguments: coal's path gives them in another layout
            _compiled.as_argument(found.distance),
            _compiled.as_argument(found.gradient),
            _compiled.as_argument(found.separation),
            float(self.scene.reach),
            where,
            self._certified_at,
            self._slack,
            self._F,
            self._L,
            _compiled.as_argument(cycle.state),
            self.margin,
            A,
            lower,
        )

    def _row_views(self, out: RowBlock, model: PredictionModel) -> tuple[FloatArray, FloatArray]:
        """``out``'s matrix as ``(r, per, c, n)`` and its lower bounds as ``(r, per)``.

        Kept while the workspace hands the same block (every cycle, where it writes in place).
        """
        views = self._views
        if views is None or views[0] is not out.A or views[1] is not out.lower:
            per, c = self.pairs_per_instant, model.grid.n_control
            A = out.A.reshape(-1, per, c, model.n_joints)
            views = self._views = (out.A, out.lower, A, out.lower.reshape(-1, per))
        return views[2], views[3]

    def _clear_instants(self, where: FloatArray) -> np.ndarray:
        """The instants at which no pair can be within reach, by the last cycle that found none.

        A point of body b moves by at most Σ_l R_bl |Δq_l| (the bodies' lever bounds R), an
        obstacle by its speed bound times the time between, so every pair's lower bound (the
        scene's ``separation``: its distance, or its bounding spheres' gap) is at least its
        bound then minus both (both bodies' for a self pair): where that still exceeds the
        reach for every pair, the scene would find nothing within reach.

        Args:
            where: Each instant's configuration and time ``(r, n + 1)``.
        """
        if self._levers is None:
            return np.zeros(self._times.size, dtype=bool)
        moved = np.abs(where - self._certified_at) @ self._levers.T  # (r, P)
        return np.asarray((moved < self._slack).all(axis=1))


def _warm_up() -> None:
    """Run the compiled kernels of :meth:`DistanceRows.write` once on tiny inputs."""
    row = np.zeros((1, 1))
    _compiled.certify(row, 0.0, np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)), row, row)
    found = (row, np.zeros((1, 1, 1)), row, 0.5, np.zeros((1, 2)), np.zeros((1, 2)), row.copy())
    _compiled.distance_rows(*found, row, row, row, 0.0, np.zeros((1, 1, 1, 1)), row.copy())
