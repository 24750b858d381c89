"""The plant: n exact chains of k integrators driven by a zero-order hold."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..model import zero_order_hold
from ..validation import FloatArray, as_float_array, as_order, as_positive_float


class IntegratorPlant:
    """``ξ(t + T) = E ξ(t) + g u`` per joint, exact for a constant input over the sample.

    Args:
        order: k.
        n_joints: n.
        sample_time: T [s].
    """

    def __init__(self, order: int, n_joints: int, sample_time: float) -> None:
        self.order = as_order(order)
        self.n_joints = int(n_joints)
        self.sample_time = as_positive_float("sample_time", sample_time)
        self._E, self._g = zero_order_hold(self.order, self.sample_time)

    def advance(self, xi: ArrayLike, u: ArrayLike) -> FloatArray:
        """State after one sample with input u held, shape ``(n k,)``."""
        state = np.asarray(xi, dtype=float).reshape(self.n_joints, self.order)
        command = as_float_array("command", u, (self.n_joints,))
        return (state @ self._E.T + command[:, None] * self._g).ravel()
