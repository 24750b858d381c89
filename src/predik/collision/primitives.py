r"""The fast path: closed-form signed distances of capsules, spheres and half-spaces, batched.

When every robot body is a capsule or a sphere (:class:`~predik.collision.bodies.PlanarLinks`,
:class:`~predik.collision.urdf.UrdfBodies` with ``shapes="capsules"``) the distances of all
pairs at all configurations follow in a few NumPy passes instead of one coal call per pair:

- a sphere is a capsule of zero length, so robot body to sphere or capsule obstacle and robot
  body to robot body are one case, **segment–segment**: the closest points :math:`c_1, c_2` of
  the two axes (the clamped closed form of Ericson, *Real-Time Collision Detection* §5.1.9,
  robust for parallel and zero-length segments), :math:`d = \lVert c_2 - c_1\rVert - r_1 - r_2`
  (exact and signed: negative by the overlap depth), normal :math:`n = (c_2 - c_1)/\lVert c_2 -
  c_1 \rVert` from the body to the other object, witness points :math:`p_1 = c_1 + r_1 n`,
  :math:`p_2 = c_2 - r_2 n`;
- **segment–plane** (a half-space :math:`\nu\cdot x \le h`): the lower end e of the axis,
  :math:`d = \nu\cdot e - h - r`, :math:`n = -\nu`, :math:`p_1 = e - r\nu`, :math:`p_2 = e -
  (\nu\cdot e - h)\nu`; when both ends are at the same height (the axis parallel to the plane)
  the first end (the segment's start) is taken.

**Degenerate normals.** Where the two axes meet (``‖c₂ − c₁‖ ≤ 1e-12`` m: a deep overlap, a
sphere's centre on a capsule's axis) no normal is defined. Two crossing axes take their common
perpendicular :math:`n = u_1 \times u_2 / \lVert u_1 \times u_2 \rVert` (the direction
that separates them, along which d grows; for two links of a planar arm it is z, and the
in-plane gradient is zero as d is locally constant: coal agrees). Parallel axes, or a point
on an axis, take the perpendicular to the robot body's axis :math:`u_1` (the other object's
where the body is a sphere, x where both are) and to the world axis least aligned with it:
:math:`n = u_1 \times e_k / \lVert u_1 \times e_k \rVert`, k = argmin |u₁ₖ| (the highest
index on ties); for a planar arm in z = 0 this is z, so n is the in-plane perpendicular of the
link. Both are
deterministic; coal may pick another normal in the second case.

Boxes have no closed form here: their pairs go to coal (:class:`~predik.collision.scene.
CollisionScene` does that pair by pair, the rest stays batched).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .. import compiled as _compiled
from ..exceptions import InvalidInputError
from ..validation import FloatArray
from .bodies import CollisionBodies
from .shapes import Capsule, HalfSpace, Obstacle, Sphere

# [m]: closer axes than this have no normal of their own; relative: |u1 × u2|² below
# _PARALLEL times |u1|²|u2|² counts as parallel. One definition for both paths.
_DEGENERATE, _PARALLEL = _compiled.DEGENERATE, _compiled.PARALLEL


@dataclass(frozen=True)
class Segments:
    """Capsules (spheres: zero length) in their own frames: axis from ``start`` to ``end``.

    Attributes:
        start: ``(K, 3)`` [m].
        end: ``(K, 3)`` [m].
        radius: ``(K,)`` [m].
    """

    start: FloatArray
    end: FloatArray
    radius: FloatArray


@runtime_checkable
class CapsuleAxes(Protocol):
    """Bodies that give their capsules' axes directly (cheaper than frames and local ends).

    ``axes(q)`` must agree with ``placements(q)`` and the coal capsules of ``geometries()``:
    the ends of each capsule's segment in the world, ``(m, B, 3)`` twice.
    """

    def axes(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World start and end of each body's axis at configurations ``(m, n)``."""
        ...


@runtime_checkable
class NormalJacobians(Protocol):
    """Bodies that give nᵀ J_p directly (cheaper than the Jacobians and a contraction)."""

    def normal_jacobians(
        self, q: FloatArray, bodies: Any, points: FloatArray, normals: FloatArray
    ) -> FloatArray:
        """``nᵀ J_p`` ``(m, P, n)`` of points ``(m, P, 3)`` on bodies ``(P,)``, normals n."""
        ...


@runtime_checkable
class JointMotions(Protocol):
    """Bodies that give their capsules' axes and each joint's world axis and origin.

    That is what the compiled kernel needs: with them ``nᵀ J_p`` is, on joint l that moves the
    body, n · (ω_l × (p − o_l)) (revolute) or n · ω_l (prismatic), which
    :func:`predik.compiled.pair_distances` computes pair by pair.
    """

    def joint_support(self) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]] | None:
        """Whether joint l moves body b ``(B, n)`` and which joints turn ``(n,)``.

        None if the joints' motions do not give the bodies' (mimic joints).
        """
        ...

    def capsule_motions(
        self, q: FloatArray, compiled: bool = True
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Capsule axes and joint motions at configurations ``(m, n)``, all C-contiguous.

        Each capsule's axis start and end ``(m, B, 3)``, each joint's world axis ω_l and
        origin o_l ``(m, n, 3)``.

        ``compiled``: by :mod:`predik.compiled` where numba is installed (else NumPy).
        """
        ...


def segments_of(shapes: list[Any]) -> Segments | None:
    """The shapes' axes and radii if every one is a coal capsule or sphere, else None.

    A coal capsule lies along its frame's z axis, from −halfLength to +halfLength.
    """
    import coal

    starts, ends, radii = [], [], []
    for shape in shapes:
        if isinstance(shape, coal.Capsule):
            half = float(shape.halfLength)
        elif isinstance(shape, coal.Sphere):
            half = 0.0
        else:
            return None
        starts.append((0.0, 0.0, -half))
        ends.append((0.0, 0.0, half))
        radii.append(float(shape.radius))
    return Segments(
        np.array(starts, dtype=float).reshape(-1, 3),
        np.array(ends, dtype=float).reshape(-1, 3),
        np.array(radii, dtype=float),
    )


def place(rotations: FloatArray, positions: FloatArray, local: FloatArray) -> FloatArray:
    """World points ``R x + p`` of local points ``(K, 3)`` in frames ``(..., K, 3, 3)``."""
    return np.einsum("...kij,kj->...ki", rotations, local) + positions


class Closest:
    """Signed distances, normals and axis points of a batch of pairs (vectors ``(..., 3)``).

    Attributes:
        distance: d ``(...)`` [m].
        normal: n ``(..., 3)``, unit, from the first object to the second.
        axis_first: The nearest point c₁ of the first object's axis (its centre: a sphere;
            on a half-space's plane: the projection) ``(..., 3)``.
        axis_second: c₂ of the second's ``(..., 3)``.
        radius_first: r₁ ``(...)`` [m], so that p₁ = c₁ + r₁ n.
        radius_second: r₂ ``(...)`` [m], so that p₂ = c₂ − r₂ n.
    """

    __slots__ = ("axis_first", "axis_second", "distance", "normal", "radius_first", "radius_second")

    def __init__(
        self,
        distance: FloatArray,
        normal: FloatArray,
        axis_first: FloatArray,
        axis_second: FloatArray,
        radius_first: FloatArray,
        radius_second: FloatArray,
    ) -> None:
        self.distance, self.normal = distance, normal
        self.axis_first, self.axis_second = axis_first, axis_second
        self.radius_first, self.radius_second = radius_first, radius_second

    @property
    def first(self) -> FloatArray:
        """The witness point p₁ = c₁ + r₁ n on the first object's surface."""
        return self.axis_first + np.asarray(self.radius_first)[..., None] * self.normal

    @property
    def second(self) -> FloatArray:
        """The witness point p₂ = c₂ − r₂ n on the second object's surface."""
        return self.axis_second - np.asarray(self.radius_second)[..., None] * self.normal


def _einsum_dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.einsum("...i,...i->...", a, b)


# a · b over the last axis: NumPy ≥ 2's vecdot is the cheapest on small arrays.
_dot: Any = getattr(np, "vecdot", _einsum_dot)


def _unit(gap: FloatArray, u: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
    """‖gap‖ and gap / ‖gap‖, the degenerate ones by :func:`_separating` of axes u and v."""
    length = np.sqrt(_dot(gap, gap))
    degenerate = length <= _DEGENERATE
    if not degenerate.any():
        return length, gap / length[..., None]
    normal = gap / np.maximum(length, _DEGENERATE)[..., None]
    u, v = np.broadcast_arrays(u, v)
    return length, np.where(degenerate[..., None], _separating(u, v), normal)


def segment_segment(
    p0: FloatArray,
    p1: FloatArray,
    r1: FloatArray,
    q0: FloatArray,
    q1: FloatArray,
    r2: FloatArray,
) -> Closest:
    """Capsule (axis p0→p1, radius r1) against capsule (q0→q1, r2), elementwise over ``...``.

    See :func:`axes_closest`, which this calls with u = p1 − p0, v = q1 − q0.
    """
    u, v = p1 - p0, q1 - q0
    return axes_closest(p0, u, _inverse_square(u), r1, q0, v, _inverse_square(v), r2)


def _inverse_square(u: FloatArray) -> FloatArray:
    """1/u·u, 0 where u is (numerically) zero."""
    square = _dot(u, u)
    return np.divide(1.0, square, out=np.zeros_like(square), where=square > _DEGENERATE**2)


def axes_closest(
    p0: FloatArray,
    u: FloatArray,
    inverse_u: FloatArray,
    r1: FloatArray,
    q0: FloatArray,
    v: FloatArray,
    inverse_v: FloatArray,
    r2: FloatArray,
) -> Closest:
    """Capsule (axis p0 → p0 + u, r1) against capsule (q0 → q0 + v, r2), elementwise.

    The closest points of the axes, s, t ∈ [0, 1] (Ericson §5.1.9): with w = p0 − q0,
    a = u·u, e = v·v, b = u·v, c = u·w, f = v·w, s = clamp((b f − c e)/(a e − b²)) (0 where
    the axes are parallel, a e − b² ≤ 1e-12 a e), t = clamp((b s + f)/e), then s =
    clamp((b t − c)/a), optimal for that t (at the optimum it is unchanged; where t was
    clamped it is Ericson's recomputation). ``inverse_u`` = 1/a and ``inverse_v`` = 1/e are
    0 for a zero-length axis (a sphere): its parameter is then 0.
    """
    w = p0 - q0
    b, c, f = _dot(u, v), _dot(u, w), _dot(v, w)
    a, e = _dot(u, u), _dot(v, v)
    denominator = a * e - b * b
    general = denominator > _PARALLEL * a * e
    inverse = np.divide(1.0, denominator, out=np.zeros_like(denominator), where=general)
    s = (b * f - c * e) * inverse
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    t = (b * s + f) * inverse_v
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    s = (b * t - c) * inverse_u
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    c1 = p0 + s[..., None] * u
    c2 = q0 + t[..., None] * v
    length, normal = _unit(c2 - c1, u, v)
    return Closest(length - (r1 + r2), normal, c1, c2, r1, r2)


def segment_point(
    p0: FloatArray,
    u: FloatArray,
    inverse_square: FloatArray,
    r1: FloatArray,
    x: FloatArray,
    r2: FloatArray,
) -> Closest:
    """Capsule (axis p0 → p0 + u, radius r1) against sphere (centre x, radius r2), elementwise.

    The nearest axis point is c₁ = p0 + s u, s = clamp((x − p0)·u / u·u); ``inverse_square``
    is 1/u·u (0 for a sphere body: s = 0).
    """
    s = _dot(x - p0, u) * inverse_square
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    c1 = p0 + s[..., None] * u
    length, normal = _unit(x - c1, u, np.zeros(3))
    return Closest(length - (r1 + r2), normal, c1, x, r1, r2)


def segment_plane(
    p0: FloatArray, p1: FloatArray, r: FloatArray, unit: FloatArray, height: FloatArray
) -> Closest:
    """Capsule (axis p0→p1, radius r) against the half-space ``unit · x ≤ height``.

    The lower end e (the start on a tie) is nearest: d = unit·e − height − r, n = −unit,
    c₂ = e − (unit·e − height) unit on the plane.
    """
    h0, h1 = _dot(p0, unit) - height, _dot(p1, unit) - height
    lower = np.where((h1 < h0)[..., None], p1, p0)
    above = np.minimum(h0, h1)
    normal = np.broadcast_to(-unit, lower.shape)
    return Closest(above - r, normal, lower, lower + above[..., None] * normal, r, 0.0 * above)


def _separating(u: FloatArray, v: FloatArray) -> FloatArray:
    """The normal where two axes meet: unit u × v, else :func:`_perpendicular` to u.

    Parallel axes, or u a point (then perpendicular to v), take the latter.
    """
    cross = np.cross(u, v)
    length = np.sqrt(_dot(cross, cross))
    crossing = length > np.sqrt(_PARALLEL * _dot(u, u) * _dot(v, v)) + _DEGENERATE**2
    axis = np.where((_dot(u, u) <= _DEGENERATE**2)[..., None], v, u)
    return np.where(
        crossing[..., None],
        cross / np.where(crossing, length, 1.0)[..., None],
        _perpendicular(axis),
    )


def _perpendicular(axis: FloatArray) -> FloatArray:
    """Unit ``u × e_k``, e_k the world axis least aligned with u (highest k on ties; x at u = 0)."""
    k = 2 - np.argmin(np.abs(axis)[..., ::-1], axis=-1)  # the highest index on ties
    basis = np.eye(3)[k]
    zero = _dot(axis, axis) <= _DEGENERATE**2
    axis = np.where(zero[..., None], np.array([0.0, 1.0, 0.0]), axis)  # y × z = x
    basis = np.where(zero[..., None], np.array([0.0, 0.0, 1.0]), basis)
    cross = np.cross(axis, basis)
    return cross / np.linalg.norm(cross, axis=-1, keepdims=True)


class FastPairs:
    """The fast path of a :class:`~predik.collision.scene.CollisionScene`, prepared once.

    The scene's pairs are every body with every obstacle (body-major) and then the self
    pairs. Each obstacle kind is one batch over bodies × obstacles of that kind, by
    broadcasting: spheres (segment–point), capsules (segment–segment), half-spaces
    (segment–plane); the self pairs are one segment–segment batch; box pairs are left to coal
    (:attr:`coal_pairs`) and read ``inf`` here.

    Args:
        bodies: The robot's bodies (all capsules or spheres: ``segments``).
        segments: Their axes and radii in their own frames.
        obstacles: The scene's obstacles.
        self_pairs: The checked self pairs ``(i, j)`` (empty: none).
        compiled: Compute the pairs with :func:`predik.compiled.pair_distances` where numba
            is installed and the bodies give their joints' motions (:class:`JointMotions`,
            with :class:`CapsuleAxes`); False: always the NumPy code, the reference.

    Attributes:
        compiled: Whether :meth:`distances` runs the compiled kernel.
    """

    def __init__(
        self,
        bodies: CollisionBodies,
        segments: Segments,
        obstacles: Sequence[Obstacle],
        self_pairs: Sequence[tuple[int, int]],
        compiled: bool = True,
    ) -> None:
        self.bodies, self.segments = bodies, segments
        self._axes = bodies.axes if isinstance(bodies, CapsuleAxes) else None
        self._normal_jacobians = (
            bodies.normal_jacobians
            if isinstance(bodies, NormalJacobians)
            else lambda q, index, points, normals: np.einsum(
                "mpi,mpij->mpj", normals, bodies.point_jacobians(q, index, points)
            )
        )
        count, n_bodies = len(obstacles), segments.radius.size
        start, end = np.zeros((count, 3)), np.zeros((count, 3))
        radius, unit, height = np.zeros(count), np.zeros((count, 3)), np.zeros(count)
        kind = np.full(count, 3)  # 0 sphere, 1 capsule, 2 half-space, 3 coal (box)
        for o, obstacle in enumerate(obstacles):
            # Relative to the frame's origin x(t) (Obstacle.placement): a sphere's centre, a
            # capsule's midpoint; a half-space's frame is the world's, shifted by the motion.
            if isinstance(obstacle, Sphere):
                kind[o], radius[o] = 0, obstacle.radius
            elif isinstance(obstacle, Capsule):
                kind[o], radius[o] = 1, obstacle.radius
                start[o] = 0.5 * (obstacle.start - obstacle.end)
                end[o] = -start[o]
            elif isinstance(obstacle, HalfSpace):
                kind[o], unit[o] = 2, obstacle.normal
                height[o] = float(obstacle.normal @ obstacle.point)
        self._sphere, self._capsule = np.flatnonzero(kind == 0), np.flatnonzero(kind == 1)
        self._plane = np.flatnonzero(kind == 2)
        self._start, self._end, self._radius = start, end, radius
        self._obstacle_inverse = _inverse_square(end - start)
        self._unit, self._height = unit, height
        self._fixed = np.array([obstacle.placement(0.0)[1] for obstacle in obstacles]).reshape(
            1, -1, 3
        )
        # x(t) = x(t₀) + path(t) − path(t₀): the frame moves with the waypoints.
        self._moving = [
            (o, obstacle.placement(float(obstacle.motion.times[0]))[1], obstacle.motion)
            for o, obstacle in enumerate(obstacles)
            if obstacle.motion is not None
        ]
        self._count, self._n_bodies = count, n_bodies
        self._single = next(
            (group for group in (self._sphere, self._capsule, self._plane) if group.size == count),
            None,
        )  # every obstacle of one kind: no scatter
        pairs = np.array(self_pairs, dtype=int).reshape(-1, 2)
        self._self_1, self._self_2 = pairs[:, 0], pairs[:, 1]
        self.coal_pairs = np.concatenate(
            (np.broadcast_to(kind == 3, (n_bodies, count)).ravel(), np.zeros(len(pairs), bool))
        )
        self.has_coal_pairs = bool(self.coal_pairs.any())
        self._first = np.concatenate((np.repeat(np.arange(n_bodies), count), self._self_1))
        self._both = np.concatenate((self._first, self._self_2))
        body_radius = segments.radius
        self._self_radius = (body_radius[self._self_1], body_radius[self._self_2])
        self._bodies_radius = segments.radius[:, None]  # (B, 1)
        # (B, 1): 1/‖u‖² of the rigid axes, 0 for a sphere
        self._inverse_square = _inverse_square(segments.end - segments.start)[:, None]
        inverse = self._inverse_square[:, 0]
        self._self_inverse = (inverse[self._self_1], inverse[self._self_2])
        support = bodies.joint_support() if isinstance(bodies, JointMotions) else None
        self.compiled = bool(
            compiled and _compiled.AVAILABLE and self._axes is not None and support is not None
        )
        if self.compiled:
            assert support is not None
            assert isinstance(bodies, JointMotions)
            self._capsule_motions = bodies.capsule_motions
            self._kernel_tables(kind, pairs, *support)

    def _kernel_tables(
        self,
        kind: npt.NDArray[np.int_],
        self_pairs: npt.NDArray[np.int_],
        support: npt.NDArray[np.bool_],
        revolute: npt.NDArray[np.bool_],
    ) -> None:
        """The constant arguments of :func:`predik.compiled.pair_distances`, then its warm-up.

        The pairs in the scene's order: each body with each obstacle, then the self pairs.
        """
        n_bodies, count = self._n_bodies, self._count
        kinds = np.array([_compiled.SPHERE, _compiled.CAPSULE, _compiled.PLANE, _compiled.SKIP])
        self._pair_kind = np.concatenate(
            (np.tile(kinds[kind], n_bodies), np.full(len(self_pairs), _compiled.SELF))
        ).astype(np.intp)
        self._pair_first = self._first.astype(np.intp)
        self._pair_other = np.concatenate(
            (np.tile(np.arange(count), n_bodies), self._self_2)
        ).astype(np.intp)
        # A half-space's unit normal rides in the capsules' start column (both per obstacle).
        self._kernel_start = np.where((kind == 2)[:, None], self._unit, self._start)
        self._kernel_end = np.ascontiguousarray(self._end)
        self._support = np.ascontiguousarray(support, dtype=bool)
        self._revolute = np.ascontiguousarray(revolute, dtype=bool)
        self._body_inverse = np.ascontiguousarray(self._inverse_square[:, 0])
        self._body_radius = np.ascontiguousarray(self.segments.radius, dtype=float)
        # Compile (or load numba's cache) now, not in the first control cycle.
        n = self.bodies.n_joints
        self.distances(np.zeros((1, n)), np.zeros(1), True, np.inf)

    def obstacle_positions(self, times: FloatArray) -> FloatArray:
        """The obstacles' frame origins, ``(m, O, 3)`` (``(1, O, 3)`` if none moves)."""
        if not self._moving:
            return self._fixed
        positions = np.repeat(self._fixed, times.size, axis=0)
        for o, start, motion in self._moving:
            path = np.column_stack(
                [np.interp(times, motion.times, motion.positions[:, i]) for i in range(3)]
            )
            positions[:, o] = start + path - motion.positions[0]
        return positions

    def _obstacle_pairs(
        self, start: FloatArray, u: FloatArray, times: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The body–obstacle pairs' d ``(m, B, O)``, n and c₁ ``(m, B, O, 3)``."""
        m, n_bodies = start.shape[0], self._n_bodies
        origins = self.obstacle_positions(times)  # (m or 1, O, 3)
        p0, axis = start[:, :, None], u[:, :, None]  # (m, B, 1, 3)
        r1 = self._bodies_radius
        parts = []
        if self._sphere.size:
            o = self._sphere
            found = segment_point(
                p0, axis, self._inverse_square, r1, origins[:, None, o], self._radius[o]
            )
            parts.append((o, found))
        if self._capsule.size:
            o = self._capsule
            found = axes_closest(
                p0,
                axis,
                self._inverse_square,
                r1,
                origins[:, None, o] + self._start[o],
                self._end[o] - self._start[o],
                self._obstacle_inverse[o],
                self._radius[o],
            )
            parts.append((o, found))
        if self._plane.size:
            o = self._plane
            shift = np.einsum("oi,moi->mo", self._unit[o], origins[:, o])[:, None]
            found = segment_plane(p0, p0 + axis, r1, self._unit[o], self._height[o] + shift)
            parts.append((o, found))
        if self._single is not None:
            found = parts[0][1]  # (m, B, O) already: p0 has m and B, the obstacles O
            return found.distance, found.normal, found.axis_first
        distance = np.full((m, n_bodies, self._count), np.inf)
        normal = np.zeros((m, n_bodies, self._count, 3))
        c1 = np.zeros((m, n_bodies, self._count, 3))
        for o, found in parts:
            distance[:, :, o], normal[:, :, o], c1[:, :, o] = (
                found.distance,
                found.normal,
                found.axis_first,
            )
        return distance, normal, c1

    def distances(
        self, q: FloatArray, times: FloatArray, gradients: bool, reach: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Distances ``(m, P)``, gradients ``(m, P, n)`` and the distances before ``reach``.

        Pairs farther than ``reach`` read ``inf`` with a zero gradient (every distance is
        computed, so this broad phase is exact); the third array keeps their distances, the
        lower bounds the certificates of :class:`~predik.cycle.distance.DistanceRows` need.
        The coal pairs read ``inf``, zero and ``-inf``. The gradient takes the Jacobians at
        the axis points c₁, c₂ rather than the witness points: they differ by a multiple of n,
        which the rigid motion's nᵀ J does not see.
        """
        m, n = q.shape[0], self.bodies.n_joints
        if self.compiled:
            return self._compiled_distances(q, times, gradients, reach)
        if self._axes is not None:
            start, end = self._axes(q)
        else:
            rotations, positions = self.bodies.placements(q)
            start = place(rotations, positions, self.segments.start)
            end = place(rotations, positions, self.segments.end)
        u = end - start
        blocks: list[tuple[FloatArray, FloatArray, FloatArray]] = []
        if self._count:
            d, normal, c1 = self._obstacle_pairs(start, u, times)
            blocks.append((d.reshape(m, -1), normal.reshape(m, -1, 3), c1.reshape(m, -1, 3)))
        found = None
        if self._self_1.size:
            one, two = self._self_1, self._self_2
            found = axes_closest(
                start[:, one],
                u[:, one],
                self._self_inverse[0],
                self._self_radius[0],
                start[:, two],
                u[:, two],
                self._self_inverse[1],
                self._self_radius[1],
            )
            blocks.append((found.distance, found.normal, found.axis_first))
        if len(blocks) == 1:
            distance, normal, c1 = blocks[0]
        else:
            distance, normal, c1 = (
                np.concatenate(parts, axis=1) for parts in zip(*blocks, strict=True)
            )
        exact = self._lower_bounds(distance)
        far = ~(distance <= reach)  # NaN too
        if not gradients or far.all():
            return np.where(far, np.inf, distance), np.zeros((*distance.shape, n)), exact
        beyond = bool(far.any())
        if beyond:
            distance = np.where(far, np.inf, distance)
        if found is None:
            gradient = -self._normal_jacobians(q, self._first, c1, normal)
        else:  # one call for both ends: −n·J₁ on every pair, + n·J₂ on the self pairs
            count = distance.shape[1]
            both = self._normal_jacobians(
                q,
                self._both,
                np.concatenate((c1, found.axis_second), axis=1),
                np.concatenate((normal, found.normal), axis=1),
            )
            gradient = -both[:, :count]
            gradient[:, count - self._self_2.size :] += both[:, count:]
        if beyond:
            gradient[far] = 0.0
        return distance, gradient, exact

    def _compiled_distances(
        self, q: FloatArray, times: FloatArray, gradients: bool, reach: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`distances` by :func:`predik.compiled.pair_distances` (same contract)."""
        m, count, n = q.shape[0], self._pair_kind.size, self.bodies.n_joints
        centres = np.ascontiguousarray(self.obstacle_positions(times))
        # The kernel does not check its indices: the shapes are checked here.
        if q.ndim != 2 or q.shape[1] != n or centres.shape[0] not in (1, m):
            raise InvalidInputError(
                f"q must be (m, {n}) with one time per configuration, got q of shape "
                f"{q.shape} and {np.shape(times)} times"
            )
        start, end, axes, origins = self._capsule_motions(q)
        distance, lower = np.empty((2, m, count))
        gradient = np.empty((m, count, n))
        _compiled.pair_distances(
            start,
            end,
            self._body_radius,
            self._body_inverse,
            axes,
            origins,
            self._revolute,
            self._support,
            self._pair_first,
            self._pair_kind,
            self._pair_other,
            centres,
            self._kernel_start,
            self._kernel_end,
            self._radius,
            self._obstacle_inverse,
            self._height,
            reach,
            gradients,
            distance,
            gradient,
            lower,
        )
        return distance, gradient, lower

    def _lower_bounds(self, lower: FloatArray) -> FloatArray:
        """``-inf`` on the coal pairs, which this does not compute."""
        return np.where(self.coal_pairs, -np.inf, lower) if self.has_coal_pairs else lower
