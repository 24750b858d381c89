"""Obstacles: spheres, capsules, boxes and half-spaces, fixed or moving along a known path.

Each obstacle gives its coal geometry and its placement (rotation, position) at a time t [s];
a moving one follows piecewise-linear waypoints (:class:`Waypoints`), held before the first
and after the last. Planar arms live in the plane z = 0: a sphere centred there is a disc in
their plane.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, as_positive_float, readonly


def _point(name: str, value: ArrayLike) -> FloatArray:
    """A 3-D point [m]; a 2-D one gets z = 0 (the plane of planar arms)."""
    try:
        array = as_float_array(name, value, allow_inf=True).ravel()
    except InvalidInputError as error:  # a string, a ragged list, NaN: the same message
        raise InvalidInputError(
            f"{name} must be 2 or 3 finite numbers [m], got {value!r}"
        ) from error
    if array.size == 2:
        array = np.append(array, 0.0)
    if array.size != 3 or not np.isfinite(array).all():
        raise InvalidInputError(f"{name} must be 2 or 3 finite numbers [m], got {value!r}")
    return readonly(array)


def _positive(name: str, value: float) -> float:
    """A finite positive length [m]: a number, not a boolean, a string or a list."""
    if np.ndim(value) != 0:
        raise InvalidInputError(f"{name} must be a positive number [m], got {value!r}")
    try:
        return as_positive_float(name, value)
    except InvalidInputError as error:
        raise InvalidInputError(f"{name} must be a positive number [m], got {value!r}") from error


@dataclass(frozen=True)
class Waypoints:
    """A known motion: the obstacle's reference point at ``times``, linear in between.

    Attributes:
        times: Increasing instants [s], ``(m,)``, m ≥ 2.
        positions: The reference point at those instants [m], ``(m, 3)`` (or ``(m, 2)``).
    """

    times: FloatArray
    positions: FloatArray

    def __post_init__(self) -> None:
        times = as_float_array("trajectory times", self.times, (None,), allow_inf=True)
        points = np.atleast_2d(
            as_float_array("trajectory positions", self.positions, allow_inf=True)
        )
        if points.shape[-1] == 2:
            points = np.column_stack((points, np.zeros(len(points))))
        if times.size < 2 or points.shape != (times.size, 3):
            raise InvalidInputError(
                f"a trajectory needs m ≥ 2 times and m points of 2 or 3 coordinates, got "
                f"{times.size} times and points of shape {np.shape(self.positions)}"
            )
        if not (np.isfinite(times).all() and np.isfinite(points).all()):
            raise InvalidInputError("trajectory times and points must be finite")
        if (np.diff(times) <= 0.0).any():
            raise InvalidInputError(f"trajectory times must increase, got {times.tolist()}")
        object.__setattr__(self, "times", readonly(times))
        object.__setattr__(self, "positions", readonly(points))

    @property
    def speed_bound(self) -> float:
        """The largest speed of the reference point along the waypoints [m/s]."""
        steps = np.linalg.norm(np.diff(self.positions, axis=0), axis=1)
        return float(np.max(steps / np.diff(self.times)))

    def at(self, t: float) -> FloatArray:
        """The reference point at time t [m], ``(3,)``."""
        return np.array([np.interp(t, self.times, self.positions[:, i]) for i in range(3)])


@dataclass(frozen=True)
class Obstacle(ABC):
    """A rigid obstacle. Subclasses give the shape; ``motion`` moves its reference point.

    Attributes:
        name: Shown in reports (default: the shape's kind and index in the scene).
        motion: Where the reference point (centre, or the first point of a capsule) is over
            time; None: fixed.
    """

    name: str = field(default="", kw_only=True)
    motion: Waypoints | None = field(default=None, kw_only=True)

    @abstractmethod
    def geometry(self) -> Any:
        """The coal collision geometry, in the obstacle's own frame."""

    @abstractmethod
    def _placement(self) -> tuple[FloatArray, FloatArray]:
        """Rotation and position of the obstacle's frame when fixed."""

    @abstractmethod
    def _reference(self) -> FloatArray:
        """The point that ``motion`` moves."""

    @property
    def speed_bound(self) -> float:
        """The largest speed of any of its points [m/s] (it translates): 0 when fixed."""
        return 0.0 if self.motion is None else self.motion.speed_bound

    def placement(self, t: float = 0.0) -> tuple[FloatArray, FloatArray]:
        """Rotation ``(3, 3)`` and position ``(3,)`` of the obstacle's frame at time t."""
        rotation, position = self._placement()
        if self.motion is None:
            return rotation, position
        return rotation, position + self.motion.at(t) - self._reference()


@dataclass(frozen=True)
class Sphere(Obstacle):
    """A ball (a disc in the plane of a planar arm)."""

    center: FloatArray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point("center", self.center))
        object.__setattr__(self, "radius", _positive("radius", self.radius))

    def geometry(self) -> Any:  # noqa: D102 - documented in Obstacle
        import coal

        return coal.Sphere(self.radius)

    def _placement(self) -> tuple[FloatArray, FloatArray]:
        return np.eye(3), np.array(self.center)

    def _reference(self) -> FloatArray:
        return np.array(self.center)


@dataclass(frozen=True)
class Capsule(Obstacle):
    """The points within ``radius`` of the segment from ``start`` to ``end``."""

    start: FloatArray
    end: FloatArray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _point("start", self.start))
        object.__setattr__(self, "end", _point("end", self.end))
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        if np.linalg.norm(self.end - self.start) <= 0.0:
            raise InvalidInputError("a capsule's start and end must differ (else: a sphere)")

    def geometry(self) -> Any:  # noqa: D102 - documented in Obstacle
        import coal

        return coal.Capsule(self.radius, float(np.linalg.norm(self.end - self.start)))

    def _placement(self) -> tuple[FloatArray, FloatArray]:
        return rotation_onto_z(self.end - self.start), 0.5 * (self.start + self.end)

    def _reference(self) -> FloatArray:
        return np.array(self.start)


@dataclass(frozen=True)
class Box(Obstacle):
    """A box of side lengths ``size`` centred at ``center``, axes rotated by ``rotation``."""

    center: FloatArray
    size: FloatArray
    rotation: FloatArray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point("center", self.center))
        size = as_float_array("size", self.size, allow_inf=True).ravel()
        if size.size != 3 or not (np.isfinite(size).all() and (size > 0).all()):
            raise InvalidInputError(f"size must be 3 positive side lengths [m], got {self.size!r}")
        object.__setattr__(self, "size", readonly(size))
        rotation = as_float_array("rotation", self.rotation, allow_inf=True)
        if (
            rotation.shape != (3, 3)
            or not np.allclose(rotation @ rotation.T, np.eye(3))
            or not np.linalg.det(rotation) > 0.0
        ):
            raise InvalidInputError(
                "rotation must be a 3×3 rotation matrix (orthonormal, determinant +1; "
                f"a reflection is no rotation), got {rotation.tolist()}"
            )
        object.__setattr__(self, "rotation", readonly(rotation))

    def geometry(self) -> Any:  # noqa: D102 - documented in Obstacle
        import coal

        return coal.Box(*self.size)

    def _placement(self) -> tuple[FloatArray, FloatArray]:
        return np.array(self.rotation), np.array(self.center)

    def _reference(self) -> FloatArray:
        return np.array(self.center)


@dataclass(frozen=True)
class HalfSpace(Obstacle):
    """Everything below a plane (a table, a floor, a wall): ``normal · (x − point) ≤ 0``.

    The free side is the one the normal points to.
    """

    normal: FloatArray
    point: FloatArray

    def __post_init__(self) -> None:
        normal = _point("normal", self.normal)
        length = float(np.linalg.norm(normal))
        if length == 0.0:
            raise InvalidInputError("a half-space's normal must not be zero")
        object.__setattr__(self, "normal", readonly(normal / length))
        object.__setattr__(self, "point", _point("point", self.point))

    def geometry(self) -> Any:  # noqa: D102 - documented in Obstacle
        import coal

        return coal.Halfspace(np.array(self.normal), float(self.normal @ self.point))

    def _placement(self) -> tuple[FloatArray, FloatArray]:
        return np.eye(3), np.zeros(3)

    def _reference(self) -> FloatArray:
        return np.array(self.point)


def rotation_onto_z(direction: FloatArray) -> FloatArray:
    """A rotation whose z axis is ``direction`` (coal's capsules lie along z)."""
    z = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = _cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack((x, _cross(z, x), z))


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """The cross product a × b of two 3-vectors (NumPy's cross is slow on small arrays)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )
