"""Timing laws: progress s(t) ∈ [0, 1] along a path and its first two derivatives.

Before ``t = 0`` the progress is 0, after ``duration`` it is 1, with zero derivatives.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, as_positive_float


class TimingLaw(ABC):
    """Maps time to normalised progress along a path.

    Attributes:
        duration: Time to travel the whole path [s].
    """

    duration: float

    def __call__(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Progress ``s``, its rate ``ṡ`` [1/s] and ``s̈`` [1/s²] at times ``t``, same shape."""
        times = as_float_array("t", t)
        inside = np.clip(times, 0.0, self.duration)
        s, sd, sdd = self._evaluate(inside)
        moving = (times > 0.0) & (times < self.duration)
        return s, np.where(moving, sd, 0.0), np.where(moving, sdd, 0.0)

    @abstractmethod
    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The law for ``0 <= t <= duration``."""


class Trapezoidal(TimingLaw):
    """Trapezoidal speed: constant acceleration, cruise, constant deceleration.

    Args:
        duration: Total time T [s].
        acceleration_time: Length of the acceleration (and deceleration) phase [s],
            at most ``duration / 2``. The cruise rate is ``1 / (T - acceleration_time)``.
    """

    def __init__(self, duration: float, acceleration_time: float) -> None:
        self.duration = as_positive_float("duration", duration)
        self.acceleration_time = as_positive_float("acceleration_time", acceleration_time)
        if self.acceleration_time > self.duration / 2.0:
            raise InvalidInputError(
                f"acceleration_time must be at most duration / 2 = {self.duration / 2.0!r} s, "
                f"got {acceleration_time!r} s"
            )
        self.peak_rate = 1.0 / (self.duration - self.acceleration_time)  # [1/s]
        self.peak_acceleration = self.peak_rate / self.acceleration_time  # [1/s²]

    def __repr__(self) -> str:
        return f"Trapezoidal(duration={self.duration}, acceleration_time={self.acceleration_time})"

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        T, ta, v, a = self.duration, self.acceleration_time, self.peak_rate, self.peak_acceleration
        rising, falling = t < ta, t > T - ta
        remaining = T - t
        s = np.where(rising, 0.5 * a * t**2, 0.5 * a * ta**2 + v * (t - ta))
        s = np.where(falling, 1.0 - 0.5 * a * remaining**2, s)
        sd = np.where(rising, a * t, np.where(falling, a * remaining, v))
        sdd = np.where(rising, a, np.where(falling, -a, 0.0))
        return s, sd, sdd


class Quintic(TimingLaw):
    """Fifth-order polynomial ``s = 10σ³ - 15σ⁴ + 6σ⁵`` with σ = t/T.

    Rate and acceleration are zero at both ends.

    Args:
        duration: Total time T [s].
    """

    def __init__(self, duration: float) -> None:
        self.duration = as_positive_float("duration", duration)

    def __repr__(self) -> str:
        return f"Quintic(duration={self.duration})"

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        T = self.duration
        x = t / T
        s = x**3 * (10.0 - 15.0 * x + 6.0 * x**2)
        sd = 30.0 * x**2 * (1.0 - x) ** 2 / T
        sdd = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / T**2
        return s, sd, sdd
