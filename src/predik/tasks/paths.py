"""Geometric paths p(s), s ∈ [0, 1], in 2-D or 3-D, with derivatives dp/ds and d²p/ds²."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, as_positive_float, check_magnitude, readonly


class Path(ABC):
    """A path in task space parametrised by normalised progress s ∈ [0, 1].

    Attributes:
        dim: Dimension of the points (2 or 3).
    """

    dim: int

    @abstractmethod
    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``p(s)``, ``p'(s)``, ``p''(s)``, each of shape ``(*s.shape, dim)``."""

    def point_and_tangent(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``p(s)`` and ``p'(s)`` only, shape ``(*s.shape, dim)`` (the per-cycle hot path).

        ``s`` must be a float array; no validation. The default calls :meth:`evaluate`.
        """
        p, dp, _ = self.evaluate(s)
        return p, dp

    @property
    @abstractmethod
    def length(self) -> float:
        """Arc length of the whole path [m]."""


def _coordinates(name: str, value: ArrayLike, shape: tuple[int | None, ...] | None) -> FloatArray:
    """Points or a length [m] as a float array, every entry within ±MAX_MAGNITUDE.

    Beyond it no robot reaches, and entries near 1e308 overflow the norms of the path.
    """
    array = as_float_array(name, value, shape)
    check_magnitude(name, array, "m")
    return array


def _orthonormal_basis(name: str, basis: ArrayLike, dim: int) -> FloatArray:
    vectors = as_float_array(name, basis, (2, dim))
    # Only the directions count: each vector is scaled to a largest entry of 1 first, so that
    # entries near the largest float (1e308) do not overflow the dot products below.
    peaks = np.abs(vectors).max(axis=1, keepdims=True)
    vectors = np.divide(vectors, peaks, out=vectors.copy(), where=peaks > 0.0)
    e1 = vectors[0] / _nonzero_norm(f"{name}[0]", vectors[0])
    e2 = vectors[1] - (vectors[1] @ e1) * e1
    return np.stack((e1, e2 / _nonzero_norm(f"{name}[1] (orthogonalised)", e2)))


def _nonzero_norm(name: str, vector: FloatArray) -> float:
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise InvalidInputError(f"{name} must be a non-zero vector, got {vector.tolist()}")
    return norm


class Circle(Path):
    r"""Circle :math:`p(s) = c + r(\cos\theta\, e_1 + \sin\theta\, e_2)`.

    :math:`\theta = \theta_0 + 2\pi\, n\, s`: counter-clockwise about :math:`e_1 \times e_2`.

    Args:
        center: Centre c, shape ``(2,)`` or ``(3,)`` [m].
        radius: Radius r [m].
        start_angle: θ0 [rad]; the path starts at ``c + r(cos θ0 e1 + sin θ0 e2)``.
        turns: Number of turns n; negative for clockwise.
        basis: Two vectors spanning the plane, shape ``(2, dim)``; orthonormalised. Default
            ``[[1, 0], [0, 1]]`` in 2-D; required in 3-D.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        start_angle: float = 0.0,
        turns: float = 1.0,
        basis: ArrayLike | None = None,
    ) -> None:
        self.center = readonly(_coordinates("center", center, (None,)))
        self.dim = int(self.center.size)
        if self.dim not in (2, 3):
            raise InvalidInputError(f"center must have 2 or 3 entries, got {self.dim}")
        self.radius = as_positive_float("radius", radius)
        check_magnitude("radius", self.radius, "m")
        self.start_angle = float(as_float_array("start_angle", start_angle, ()))
        angle = "a larger angle is a typo (near 1e308 it overflows)"
        check_magnitude("start_angle", self.start_angle, "rad", angle)
        self.turns = float(as_float_array("turns", turns, ()))
        check_magnitude("turns", self.turns, "turns", angle)
        if self.turns == 0.0:
            raise InvalidInputError("turns must be non-zero, got 0")
        if basis is None:
            if self.dim == 3:
                raise InvalidInputError("a 3-D circle needs basis (two vectors spanning its plane)")
            basis = np.eye(2)
        self.basis = readonly(_orthonormal_basis("basis", basis, self.dim))
        # [cos θ, sin θ] @ these give r·radial and dp/ds = r·2πn·tangent in one product each.
        e1, e2 = self.basis
        self._radial = readonly(self.radius * self.basis)  # (2, dim)
        self._tangent = readonly(self.radius * 2.0 * np.pi * self.turns * np.stack((e2, -e1)))
        self._both = readonly(np.hstack((self._radial, self._tangent)))  # (2, 2 dim)
        self._angle_rate = 2.0 * np.pi * self.turns  # dθ/ds

    def __repr__(self) -> str:
        return (
            f"Circle(center={self.center.tolist()}, radius={self.radius}, "
            f"start_angle={self.start_angle}, turns={self.turns})"
        )

    @property
    def length(self) -> float:
        """Circumference times the number of turns [m]."""
        return float(2.0 * np.pi * self.radius * abs(self.turns))

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Points and derivatives with respect to s."""
        rate = 2.0 * np.pi * self.turns
        theta = self.start_angle + rate * np.asarray(s, dtype=float)
        cos, sin = np.cos(theta)[..., None], np.sin(theta)[..., None]
        e1, e2 = self.basis
        radial = cos * e1 + sin * e2
        tangent = -sin * e1 + cos * e2
        r = self.radius
        return self.center + r * radial, r * rate * tangent, -r * rate**2 * radial

    def point_and_tangent(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``p(s)`` and ``p'(s)`` with one cos/sin pair and one small product."""
        theta = s * self._angle_rate
        theta += self.start_angle
        trig = np.empty((*theta.shape, 2))
        np.cos(theta, out=trig[..., 0])
        np.sin(theta, out=trig[..., 1])
        both = trig @ self._both  # [r (cos e1 + sin e2), r 2πn (-sin e1 + cos e2)]
        return both[..., : self.dim] + self.center, both[..., self.dim :]


class Line(Path):
    """Straight segment ``p(s) = a + s (b - a)``.

    Args:
        start: a, shape ``(dim,)`` [m].
        end: b, same shape [m], different from a.
    """

    def __init__(self, start: ArrayLike, end: ArrayLike) -> None:
        self.start = readonly(_coordinates("start", start, (None,)))
        self.dim = int(self.start.size)
        if self.dim not in (2, 3):
            raise InvalidInputError(f"start must have 2 or 3 entries, got {self.dim}")
        self.end = readonly(_coordinates("end", end, (self.dim,)))
        self._delta = readonly(self.end - self.start)
        _nonzero_norm("end - start", self._delta)

    def __repr__(self) -> str:
        return f"Line(start={self.start.tolist()}, end={self.end.tolist()})"

    @property
    def length(self) -> float:
        """Distance from start to end [m]."""
        return float(np.linalg.norm(self._delta))

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Points and derivatives with respect to s."""
        s = np.asarray(s, dtype=float)[..., None]
        ones = np.ones_like(s)
        return self.start + s * self._delta, ones * self._delta, 0.0 * ones * self._delta

    def point_and_tangent(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``p(s)`` and the constant ``p'(s) = b - a``."""
        column = np.asarray(s, dtype=float)[..., None]
        tangent = np.broadcast_to(self._delta, (*column.shape[:-1], self.dim))
        return self.start + column * self._delta, tangent


class Waypoints(Path):
    """Polyline through waypoints, parametrised by normalised arc length.

    The velocity direction jumps at the inner waypoints; use a timing law that stops there, or
    short segments, if that matters.

    Args:
        points: Waypoints, shape ``(w, dim)`` with ``w >= 2``; consecutive points must differ.
    """

    def __init__(self, points: ArrayLike) -> None:
        self.points = readonly(_coordinates("points", points, None))
        if self.points.ndim != 2 or self.points.shape[0] < 2 or self.points.shape[1] not in (2, 3):
            raise InvalidInputError(
                "points must be a list of at least 2 points of 2 or 3 coordinates each, got "
                f"{self.points.tolist()} (shape {self.points.shape})"
            )
        self.dim = int(self.points.shape[1])
        lengths = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        if (lengths < 1e-12).any():
            i = int(np.argmax(lengths < 1e-12))
            raise InvalidInputError(f"points[{i}] and points[{i + 1}] coincide")
        self._breaks = readonly(np.concatenate(([0.0], np.cumsum(lengths))) / lengths.sum())
        self._length = float(lengths.sum())

    def __repr__(self) -> str:
        return f"Waypoints(points={self.points.tolist()})"

    @property
    def length(self) -> float:
        """Total length of the polyline [m]."""
        return self._length

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Points and derivatives with respect to s (piecewise linear)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        segment = np.clip(
            np.searchsorted(self._breaks, s, side="right") - 1, 0, self.points.shape[0] - 2
        )
        start, end = self.points[segment], self.points[segment + 1]
        width = (self._breaks[segment + 1] - self._breaks[segment])[..., None]
        slope = (end - start) / width
        local = (s - self._breaks[segment])[..., None]
        return start + local * slope, slope, np.zeros_like(slope)
