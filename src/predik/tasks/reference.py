"""A Cartesian reference: a path travelled with a timing law, x_d(t), ẋ_d(t), ẍ_d(t)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, readonly
from .paths import Path
from .timing import TimingLaw


@dataclass(frozen=True)
class CartesianReference:
    """``x_d(t) = p(s(t))``, ``ẋ_d = p'(s) ṡ``, ``ẍ_d = p''(s) ṡ² + p'(s) s̈``.

    Attributes:
        path: The geometric path.
        timing: The timing law; its duration is the duration of the task.
    """

    path: Path
    timing: TimingLaw

    def __post_init__(self) -> None:
        if not isinstance(self.path, Path):
            raise InvalidInputError(f"path must be a Path, got {type(self.path).__name__}")
        if not isinstance(self.timing, TimingLaw):
            raise InvalidInputError(f"timing must be a TimingLaw, got {type(self.timing).__name__}")

    @property
    def dim(self) -> int:
        """Dimension of the reference points."""
        return self.path.dim

    @property
    def duration(self) -> float:
        """Duration of the task [s]."""
        return self.timing.duration

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position [m], velocity [m/s] and acceleration [m/s²] at times ``t``.

        Each has shape ``(*t.shape, dim)``.
        """
        s, sd, sdd = self.timing(t)
        p, dp, ddp = self.path.evaluate(s)
        sd, sdd = sd[..., None], sdd[..., None]
        return p, dp * sd, ddp * sd**2 + dp * sdd

    def position_and_velocity(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``x_d`` [m] and ``ẋ_d`` [m/s] at times ``t`` without validation (per-cycle hot path).

        ``t`` must be a finite float array; each result has shape ``(*t.shape, dim)`` and equals
        the first two results of :meth:`evaluate` up to rounding.
        """
        s, sd = self.timing.progress_and_rate(t)
        p, dp = self.path.point_and_tangent(s)
        return p, dp * sd[..., None]

    def sample(self, count: int = 2001) -> FloatArray:
        """Points at ``count`` evenly spaced times over the duration, shape ``(count, dim)``."""
        return self.evaluate(np.linspace(0.0, self.duration, count))[0]


class SampledReference:
    """A reference's values and rates at the multiples ``k T`` of a sample time, memoised.

    The predictive controller needs the reference at ``σ`` and at ``σ + b_i`` every cycle; when
    σ and every b_i are multiples of the sample time T (the nominal case: no task scaling, the
    grids of :mod:`predik.timegrid`), those are samples of one table. The table holds a window
    of ``block`` consecutive samples computed by ``evaluate`` at ``t = k T``; a request outside
    it recomputes the window from the requested sample on (about once every ``block - c_max``
    cycles, so memory stays flat over any run), and a cycle reads its c + 1 samples instead of
    evaluating the path and the timing law.

    Args:
        evaluate: Unvalidated evaluation at an array of times, e.g.
            :meth:`CartesianReference.position_and_velocity` (x_d, ẋ_d) or an orientation's
            ``rotation_and_rate`` (R_d, ω_d); each result has the times as its first axis.
        sample_time: T [s].
        block: Samples per window (at least twice the largest offset is used).
    """

    def __init__(
        self,
        evaluate: Callable[[FloatArray], tuple[FloatArray, FloatArray]],
        sample_time: float,
        block: int = 1024,
    ) -> None:
        self.evaluate = evaluate
        self.sample_time = float(sample_time)
        self.block = int(block)
        self._first = 0  # sample of row 0 of the window
        self._count = 0
        self._values: FloatArray = np.zeros(0)
        self._rates: FloatArray = np.zeros(0)

    def __repr__(self) -> str:
        name = getattr(self.evaluate, "__qualname__", repr(self.evaluate))
        return f"SampledReference({name}, sample_time={self.sample_time})"

    @property
    def window(self) -> tuple[int, int]:
        """Samples held, ``(first, stop)``: k = first … stop - 1."""
        return self._first, self._first + self._count

    def at(self, index: int, steps: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """The value at ``index T`` (a read-only view) and the rates at ``(index + steps) T``.

        Args:
            index: Sample of σ, ``>= 0``.
            steps: Non-negative integer offsets of the control instants, increasing.
        """
        row = index - self._first
        if row < 0 or row + int(steps[-1]) >= self._count:
            self._load(index, max(self.block, 2 * (int(steps[-1]) + 1)))
            row = 0
        return self._values[row], self._rates.take(steps + row, axis=0)

    def _load(self, first: int, count: int) -> None:
        """Compute the window of ``count`` samples from ``first`` on."""
        times = np.arange(first, first + count) * self.sample_time
        values, rates = self.evaluate(times)
        self._values, self._rates = readonly(values), readonly(rates)  # at() returns views
        self._first, self._count = first, count
