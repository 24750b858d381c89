"""Joint bounds on q, q̇, q̈ and q⃛ (Table 2, eq. 34)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import MAX_MAGNITUDE, FloatArray, as_float_array, readonly

DERIVATIVE_NAMES: tuple[str, ...] = ("position", "velocity", "acceleration", "jerk")
UNITS: tuple[str, ...] = ("rad", "rad/s", "rad/s²", "rad/s³")

MAX_POSITION = MAX_MAGNITUDE
"""Largest magnitude of a finite joint position [rad or m]: of a position bound, of q̄ and q.

No joint has a range of a million radians (or metres); a finite bound beyond it is a typo or a
stand-in for "unbounded", and would make the mid-range q̄ so large that the joint-range cost
(41) swamps every QP (1e20 rad: every cycle fails). ``inf`` is the unbounded joint."""


@dataclass(frozen=True)
class JointBounds:
    """Lower and upper bounds per joint on the joint positions and their derivatives.

    An unbounded quantity is ``±inf``. Every array has shape ``(n,)`` and is copied. A
    derivative's range must contain 0 and must not be ``[0, 0]`` (the joint could never move);
    an acceleration or jerk range must extend on both sides of 0 (else the joint could never
    come back to rest).

    Attributes:
        position_min, position_max: q_min, q_max [rad].
        velocity_min, velocity_max: q̇_min, q̇_max [rad/s].
        acceleration_min, acceleration_max: q̈_min, q̈_max [rad/s²].
        jerk_min, jerk_max: q⃛_min, q⃛_max [rad/s³].
    """

    position_min: FloatArray
    position_max: FloatArray
    velocity_min: FloatArray
    velocity_max: FloatArray
    acceleration_min: FloatArray
    acceleration_max: FloatArray
    jerk_min: FloatArray
    jerk_max: FloatArray

    def __post_init__(self) -> None:
        n = np.asarray(self.position_min).reshape(-1).size
        for name in DERIVATIVE_NAMES:
            lo = as_float_array(
                f"bounds.{name}_min", getattr(self, f"{name}_min"), (n,), allow_inf=True
            )
            hi = as_float_array(
                f"bounds.{name}_max", getattr(self, f"{name}_max"), (n,), allow_inf=True
            )
            bad = lo > hi
            if bad.any():
                i = int(np.argmax(bad))
                raise InvalidInputError(
                    f"joint {i + 1}: {name}_min = {lo[i]} exceeds {name}_max = {hi[i]}"
                )
            if name == "position":
                _check_position(lo, hi)
            else:
                _check_derivative(name, lo, hi)
            object.__setattr__(self, f"{name}_min", readonly(lo))
            object.__setattr__(self, f"{name}_max", readonly(hi))

    @classmethod
    def symmetric(
        cls,
        position_min: ArrayLike,
        position_max: ArrayLike,
        velocity: ArrayLike,
        acceleration: ArrayLike | float = np.inf,
        jerk: ArrayLike | float = np.inf,
    ) -> JointBounds:
        """Position range plus symmetric ``±`` limits on the derivatives (scalars broadcast)."""
        q_min = as_float_array("position_min", position_min, (None,), allow_inf=True)
        n = q_min.size

        def full(name: str, value: ArrayLike | float) -> FloatArray:
            array = as_float_array(name, value, allow_inf=True)
            if array.ndim == 0:
                return np.full(n, float(array))
            return as_float_array(name, array, (n,), allow_inf=True)

        v, a, j = full("velocity", velocity), full("acceleration", acceleration), full("jerk", jerk)
        return cls(q_min, full("position_max", position_max), -v, v, -a, a, -j, j)

    @property
    def n_joints(self) -> int:
        """Number n of joints."""
        return int(self.position_min.size)

    def of(self, derivative: int) -> tuple[FloatArray, FloatArray]:
        """``(min, max)`` of ``q^(derivative)``, derivative in 0..3."""
        if not 0 <= derivative < len(DERIVATIVE_NAMES):
            raise InvalidInputError(f"derivative must be in 0..3, got {derivative}")
        name = DERIVATIVE_NAMES[derivative]
        return getattr(self, f"{name}_min"), getattr(self, f"{name}_max")

    @property
    def mid_range(self) -> FloatArray:
        """Middle of the position range q̄ (0 for a joint unbounded on either side)."""
        lo, hi = self.position_min, self.position_max
        finite = np.isfinite(lo) & np.isfinite(hi)
        mid = np.zeros_like(lo)
        mid[finite] = 0.5 * (lo[finite] + hi[finite])
        return readonly(mid)

    def check_state(self, xi: ArrayLike, order: int, tolerance: float = 1e-9) -> None:
        """Raise :class:`InvalidInputError` if a joint-major state ξ lies outside the bounds.

        Args:
            xi: State ``[q_1, q̇_1, …, q_n^(k-1)]``, shape ``(n k,)``.
            order: k.
            tolerance: Accepted excess, absolute.
        """
        state = as_float_array("initial state", xi, (self.n_joints * order,)).reshape(
            self.n_joints, order
        )
        for d in range(order):
            lo, hi = self.of(d)
            value = state[:, d]
            bad = (value < lo - tolerance) | (value > hi + tolerance)
            if bad.any():
                i = int(np.argmax(bad))
                raise InvalidInputError(
                    f"initial {DERIVATIVE_NAMES[d]} of joint {i + 1} is {value[i]} {UNITS[d]}, "
                    f"outside its bounds [{lo[i]}, {hi[i]}]"
                )


def _check_position(lo: FloatArray, hi: FloatArray) -> None:
    """A finite position bound must lie within ±MAX_POSITION (inf is the unbounded joint)."""
    for side, values in (("min", lo), ("max", hi)):
        huge = np.isfinite(values) & (np.abs(values) > MAX_POSITION)
        if huge.any():
            i = int(np.argmax(huge))
            unbounded = "-inf" if side == "min" else "inf"
            raise InvalidInputError(
                f"joint {i + 1}: position_{side} = {float(values[i])!r} is beyond "
                f"±{MAX_POSITION:g} (rad or m), which no joint reaches; give {unbounded} for a "
                "joint without a position bound"
            )


def check_position_magnitude(name: str, values: FloatArray) -> None:
    """Raise :class:`InvalidInputError` if a joint position lies beyond ±MAX_POSITION.

    Args:
        name: The quantity, for the message (``"range_reference"``).
        values: Joint positions [rad or m], finite.
    """
    huge = np.abs(values) > MAX_POSITION
    if huge.any():
        i = int(np.argmax(huge.reshape(-1)))
        raise InvalidInputError(
            f"{name} must be joint positions within ±{MAX_POSITION:g} (rad or m), got "
            f"{float(values.reshape(-1)[i])!r} for joint {i + 1}"
        )


def _check_derivative(name: str, lo: FloatArray, hi: FloatArray) -> None:
    """Bounds on a derivative must contain 0 (rest) and let the joint move and come back.

    ``[0, 0]`` holds the joint still for ever; an acceleration or jerk range on one side of 0
    (``[0, a]``) lets it leave rest but never return to it.
    """
    if ((lo > 0.0) | (hi < 0.0)).any():
        i = int(np.argmax((lo > 0.0) | (hi < 0.0)))
        raise InvalidInputError(
            f"bounds on {name} must contain 0 (to allow rest), got joint {i + 1}: "
            f"[{lo[i]}, {hi[i]}]"
        )
    unit = UNITS[DERIVATIVE_NAMES.index(name)]
    if (lo == hi).any():
        i = int(np.argmax(lo == hi))
        raise InvalidInputError(
            f"joint {i + 1} can never move: its {name} bounds are [0, 0] {unit}; "
            f"give it a positive {name} bound (inf for none), or lock the joint"
        )
    one_sided = (lo == 0.0) | (hi == 0.0)
    if name != "velocity" and one_sided.any():
        i = int(np.argmax(one_sided))
        raise InvalidInputError(
            f"joint {i + 1} could never come back to rest: its {name} bounds "
            f"[{lo[i] + 0.0}, {hi[i] + 0.0}] {unit} allow one sign only; give {name}_min < 0 "
            f"< {name}_max"
        )
