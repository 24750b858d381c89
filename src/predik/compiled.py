r"""Compiled kernels: the inner loops of a near-obstacle cycle, in numba (the ``[fast]`` extra).

A cycle near an obstacle evaluates a few dozen capsule pairs at a dozen predicted
configurations. In NumPy that is some hundred calls on arrays of a few elements each, whose
overhead, not their arithmetic, sets the cost; here the same arithmetic runs in one compiled
loop per pair and configuration. Each kernel has a plain NumPy twin that stays the reference,
and the tests run both on the same inputs:

- :func:`pair_distances` is :meth:`predik.collision.primitives.FastPairs.distances` (its
  closed forms: :func:`~predik.collision.primitives.axes_closest`,
  :func:`~predik.collision.primitives.segment_point`,
  :func:`~predik.collision.primitives.segment_plane`, the degenerate normals of
  ``_separating``) with the gradients :math:`-n^T J_{p_1}` (and :math:`+n^T J_{p_2}` on a self
  pair) from each joint's world axis ω_l and origin o_l: column l of :math:`n^T J_p` is
  :math:`n \cdot (\omega_l \times (p - o_l))` for a revolute joint, :math:`n \cdot \omega_l`
  for a prismatic one, on the joints that move the body;
- :func:`chain_frames` is :meth:`predik.robots.chain.JointChain.frames_plain`, and
  :func:`chain_motions` adds the capsules' axes and the joints' world axes and origins to it
  (:meth:`~predik.robots.chain.JointChain.motions`, ``UrdfBodies.axes``);
  :func:`planar_motions` is the same for a planar arm
  (:meth:`predik.collision.bodies.PlanarLinks.capsule_motions` with ``compiled=False``);
- :func:`certify` is ``DistanceRows._clear_instants(...).all()`` and
  :func:`distance_rows` the rest of :meth:`~predik.cycle.distance.DistanceRows.write`.

Without numba (``pip install "predik[fast]"``) :data:`AVAILABLE` is False and the callers keep
their NumPy code; ``compiled=False`` on a :class:`~predik.collision.scene.CollisionScene` or a
:class:`~predik.robots.chain.JointChain` chooses it too. The kernels compile once per process
on their first call (numba caches the machine code on disk, beside this module or in the
user's cache, and later processes load it from there); the callers make that first call
when they are built (a scene's pairs, a joint chain, the distance rows), not in the first
control cycle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

try:
    import numba

    AVAILABLE = True
    """Whether numba is installed (the kernels below are compiled)."""
except ImportError:  # the [fast] extra is not installed
    AVAILABLE = False

SPHERE, CAPSULE, PLANE, SELF, SKIP = 0, 1, 2, 3, 4
"""The kinds of pair of :func:`pair_distances`: a body against a sphere, capsule or half-space
obstacle, against another body, or a pair left to coal (it reads ``inf``, 0 and ``-inf``)."""

DEGENERATE = 1e-12
"""[m]: closer axes than this have no normal of their own (here and in the NumPy closed forms
of :mod:`predik.collision.primitives`, which take it from this module)."""
PARALLEL = 1e-12
"""Relative: |u₁ × u₂|² below this times |u₁|²|u₂|² counts as parallel (as ``DEGENERATE``)."""


def numba_version() -> str | None:
    """The installed numba's version, None without it."""
    return str(numba.__version__) if AVAILABLE else None


def as_argument(array: Any) -> Any:
    """``array`` as a C-contiguous, writable float64 array (copied only if it is not one).

    ``np.require(array, np.float64, ["C", "W"])`` without its argument handling, which this
    runs several times per control cycle.

    numba compiles one machine code per argument layout: a read-only array (a broadcast, a
    buffer) would compile another one in the middle of a control cycle.
    """
    flags = getattr(array, "flags", None)
    if (
        flags is not None
        and flags.c_contiguous
        and flags.writeable
        and getattr(array, "dtype", None) == np.float64
    ):
        return array
    return np.array(array, dtype=np.float64, order="C")


def _jit(function: Callable[..., Any]) -> Callable[..., Any]:
    """``numba.njit`` with the on-disk cache; the plain function without numba."""
    if not AVAILABLE:
        return function
    compiled: Callable[..., Any] = numba.njit(cache=True, nogil=True)(function)
    return compiled


@_jit
def _clamp(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@_jit
def _perpendicular(ax: float, ay: float, az: float) -> tuple[float, float, float]:
    """Unit ``a × e_k``, e_k the world axis least aligned with a (highest k on ties; x at a = 0)."""
    if ax * ax + ay * ay + az * az <= DEGENERATE * DEGENERATE:
        return 1.0, 0.0, 0.0  # y × z
    k = 2  # argmin of |a| over (z, y, x): the highest index on ties
    smallest = abs(az)
    if abs(ay) < smallest:
        k, smallest = 1, abs(ay)
    if abs(ax) < smallest:
        k = 0
    if k == 0:
        cx, cy, cz = 0.0, az, -ay
    elif k == 1:
        cx, cy, cz = -az, 0.0, ax
    else:
        cx, cy, cz = ay, -ax, 0.0
    length = math.sqrt(cx * cx + cy * cy + cz * cz)
    return cx / length, cy / length, cz / length


@_jit
def _normal(
    gx: float,
    gy: float,
    gz: float,
    ux: float,
    uy: float,
    uz: float,
    vx: float,
    vy: float,
    vz: float,
) -> tuple[float, float, float, float]:
    """‖g‖ and g / ‖g‖; where ‖g‖ ≤ 1e-12 the separating normal of axes u and v."""
    length = math.sqrt(gx * gx + gy * gy + gz * gz)
    if length > DEGENERATE:
        return length, gx / length, gy / length, gz / length
    cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    cross = math.sqrt(cx * cx + cy * cy + cz * cz)
    uu, vv = ux * ux + uy * uy + uz * uz, vx * vx + vy * vy + vz * vz
    if cross > math.sqrt(PARALLEL * uu * vv) + DEGENERATE * DEGENERATE:
        return length, cx / cross, cy / cross, cz / cross
    if uu <= DEGENERATE * DEGENERATE:  # u is a point: perpendicular to v
        nx, ny, nz = _perpendicular(vx, vy, vz)
    else:
        nx, ny, nz = _perpendicular(ux, uy, uz)
    return length, nx, ny, nz


@_jit
def _moment(
    gradient: Any,
    sign: float,
    body: int,
    px: float,
    py: float,
    pz: float,
    nx: float,
    ny: float,
    nz: float,
    axes: Any,
    origins: Any,
    revolute: Any,
    support: Any,
) -> None:
    """Add sign nᵀ J_p of point p on ``body`` (its supporting joints' columns)."""
    for col in range(gradient.shape[0]):
        if not support[body, col]:
            continue
        wx, wy, wz = axes[col, 0], axes[col, 1], axes[col, 2]
        if revolute[col]:  # n · (ω × (p − o))
            lx, ly, lz = px - origins[col, 0], py - origins[col, 1], pz - origins[col, 2]
            tx, ty, tz = wy * lz - wz * ly, wz * lx - wx * lz, wx * ly - wy * lx
            gradient[col] += sign * (nx * tx + ny * ty + nz * tz)
        else:
            gradient[col] += sign * (nx * wx + ny * wy + nz * wz)


@_jit
def pair_distances(
    start: Any,
    end: Any,
    radius: Any,
    inverse_square: Any,
    axes: Any,
    origins: Any,
    revolute: Any,
    support: Any,
    first: Any,
    kind: Any,
    other: Any,
    centres: Any,
    obstacle_start: Any,
    obstacle_end: Any,
    obstacle_radius: Any,
    obstacle_inverse: Any,
    heights: Any,
    reach: float,
    gradients: bool,
    distance: Any,
    gradient: Any,
    lower: Any,
) -> None:
    """Every pair at every configuration: d, ∇d and the exact distance, written in place.

    Args:
        start: Each body's axis start in the world ``(m, B, 3)``.
        end: Its end (a sphere: the start) ``(m, B, 3)``.
        radius: r per body ``(B,)``.
        inverse_square: 1/‖u‖² per body (0 for a sphere) ``(B,)``.
        axes: Each joint's world axis ω_l ``(m, n, 3)``.
        origins: Each joint's world origin o_l ``(m, n, 3)``.
        revolute: Whether each joint turns (else it slides) ``(n,)``.
        support: Whether joint l moves body b ``(B, n)``.
        first: Per pair, its robot body ``(P,)``.
        kind: Per pair, :data:`SPHERE`, :data:`CAPSULE`, :data:`PLANE`, :data:`SELF` or
            :data:`SKIP` ``(P,)``.
        other: Per pair, the obstacle, or the second body of a self pair ``(P,)``.
        centres: The obstacles' frame origins ``(m or 1, O, 3)``.
        obstacle_start: A capsule obstacle's axis start about its origin; a half-space's unit
            normal ν ``(O, 3)``.
        obstacle_end: A capsule obstacle's axis end about its origin ``(O, 3)``.
        obstacle_radius: r per obstacle ``(O,)``.
        obstacle_inverse: 1/‖v‖² of a capsule obstacle's axis ``(O,)``.
        heights: A half-space's h, ν·x ≤ h with its frame at the world's origin ``(O,)``.
        reach: Pairs farther apart read ``inf`` with a zero gradient.
        gradients: Whether to compute ∇d (else zeros).
        distance: Out: d ``(m, P)`` [m].
        gradient: Out: ∇d ``(m, P, n)``.
        lower: Out: d before the reach test ``(m, P)`` (``-inf`` on :data:`SKIP` pairs).
    """
    m, count = distance.shape
    moving = centres.shape[0] > 1
    for j in range(m):
        at = j if moving else 0
        for p in range(count):
            gradient[j, p, :] = 0.0
            pair = kind[p]
            if pair == SKIP:
                distance[j, p], lower[j, p] = np.inf, -np.inf
                continue
            b, o = first[p], other[p]
            p0x, p0y, p0z = start[j, b, 0], start[j, b, 1], start[j, b, 2]
            ux, uy, uz = end[j, b, 0] - p0x, end[j, b, 1] - p0y, end[j, b, 2] - p0z
            iu, r1 = inverse_square[b], radius[b]
            vx, vy, vz = 0.0, 0.0, 0.0
            if pair == PLANE:
                nux, nuy, nuz = -obstacle_start[o, 0], -obstacle_start[o, 1], -obstacle_start[o, 2]
                h = heights[o] - (
                    nux * centres[at, o, 0] + nuy * centres[at, o, 1] + nuz * centres[at, o, 2]
                )
                h0 = -(p0x * nux + p0y * nuy + p0z * nuz) - h
                h1 = -((p0x + ux) * nux + (p0y + uy) * nuy + (p0z + uz) * nuz) - h
                c1x, c1y, c1z = p0x, p0y, p0z
                if h1 < h0:
                    c1x, c1y, c1z = p0x + ux, p0y + uy, p0z + uz
                d = min(h0, h1) - r1
                if math.isnan(h0) or math.isnan(h1):  # as np.minimum (min() drops a NaN)
                    d = math.nan
                nx, ny, nz = nux, nuy, nuz
                c2x, c2y, c2z = c1x, c1y, c1z
            else:
                if pair == SPHERE:
                    q0x, q0y, q0z = centres[at, o, 0], centres[at, o, 1], centres[at, o, 2]
                    r2 = obstacle_radius[o]
                    s = _clamp(((q0x - p0x) * ux + (q0y - p0y) * uy + (q0z - p0z) * uz) * iu)
                    t = 0.0
                else:
                    if pair == CAPSULE:
                        q0x = centres[at, o, 0] + obstacle_start[o, 0]
                        q0y = centres[at, o, 1] + obstacle_start[o, 1]
                        q0z = centres[at, o, 2] + obstacle_start[o, 2]
                        vx = obstacle_end[o, 0] - obstacle_start[o, 0]
                        vy = obstacle_end[o, 1] - obstacle_start[o, 1]
                        vz = obstacle_end[o, 2] - obstacle_start[o, 2]
                        iv, r2 = obstacle_inverse[o], obstacle_radius[o]
                    else:  # SELF
                        q0x, q0y, q0z = start[j, o, 0], start[j, o, 1], start[j, o, 2]
                        vx, vy, vz = end[j, o, 0] - q0x, end[j, o, 1] - q0y, end[j, o, 2] - q0z
                        iv, r2 = inverse_square[o], radius[o]
                    wx, wy, wz = p0x - q0x, p0y - q0y, p0z - q0z
                    bb = ux * vx + uy * vy + uz * vz
                    cc = ux * wx + uy * wy + uz * wz
                    ff = vx * wx + vy * wy + vz * wz
                    aa = ux * ux + uy * uy + uz * uz
                    ee = vx * vx + vy * vy + vz * vz
                    denominator = aa * ee - bb * bb
                    inverse = 1.0 / denominator if denominator > PARALLEL * aa * ee else 0.0
                    s = _clamp((bb * ff - cc * ee) * inverse)
                    t = _clamp((bb * s + ff) * iv)
                    s = _clamp((bb * t - cc) * iu)
                c1x, c1y, c1z = p0x + s * ux, p0y + s * uy, p0z + s * uz
                c2x, c2y, c2z = q0x + t * vx, q0y + t * vy, q0z + t * vz
                length, nx, ny, nz = _normal(
                    c2x - c1x, c2y - c1y, c2z - c1z, ux, uy, uz, vx, vy, vz
                )
                d = length - (r1 + r2)
            lower[j, p] = d
            if not d <= reach:  # NaN too
                distance[j, p] = np.inf
                continue
            distance[j, p] = d
            if not gradients:
                continue
            row = gradient[j, p]
            turns, about = axes[j], origins[j]
            _moment(row, -1.0, b, c1x, c1y, c1z, nx, ny, nz, turns, about, revolute, support)
            if pair == SELF:
                _moment(row, 1.0, o, c2x, c2y, c2z, nx, ny, nz, turns, about, revolute, support)


@_jit
def chain_frames(angles: Any, parents: Any, basis: Any, frames: Any) -> None:
    r"""Each joint's world placement, written into ``frames`` ``(m, J, 4, 4)``.

    ``angles`` ``(m, J - 1)`` are the joints' coordinates, ``basis`` ``(J, 4, 16)`` their
    constant placements times C, A, B, D (:class:`~predik.robots.chain.JointChain`):
    :math:`{}^{0}M_j = {}^{0}M_{\lambda(j)}\,(P C + \cos q\, P A + \sin q\, P B + q\, P D)`.
    """
    m, count = frames.shape[0], frames.shape[1]
    local = np.empty((4, 4))
    for i in range(m):
        for a in range(4):
            for b in range(4):
                frames[i, 0, a, b] = 1.0 if a == b else 0.0
        for j in range(1, count):
            angle = angles[i, j - 1]
            cos, sin = math.cos(angle), math.sin(angle)
            for e in range(16):
                local[e // 4, e % 4] = (
                    basis[j, 0, e] + cos * basis[j, 1, e] + sin * basis[j, 2, e]
                ) + angle * basis[j, 3, e]
            parent = parents[j]
            for a in range(4):
                for b in range(4):
                    frames[i, j, a, b] = (
                        frames[i, parent, a, 0] * local[0, b]
                        + frames[i, parent, a, 1] * local[1, b]
                        + frames[i, parent, a, 2] * local[2, b]
                        + frames[i, parent, a, 3] * local[3, b]
                    )


_chain_frames = chain_frames  # the name chain_motions compiles against (not the module's)


@_jit
def planar_motions(q: Any, lengths: Any, start: Any, end: Any, axes: Any, origins: Any) -> None:
    r"""A planar arm's link axes and joint motions, written in place (q's width: n).

    Link l runs from joint l to joint l + 1: :math:`p_{l+1} = p_l + a_l (\cos φ_l, \sin φ_l,
    0)`, φ_l = q_1 + … + q_l; joint l turns about z at p_l.

    Args:
        q: Configurations ``(m, n)``.
        lengths: Link lengths ``(n,)`` [m].
        start: Out: each link's start ``(m, n, 3)``.
        end: Out: its end ``(m, n, 3)``.
        axes: Out: each joint's axis, z ``(m, n, 3)``.
        origins: Out: each joint's origin ``(m, n, 3)``.
    """
    m, n = q.shape
    for i in range(m):
        phi, x, y = 0.0, 0.0, 0.0
        for link in range(n):
            start[i, link, 0], start[i, link, 1], start[i, link, 2] = x, y, 0.0
            origins[i, link, 0], origins[i, link, 1], origins[i, link, 2] = x, y, 0.0
            axes[i, link, 0], axes[i, link, 1], axes[i, link, 2] = 0.0, 0.0, 1.0
            phi += q[i, link]
            x += lengths[link] * math.cos(phi)
            y += lengths[link] * math.sin(phi)
            end[i, link, 0], end[i, link, 1], end[i, link, 2] = x, y, 0.0


@_jit
def chain_motions(
    angles: Any,
    parents: Any,
    basis: Any,
    local_axes: Any,
    columns: Any,
    body_joint: Any,
    body_ends: Any,
    frames: Any,
    start: Any,
    end: Any,
    axes: Any,
    origins: Any,
) -> None:
    """A joint chain's capsule axes and joint motions, written in place (by :func:`chain_frames`).

    Args:
        angles: The joints' coordinates ``(m, J - 1)``.
        parents: Each joint's parent ``(J,)``.
        basis: As :func:`chain_frames` ``(J, 4, 16)``.
        local_axes: Each joint's axis a in its own frame ``(J, 3)``.
        columns: Each joint's column of q ``(J,)``.
        body_joint: The joint each body is attached to ``(B,)``.
        body_ends: Each body's axis ends in its joint's frame ``(B, 2, 3)``.
        frames: Scratch for the joints' placements ``(m, J, 4, 4)``.
        start: Out: each body's axis start in the world ``(m, B, 3)``.
        end: Out: its end ``(m, B, 3)``.
        axes: Out: per column of q, its joint's world axis R_j a ``(m, n, 3)``.
        origins: Out: its origin ``(m, n, 3)``.
    """
    _chain_frames(angles, parents, basis, frames)
    m, count, bodies = frames.shape[0], frames.shape[1], body_joint.shape[0]
    for i in range(m):
        for j in range(1, count):
            col = columns[j]
            for a in range(3):
                axes[i, col, a] = (
                    frames[i, j, a, 0] * local_axes[j, 0]
                    + frames[i, j, a, 1] * local_axes[j, 1]
                    + frames[i, j, a, 2] * local_axes[j, 2]
                )
                origins[i, col, a] = frames[i, j, a, 3]
        for b in range(bodies):
            j = body_joint[b]
            for a in range(3):
                rx, ry, rz, t = (
                    frames[i, j, a, 0],
                    frames[i, j, a, 1],
                    frames[i, j, a, 2],
                    frames[i, j, a, 3],
                )
                start[i, b, a] = (
                    (rx * body_ends[b, 0, 0] + ry * body_ends[b, 0, 1]) + rz * body_ends[b, 0, 2]
                ) + t
                end[i, b, a] = (
                    (rx * body_ends[b, 1, 0] + ry * body_ends[b, 1, 1]) + rz * body_ends[b, 1, 2]
                ) + t


@_jit
def certify(
    points: Any,
    time: float,
    times: Any,
    certified_at: Any,
    levers: Any,
    slack: Any,
    where: Any,
) -> bool:
    r"""Whether every instant is still certified clear of every pair.

    Instant i is clear while, for every pair p, :math:`\sum_l R_{pl}\,|w_{il} - c_{il}| <
    s_{ip}`: its configuration and time w have moved from where it was last found clear (c)
    by less than the pair's slack s allows, by the lever bounds R (the NumPy reference:
    ``DistanceRows._clear_instants(where).all()``). Once one instant is not, the scene is
    asked about every instant: the others are not checked, only their ``where`` written.

    Args:
        points: Each instant's configuration ``(r, n)``.
        time: The cycle's time t [s].
        times: The instants after t ``(r,)`` [s].
        certified_at: Where each was last found clear ``(r, n + 1)``.
        levers: Per pair, its bound per unit of each coordinate ``(P, n + 1)``.
        slack: Per instant and pair, how much closer it may come ``(r, P)`` (``-inf``: none).
        where: Out: each instant's configuration and time ``(r, n + 1)``.
    """
    rows, n, count = points.shape[0], points.shape[1], levers.shape[0]
    every = True
    for i in range(rows):
        for k in range(n):
            where[i, k] = points[i, k]
        where[i, n] = time + times[i]
        if not every:
            continue
        for p in range(count):
            moved = 0.0
            for k in range(n + 1):
                moved += abs(where[i, k] - certified_at[i, k]) * levers[p, k]
            if not moved < slack[i, p]:
                every = False
                break
    return every


@_jit
def _after(a: float, b: float) -> bool:
    """Whether a sorts after b as in ``np.argsort``: ascending, NaN last."""
    return a > b or (math.isnan(a) and not math.isnan(b))


@_jit
def distance_rows(
    distance: Any,
    gradient: Any,
    separation: Any,
    reach: float,
    where: Any,
    certified_at: Any,
    slack: Any,
    blocks: Any,
    free: Any,
    state: Any,
    margin: float,
    A: Any,
    lower: Any,
) -> bool:
    r"""The distance rows of every instant from its nearest pairs, written in place.

    The NumPy reference is :meth:`predik.cycle.distance.DistanceRows.write`. An instant with
    no pair within reach gets zero rows unbounded below, and its certificate: ``where`` it is
    and, per pair, ``separation − reach`` of slack. Otherwise row k, for its k-th nearest
    pair (every pair in its order where there are as many rows as pairs), reads :math:`A_{ik}
    = F_i \otimes \nabla d^T` (the instant's row of F_0c, one block per input step) with the
    lower bound :math:`d_{margin} - d + \nabla d^T (\hat q_i - L_i\,\xi_0)`; a pair beyond
    reach (d = ``inf``, zero gradient) reads ``-inf``.

    Args:
        distance: d per instant and pair ``(r, P)`` [m].
        gradient: ∇d ``(r, P, n)``.
        separation: The pairs' lower bounds ``(r, P)`` [m].
        reach: The scene's reach [m].
        where: Each instant's configuration q̂_i and time ``(r, n + 1)``.
        certified_at: Where each instant was last found clear ``(r, n + 1)``, updated.
        slack: Per instant and pair, how much closer it may come ``(r, P)``, updated.
        blocks: Each instant's row of F_0c ``(r, c)``.
        free: Each instant's row of L_0c ``(r, k)``.
        state: ξ0, one row per joint ``(n, k)``.
        margin: d_margin [m].
        A: Out: the rows' matrix ``(r, per, c, n)``.
        lower: Out: their lower bounds ``(r, per)``.

    Returns:
        Whether any instant has a pair within reach (its rows may hold nonzeros).
    """
    rows, count = distance.shape
    per, steps, n, order_k = A.shape[1], A.shape[2], A.shape[3], state.shape[1]
    order = np.empty(count, dtype=np.intp)
    offset = np.empty(n)
    written = False
    for i in range(rows):
        within = False
        for p in range(count):
            if math.isfinite(distance[i, p]):
                within = True
                break
        if not within:
            for k in range(where.shape[1]):
                certified_at[i, k] = where[i, k]
            for p in range(count):
                slack[i, p] = separation[i, p] - reach
            A[i] = 0.0
            lower[i] = -np.inf
            continue
        written = True
        for p in range(count):
            slack[i, p] = -np.inf
        for j in range(n):  # q̂_i − L_i ξ0
            moved = 0.0
            for e in range(order_k):
                moved += free[i, e] * state[j, e]
            offset[j] = where[i, j] - moved
        # the nearest pairs first, by insertion (a stable sort of a few entries)
        for p in range(count):
            k = p
            while per < count and k > 0 and _after(distance[i, order[k - 1]], distance[i, p]):
                order[k] = order[k - 1]
                k -= 1
            order[k] = p
        for k in range(per):
            p = order[k]
            rise = 0.0
            for j in range(n):
                rise += gradient[i, p, j] * offset[j]
            lower[i, k] = margin - distance[i, p] + rise
            for step in range(steps):
                block = blocks[i, step]
                for j in range(n):
                    A[i, k, step, j] = block * gradient[i, p, j]
    return written
