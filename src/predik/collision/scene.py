r"""A scene: robot bodies, obstacles, the pairs to check, their distances and gradients.

For every pair the scene asks coal for the signed distance d (negative when the shapes
overlap), the witness points p₁ on the robot body and p₂ on the other object, and the normal
n from p₁ to p₂; the gradient follows from the bodies' point Jacobians
(:mod:`predik.collision.bodies`): :math:`\nabla d = -J_{p_1}^T n` against an obstacle and
:math:`\nabla d = (J_{p_2} - J_{p_1})^T n` between two robot bodies. A broad phase keeps the
checks cheap: a bounding-sphere test (coal's local bounding box radius about its centre) skips
pairs farther apart than the distance that matters (:attr:`CollisionScene.reach`).

**The fast path** (``fast=True``, the default): when every robot body is a capsule or a sphere
(:class:`~predik.collision.bodies.PlanarLinks`, :class:`~predik.collision.urdf.UrdfBodies`
with ``shapes="capsules"``), the pairs with sphere, capsule and half-space obstacles and the
self pairs are computed in closed form for all configurations at once
(:mod:`predik.collision.primitives`), with the bodies' batched point Jacobians
(``point_jacobians``); only box obstacles still go to coal, pair by pair. Its broad phase is
exact: a pair whose distance exceeds ``reach`` reads ``inf`` (gradient zero). Other bodies
(meshes) take the coal path for every pair, which stays the reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.util import find_spec
from typing import Any, NamedTuple

import numpy as np

from ..exceptions import InvalidInputError
from ..validation import FloatArray
from . import primitives
from .bodies import CollisionBodies
from .shapes import HalfSpace, Obstacle

COAL_MISSING = 'obstacles need coal, the [collision] extra: pip install "predik[collision]"'
"""The message of a scene built without coal."""


class Pair(NamedTuple):
    """A checked pair: robot body ``body`` and ``obstacle``, or robot body ``other``."""

    body: int
    obstacle: int | None
    other: int | None

    def label(self, bodies: CollisionBodies, obstacles: Sequence[Obstacle]) -> str:
        """E.g. ``link 2 – sphere 1``."""
        if self.obstacle is not None:
            return f"{bodies.names[self.body]} – {obstacles[self.obstacle].name}"
        assert self.other is not None
        return f"{bodies.names[self.body]} – {bodies.names[self.other]}"


class Distances(NamedTuple):
    """Signed distances of the scene's pairs at one configuration and time.

    Attributes:
        distance: d per pair [m] (negative: overlap; ``inf`` where the broad phase skipped
            the pair), ``(P,)``.
        gradient: ∇d per pair, ``(P, n)`` (zero where skipped).
        separation: Per pair, the lower bound of d that the broad phase compares with the
            scene's reach (a pair whose bound exceeds it reads ``inf``), ``(P,)``: on the fast
            path d itself, on coal's the bounding spheres' gap; ``inf`` for the pairs never
            reported (a fixed body and a fixed obstacle).
    """

    distance: FloatArray
    gradient: FloatArray
    separation: FloatArray


@dataclass
class CollisionScene:
    r"""The robot's bodies, the obstacles and which pairs of them are checked.

    Args:
        bodies: The robot's collision bodies.
        obstacles: Fixed or moving obstacles.
        self_collision: Check the bodies' ``self_pairs`` too.
        reach: Pairs farther apart than this [m] (by a bounding-sphere test; on the fast path
            by their distance) are not computed; their distance reads ``inf``. It must exceed
            the margin by what the arm can move over a horizon; ``inf`` computes every pair.
        fast: Use the closed-form path where every body is a capsule or a sphere (see the
            module); False: coal for every pair.
        compiled: On the fast path, compute the pairs by the compiled kernel of
            :mod:`predik.compiled` where numba (the ``[fast]`` extra) is installed and the
            bodies give their joints' motions; False: the NumPy code, the reference (the same
            numbers to rounding). The bodies' own kinematics follow their own setting
            (``UrdfBodies(..., compiled=False)`` for NumPy joint frames).
    """

    bodies: CollisionBodies
    obstacles: Sequence[Obstacle]
    self_collision: bool = True
    reach: float = 0.5
    fast: bool = True
    compiled: bool = True

    def __post_init__(self) -> None:
        if find_spec("coal") is None:
            raise InvalidInputError(COAL_MISSING)
        if not isinstance(self.bodies, CollisionBodies):
            raise InvalidInputError(
                f"bodies must be CollisionBodies, got {type(self.bodies).__name__}"
            )
        if isinstance(self.obstacles, Obstacle) or not isinstance(self.obstacles, Sequence):
            raise InvalidInputError(
                f"obstacles must be a list of obstacles, got {type(self.obstacles).__name__}"
            )
        self.obstacles = tuple(self.obstacles)
        for index, obstacle in enumerate(self.obstacles):
            if not isinstance(obstacle, Obstacle):
                raise InvalidInputError(
                    f"obstacle {index + 1} must be an Obstacle, got {type(obstacle).__name__}"
                )
            if not obstacle.name:
                kind = type(obstacle).__name__.lower()
                object.__setattr__(obstacle, "name", f"{kind} {index + 1}")
        if isinstance(self.reach, bool | str) or not (float(self.reach) > 0.0):
            raise InvalidInputError(f"reach must be a positive number [m], got {self.reach!r}")
        n_bodies = len(self.bodies.names)
        pairs = [Pair(b, o, None) for b in range(n_bodies) for o in range(len(self.obstacles))]
        if self.self_collision:
            pairs += [Pair(i, None, j) for i, j in self.bodies.self_pairs]
        self.pairs: tuple[Pair, ...] = tuple(pairs)
        # A body fixed to the world and a fixed obstacle (a floor under the base): their
        # distance cannot change and no row could move it, so the pair is never reported.
        fixed = set(getattr(self.bodies, "fixed_bodies", ()))
        self._constant = np.array(
            [
                pair.obstacle is not None
                and pair.body in fixed
                and self.obstacles[pair.obstacle].motion is None
                for pair in self.pairs
            ],
            dtype=bool,
        )
        self._any_constant = bool(self._constant.any())
        # Per obstacle, the bodies whose pair with it is never reported (both fixed).
        self._constant_bodies = [
            [
                p.body
                for p, c in zip(self.pairs, self._constant, strict=True)
                if c and p.obstacle == o
            ]
            for o in range(len(self.obstacles))
        ]
        self._body_shapes = self.bodies.geometries()
        self._obstacle_shapes = [obstacle.geometry() for obstacle in self.obstacles]
        for shape in (*self._body_shapes, *self._obstacle_shapes):
            shape.computeLocalAABB()
        body_spheres = [_local_sphere(shape) for shape in self._body_shapes]
        obstacle_spheres = [_local_sphere(shape) for shape in self._obstacle_shapes]
        self._body_centres = np.array([c for c, _ in body_spheres]).reshape(-1, 3)
        self._body_radii = np.array([r for _, r in body_spheres])
        # A dummy entry at the end keeps the index arrays valid for self pairs (masked out).
        self._obstacle_centres = np.array([c for c, _ in obstacle_spheres] + [np.zeros(3)])
        self._obstacle_radii = np.array([r for _, r in obstacle_spheres] + [0.0])
        self._first = np.array([pair.body for pair in self.pairs], dtype=int)
        self._is_self = np.array([pair.other is not None for pair in self.pairs], dtype=bool)
        self._second_body = np.array([pair.other or 0 for pair in self.pairs], dtype=int)
        self._second_obstacle = np.array(
            [-1 if pair.obstacle is None else pair.obstacle for pair in self.pairs], dtype=int
        )
        import coal

        self._coal = coal
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        segments = primitives.segments_of(self._body_shapes) if self.fast else None
        self._fast_pairs = (
            None
            if segments is None
            else primitives.FastPairs(
                self.bodies,
                segments,
                self.obstacles,
                self.bodies.self_pairs if self.self_collision else (),
                compiled=self.compiled,
            )
        )

    @property
    def fast_path(self) -> bool:
        """Whether :meth:`distances` takes the closed-form path (every body a capsule/sphere)."""
        return self._fast_pairs is not None

    @property
    def compiled_path(self) -> bool:
        """Whether the closed-form path runs the compiled kernel (numba, ``compiled=True``)."""
        return self._fast_pairs is not None and self._fast_pairs.compiled

    @property
    def n_pairs(self) -> int:
        """P, the number of checked pairs."""
        return len(self.pairs)

    def labels(self) -> list[str]:
        """One label per pair."""
        return [pair.label(self.bodies, self.obstacles) for pair in self.pairs]

    def separations(self, q: FloatArray, t: FloatArray) -> FloatArray:
        """A lower bound of every pair's distance at each configuration, ``(m,)`` [m].

        On the fast path the smallest distance itself (every pair, without gradients);
        otherwise the gap of the pairs' bounding spheres (a half-space: the body's sphere's
        height above it), which is what the broad phase compares with :attr:`reach`.
        ``inf`` where there is no pair.
        """
        if self._fast_pairs is not None and not self._fast_pairs.has_coal_pairs:
            configurations = np.atleast_2d(np.asarray(q, dtype=float))
            times = np.broadcast_to(np.asarray(t, dtype=float), (configurations.shape[0],))
            exact = self._fast(configurations, times, gradients=False, reach=np.inf)[2]
            return np.min(exact, axis=1, initial=np.inf)
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        m = configurations.shape[0]
        times = np.broadcast_to(np.asarray(t, dtype=float), (m,))
        rotations, positions = self.bodies.placements(configurations)
        centres = _centres(rotations, positions, self._body_centres)  # (m, B, 3)
        radii = self._body_radii
        gaps = [np.full((m, 1), np.inf)]
        for o, obstacle in enumerate(self.obstacles):
            placed = [obstacle.placement(float(time)) for time in times]
            if isinstance(obstacle, HalfSpace):
                # The plane passes through its point moved by the frame's translation x.
                offset = np.array([obstacle.normal @ (obstacle.point + x) for _, x in placed])
                gap = centres @ obstacle.normal - offset[:, None] - radii
                gap[:, self._constant_bodies[o]] = np.inf
                gaps.append(gap)
                continue
            where = np.array([R @ self._obstacle_centres[o] + x for R, x in placed])  # (m, 3)
            apart = np.linalg.norm(centres - where[:, None], axis=-1)
            gap = apart - radii - self._obstacle_radii[o]
            gap[:, self._constant_bodies[o]] = np.inf
            gaps.append(gap)
        if self.self_collision and self.bodies.self_pairs:
            first, second = np.array(self.bodies.self_pairs).T
            apart = np.linalg.norm(centres[:, first] - centres[:, second], axis=-1)
            gaps.append(apart - radii[first] - radii[second])
        return np.min(np.concatenate(gaps, axis=1), axis=1)

    def distances(
        self, q: FloatArray, t: float | FloatArray = 0.0, gradients: bool = True
    ) -> Distances:
        """Signed distances (and gradients) of every pair at configurations q and times t.

        Args:
            q: One configuration ``(n,)`` or several ``(m, n)``.
            t: The time of each [s] (a scalar: the same for all).
            gradients: Compute ∇d too (else zeros).

        Returns:
            Distances of shape ``(P,)`` (one configuration) or ``(m, P)``, gradients with a
            trailing ``n``; NaN at a configuration or time that is not finite.
        """
        configurations = np.asarray(q, dtype=float)
        if configurations.ndim == 1:
            configurations = configurations[None]
        m = configurations.shape[0]
        times = np.asarray(t, dtype=float)
        if times.shape != (m,):
            times = np.broadcast_to(times, (m,))
        if self._fast_pairs is not None:
            distance, gradient, separation = self._fast(configurations, times, gradients)
        else:
            distance, gradient, separation = self._coal_distances(
                configurations, times, gradients, ~self._constant
            )
        if self._any_constant:
            distance[:, self._constant], gradient[:, self._constant] = np.inf, 0.0
        if not math.isfinite(np.add.reduce(configurations, None) + np.add.reduce(times, None)):
            # A configuration or time that is not finite has no distance (the broad phase
            # would read it as beyond reach): NaN, so that nobody takes it for clear.
            unknown = ~(np.isfinite(configurations).all(axis=1) & np.isfinite(times))
            distance[unknown], gradient[unknown], separation[unknown] = np.nan, np.nan, np.nan
        if np.ndim(q) == 1:
            return Distances(distance[0], gradient[0], separation[0])
        return Distances(distance, gradient, separation)

    def _fast(
        self,
        configurations: FloatArray,
        times: FloatArray,
        gradients: bool,
        reach: float | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The closed-form pairs batched, the box pairs by coal (reach: default the scene's).

        Distances ``(m, P)``, gradients ``(m, P, n)`` and the separations ``(m, P)``.
        """
        assert self._fast_pairs is not None
        distance, gradient, lower = self._fast_pairs.distances(
            configurations, times, gradients, float(self.reach if reach is None else reach)
        )
        if self._fast_pairs.has_coal_pairs:
            boxes = self._fast_pairs.coal_pairs
            by_coal = self._coal_distances(configurations, times, gradients, boxes, lower)
            distance[:, boxes], gradient[:, boxes] = by_coal[0][:, boxes], by_coal[1][:, boxes]
            return distance, gradient, by_coal[2]
        return distance, gradient, self._separation(lower)

    def _separation(self, lower: FloatArray) -> FloatArray:
        """The lower bounds ``(m, P)``, ``inf`` on the pairs never reported."""
        return np.where(self._constant, np.inf, lower) if self._any_constant else lower

    def _coal_distances(
        self,
        configurations: FloatArray,
        times: FloatArray,
        gradients: bool,
        candidates: FloatArray,
        lower: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """coal, pair by pair, for the ``candidates`` ``(P,)`` the bounding spheres keep.

        Distances, gradients and the separations ``(m, P)``: the spheres' gaps of the
        candidates, ``lower`` of the others (the fast path's pairs; without it ``inf``).
        """
        coal = self._coal
        m, n = configurations.shape[0], self.bodies.n_joints
        body_rotations, body_positions = self.bodies.placements(configurations)
        placed = [
            [obstacle.placement(float(time)) for obstacle in self.obstacles] for time in times
        ]
        obstacle_rotations = np.array([[R for R, _ in row] for row in placed]).reshape(m, -1, 3, 3)
        obstacle_positions = np.array([[x for _, x in row] for row in placed]).reshape(m, -1, 3)
        # Broad phase, vectorised: bounding spheres about each shape's local box centre.
        body_centres = _centres(body_rotations, body_positions, self._body_centres)
        obstacle_centres = np.concatenate(  # and the dummy entry of the self pairs
            (
                _centres(obstacle_rotations, obstacle_positions, self._obstacle_centres[:-1]),
                np.zeros((m, 1, 3)),
            ),
            axis=1,
        )
        second_centres = np.where(
            self._is_self[:, None],
            body_centres[:, self._second_body],
            obstacle_centres[:, self._second_obstacle],
        )  # (m, P, 3)
        second_radii = np.where(
            self._is_self,
            self._body_radii[self._second_body],
            self._obstacle_radii[self._second_obstacle],
        )
        with np.errstate(invalid="ignore"):  # an unbounded shape: inf − inf
            gap = (
                np.linalg.norm(body_centres[:, self._first] - second_centres, axis=-1)
                - self._body_radii[self._first]
                - second_radii
            )
        distance = np.full((m, self.n_pairs), np.inf)
        gradient = np.zeros((m, self.n_pairs, n))
        checked = ~(gap > self.reach) & candidates  # NaN (unbounded): checked
        for j, index in zip(*np.nonzero(checked), strict=True):
            pair = self.pairs[index]
            first_pose = coal.Transform3s(
                body_rotations[j, pair.body], body_positions[j, pair.body]
            )
            if pair.other is not None:
                second = self._body_shapes[pair.other]
                second_pose = coal.Transform3s(
                    body_rotations[j, pair.other], body_positions[j, pair.other]
                )
            else:
                assert pair.obstacle is not None
                second = self._obstacle_shapes[pair.obstacle]
                second_pose = coal.Transform3s(
                    obstacle_rotations[j, pair.obstacle], obstacle_positions[j, pair.obstacle]
                )
            self._result.clear()
            distance[j, index] = coal.distance(
                self._body_shapes[pair.body],
                first_pose,
                second,
                second_pose,
                self._request,
                self._result,
            )
            if not gradients:
                continue
            normal = np.asarray(self._result.normal, dtype=float)
            p1 = np.asarray(self._result.getNearestPoint1(), dtype=float)
            row = -normal @ self.bodies.point_jacobian(configurations[j], pair.body, p1)
            if pair.other is not None:
                p2 = np.asarray(self._result.getNearestPoint2(), dtype=float)
                row += normal @ self.bodies.point_jacobian(configurations[j], pair.other, p2)
            gradient[j, index] = row
        bound = np.where(candidates, gap, np.inf if lower is None else lower)
        return distance, gradient, self._separation(bound)


def _centres(rotations: FloatArray, positions: FloatArray, local: FloatArray) -> FloatArray:
    """World centres of the shapes' local bounding boxes, ``(m, B, 3)``."""
    return np.einsum("mbij,bj->mbi", rotations, local) + positions


def _local_sphere(shape: Any) -> tuple[FloatArray, float]:
    """Centre (in the shape's frame) and radius of a sphere around a shape (inf: unbounded)."""
    centre = np.asarray(shape.aabb_center, dtype=float)
    radius = float(shape.aabb_radius)
    return (
        (centre, radius)
        if np.isfinite(centre).all() and np.isfinite(radius)
        else (
            np.zeros(3),
            np.inf,
        )
    )
