"""Timing laws: progress s(t) ∈ [0, 1] along a path and its first two derivatives.

Before ``t = 0`` the progress is 0, after ``duration`` it is 1, with zero derivatives.

``__call__`` validates its input (the public entry point); :meth:`TimingLaw.progress_and_rate`
is the unvalidated per-cycle path used by the tasks (s and ṡ only, a few ufunc calls).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, as_positive_float, check_time, readonly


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

    def progress_and_rate(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``s`` and ``ṡ`` [1/s] at times ``t``, without input validation (hot path).

        ``t`` must be a float array (finite); the values equal those of :meth:`__call__`.
        """
        inside = np.minimum(np.maximum(t, 0.0), self.duration)
        s, sd, _ = self._evaluate(inside)
        return s, np.where((t > 0.0) & (t < self.duration), sd, 0.0)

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
        check_time("duration", self.duration)
        self.acceleration_time = as_positive_float("acceleration_time", acceleration_time)
        if self.acceleration_time > self.duration / 2.0:
            raise InvalidInputError(
                f"acceleration_time must be at most duration / 2 = {self.duration / 2.0!r} s, "
                f"got {acceleration_time!r} s"
            )
        self.peak_rate = 1.0 / (self.duration - self.acceleration_time)  # [1/s]
        self.peak_acceleration = self.peak_rate / self.acceleration_time  # [1/s²]
        if not np.isfinite(self.peak_acceleration):  # t_a of 1e-310 s: 0·inf in s(t)
            raise InvalidInputError(
                f"acceleration_time = {acceleration_time!r} s is too short: the progress's "
                f"acceleration 1 / ((T - t_a) t_a) overflows; give at least 1e-300 s"
            )
        T, ta, v = self.duration, self.acceleration_time, self.peak_rate
        # ṡ is piecewise linear through these knots; per segment (before 0, the three phases,
        # after T) its start time, s and ṡ there, for progress_and_rate.
        self._knots = readonly(np.array([0.0, ta, T - ta, T]))
        self._rates = readonly(np.array([0.0, v, v, 0.0]))
        ramp = 0.5 * v * ta  # s at the end of the acceleration phase
        self._segments = readonly(
            np.array(
                [
                    [0.0, 0.0, 0.0],
                    [0.0, 0.0, 0.0],
                    [ta, ramp, v],
                    [T - ta, 1.0 - ramp, v],
                    [T, 1.0, 0.0],
                ]
            )
        )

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

    def progress_and_rate(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``s`` and ``ṡ`` without validation, in seven array operations.

        ṡ is piecewise linear (``np.interp`` through 0, t_a, T - t_a, T; 0 outside), so on each
        segment starting at t_k the trapezoid rule is exact:
        ``s(t) = s(t_k) + ½ (t - t_k)(ṡ(t_k) + ṡ(t))``. The values equal :meth:`__call__` up to
        rounding (before 0 the segment is s = 0, after T it is s = 1, both with ṡ = 0).
        """
        rate = np.interp(t, self._knots, self._rates)
        # The array methods searchsorted and take: cheaper than np.searchsorted and fancy
        # indexing on small arrays (docs/performance.md, "Small measurements behind the code").
        start = self._segments.take(self._knots.searchsorted(t, "right"), axis=0)  # (..., 3)
        s = t - start[..., 0]
        s *= start[..., 2] + rate
        s *= 0.5
        s += start[..., 1]
        return s, rate


class Quintic(TimingLaw):
    """Fifth-order polynomial ``s = 10σ³ - 15σ⁴ + 6σ⁵`` with σ = t/T.

    Rate and acceleration are zero at both ends.

    Args:
        duration: Total time T [s].
    """

    def __init__(self, duration: float) -> None:
        self.duration = as_positive_float("duration", duration)
        check_time("duration", self.duration)  # T² of 1e200 s overflows

    def __repr__(self) -> str:
        return f"Quintic(duration={self.duration})"

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        T = self.duration
        x = t / T
        s = x**3 * (10.0 - 15.0 * x + 6.0 * x**2)
        sd = 30.0 * x**2 * (1.0 - x) ** 2 / T
        sdd = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / T**2
        return s, sd, sdd
