r"""The textbook baseline: pseudo-inverse resolution with null-space joint centering.

Velocity level (k = 1), after Liégeois (1977):

.. math::

    \dot q = J^+ (\dot x_d(t + T/2) + K e) + (I - J^+ J)\,\dot q_0, \qquad
    \dot q_0 = -k_0\, D^{-2} (q - \bar q),

where :math:`D = \mathrm{diag}(Q_{max} - Q_{min})/2` normalises each joint by its half range
(a joint with an unbounded range is not centred), q̄ the scenario's posture (its
``range_reference``, as the other controllers'; the mid-range by default) and k_0 [1/s] the
centering gain. The method does not know the bounds: the command is then saturated joint by
joint to the velocity bounds and to the one-step position bounds
:math:`(Q_{min} - q)/T \le \dot q \le (Q_{max} - q)/T`. A saturated cycle deforms the task; it is
reported as :attr:`Level.TASK_RELAXED` with status ``"saturated"``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..cycle.ladder import Level
from ..limits.bounds import JointBounds
from ..tasks.task import Task, check_initial_error
from ..validation import FloatArray, as_float_array, as_positive_float
from .base import Controller, StepResult, as_initial_state, cycle_time
from .tuning import Tuning


@dataclass(frozen=True)
class PseudoInverseConfig:
    """Tuning of :class:`PseudoInverseController`.

    Attributes:
        sample_time: T [s].
        clik_gain: K [1/s] of the task feedback (the predictive controller's default).
        centering_gain: k_0 [1/s] of the null-space joint centering.
        rcond: Relative cut-off of small singular values in J⁺.
        start_tolerance: Largest accepted task error at the initial state.
        range_reference: q̄ [rad or m], ``(n,)``; None: the middle of the position bounds.
    """

    sample_time: float = 1e-3
    clik_gain: float = 100.0
    centering_gain: float = 10.0
    rcond: float = 1e-6
    start_tolerance: float = 1e-3
    range_reference: ArrayLike | None = None

    def __post_init__(self) -> None:
        as_positive_float("sample_time", self.sample_time)
        as_positive_float("clik_gain", self.clik_gain, allow_zero=True)
        as_positive_float("centering_gain", self.centering_gain, allow_zero=True)
        as_positive_float("rcond", self.rcond)
        as_positive_float("start_tolerance", self.start_tolerance)
        if self.range_reference is not None:
            as_float_array("range_reference", self.range_reference, (None,))

    @classmethod
    def from_tuning(cls, tuning: Tuning, **options: Any) -> PseudoInverseConfig:
        """Sample time, CLIK gain, start tolerance and q̄ of ``tuning``; ``options``: the rest."""
        return cls(
            sample_time=tuning.sample_time,
            clik_gain=tuning.clik_gain,
            start_tolerance=tuning.start_tolerance,
            **{"range_reference": tuning.range_reference, **options},
        )


class PseudoInverseController(Controller):
    """Pseudo-inverse with null-space joint centering, saturated at the bounds (k = 1).

    Args:
        task: The Cartesian task.
        bounds: Joint bounds (position and velocity are enforced by saturation).
        config: Tuning; see :class:`PseudoInverseConfig`.
    """

    name = "pinv"
    order = 1

    def __init__(
        self, task: Task, bounds: JointBounds, config: PseudoInverseConfig | None = None
    ) -> None:
        self.config = config or PseudoInverseConfig()
        self.task = task
        self.bounds = bounds
        self.sample_time = self.config.sample_time
        q_lo, q_hi = bounds.of(0)
        finite = np.isfinite(q_lo) & np.isfinite(q_hi) & (q_hi > q_lo)
        half = np.where(finite, 0.5 * (q_hi - q_lo), 1.0)
        self._centering = np.where(finite, self.config.centering_gain / half**2, 0.0)  # (n,)
        self._q_bar = (
            bounds.mid_range
            if self.config.range_reference is None
            else as_float_array("range_reference", self.config.range_reference, (bounds.n_joints,))
        )
        self._started = False

    def __repr__(self) -> str:
        return f"PseudoInverseController(n_joints={self.n_joints})"

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Validate ξ0 (bounds, task start)."""
        t0 = cycle_time(t0, "t0")
        state = as_initial_state(xi0, self.bounds, 1).reshape(self.n_joints, 1)
        check_initial_error(self.task, state[:, 0], self.config.start_tolerance, t0)
        self._remember(state)
        self._start(t0)

    def unsaturated(self, q: FloatArray, t: float) -> FloatArray:
        """The Liégeois command before saturation [rad/s], shape ``(n,)``."""
        task = self.task
        J = task.jacobian(q)
        if not np.isfinite(J).all():
            return np.full(self.n_joints, np.nan)  # the caller brakes
        J_pinv = np.linalg.pinv(J, rcond=self.config.rcond)  # (n, m)
        reference = task.desired_velocity(t + 0.5 * self.sample_time)
        reference = reference + self.config.clik_gain * task.error(q, t)
        centering = -self._centering * (q - self._q_bar)
        return J_pinv @ reference + centering - J_pinv @ (J @ centering)

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """The saturated pseudo-inverse command for the next sample."""
        start, state = self._begin_cycle(xi, t)
        if state is None:
            return self._brake("state measurement contains NaN or inf", start)
        self._remember(state)  # a failure this cycle brakes from the measurement
        q = state[:, 0]
        raw = self.unsaturated(q, t)
        if not np.isfinite(raw).all():
            return self._brake("kinematics returned NaN or inf", start)
        q_lo, q_hi = self.bounds.of(0)
        v_lo, v_hi = self.bounds.of(1)
        # One-step position bounds, clipped into the velocity bounds (so that lo <= hi).
        lo = np.clip((q_lo - q) / self.sample_time, v_lo, v_hi)
        hi = np.clip((q_hi - q) / self.sample_time, v_lo, v_hi)
        command = np.clip(raw, lo, hi)
        saturated = int(np.count_nonzero(command != raw))
        self._remember(state, command.copy())  # the caller gets ``command``
        level = Level.TASK_RELAXED if saturated else Level.NOMINAL
        elapsed = time.perf_counter() - start
        return StepResult(
            command=command,
            level=level,
            status="saturated" if saturated else "optimal",
            iterations=0,
            solves=0,
            build_time=elapsed,
            solve_time=0.0,
            extra={"saturated_joints": float(saturated)},
        )
