"""A Cartesian reference: a path travelled with a timing law, x_d(t), ẋ_d(t), ẍ_d(t)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray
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
