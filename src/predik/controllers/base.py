"""The interface every controller shares, so the simulation, metrics and CLI treat them alike.

A controller commands a chain of k integrators per joint (k = its ``order``): at each cycle it
receives the measured state ξ (joint-major, (15)) and the time, and returns the input
``u = q^(k)`` to hold during the next sample.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..limits.bounds import JointBounds
from ..model import zero_order_hold
from ..tasks.task import Task
from ..validation import FloatArray, as_float_array


@dataclass(kw_only=True)
class StepResult:
    """The outcome of one control cycle.

    Attributes:
        command: Input ``u = q^(k)`` for the next sample, shape ``(n,)``.
        level: How the cycle was solved (:class:`Level`).
        status: Solver status of the accepted solve, or a fault description.
        iterations: Solver iterations, all solves of the cycle together.
        solves: Number of QP solves in the cycle.
        build_time: Time spent building the QP(s) [s].
        solve_time: Time spent in the solver(s) [s].
        time_scaling: Mean progress rate along the task over the sample (1 nominal, < 1 when
            slowed, 0 where the task waits): the task clock advances by
            ``time_scaling * T`` (it never goes back).
        extra: Controller-specific diagnostics (name to number).
    """

    command: FloatArray
    level: Level = Level.NOMINAL
    status: str = "optimal"
    iterations: int = 0
    solves: int = 1
    build_time: float = 0.0
    solve_time: float = 0.0
    time_scaling: float = 1.0
    extra: dict[str, float] = field(default_factory=dict)


class Controller(ABC):
    """Base class of the controllers.

    Attributes:
        name: Short name used in tables and plots.
        task: The task tracked.
        bounds: Joint bounds.
        order: k, the derivative of q the command sets.
        sample_time: Control period T [s].
    """

    name: str = "controller"
    task: Task
    bounds: JointBounds
    order: int
    sample_time: float

    @property
    def n_joints(self) -> int:
        """Number n of joints."""
        return self.bounds.n_joints

    @abstractmethod
    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Start a new run from the state ξ0 at time t0 (validates ξ0 against the bounds)."""

    @abstractmethod
    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """One control cycle: the command to apply from t to t + T."""

    def qp_size(self) -> dict[str, int]:
        """Numbers of variables, equality and inequality rows of the cycle's QP (0 if none)."""
        return {"variables": 0, "equalities": 0, "inequalities": 0}

    _started: bool = False  # set by reset()
    _last_time: float = -np.inf  # time of the last cycle (or of reset)
    # Where the joints are, for a braking step: the last valid state and, if set, the command
    # applied since (the state is then moved one sample ahead by it, see _braking_state).
    _origin: FloatArray | None = None
    _origin_command: FloatArray | None = None
    _hold_cache: tuple[FloatArray, FloatArray] | None = None

    def _start(self, t0: float) -> None:
        """End of :meth:`reset`: cycles may start, from time t0 on."""
        self._last_time = t0
        self._started = True

    def _begin_cycle(self, xi: ArrayLike, t: float) -> tuple[float, FloatArray | None]:
        """Start a cycle: the clock, and the measured state (``None`` if NaN/inf).

        Raises:
            InvalidInputError: If :meth:`reset` was not called, ξ has the wrong shape, or t is
                not a finite number or goes back before the last cycle's time.
        """
        start = time.perf_counter()
        if not self._started:
            raise InvalidInputError("call reset(xi0) before step()")
        now = cycle_time(t, "t")
        if now < self._last_time:
            raise InvalidInputError(
                f"t = {now!r} s is before the last cycle's t = {self._last_time!r} s: time must "
                "not go backwards; call reset(xi0, t0) to start a new run"
            )
        self._last_time = now
        self.task.observe(self.task_clock(now))  # a streaming task takes its targets up to it
        return start, self._measured_state(xi)

    def task_clock(self, t: float) -> float:
        """The task clock σ at time t [s], the time along the task's reference.

        t itself, unless the controller slows its task down (the predictive controller's task
        scaling). A streamed target is pushed at σ
        (:meth:`~predik.tasks.streaming.StreamingReference.push`).
        """
        return t

    def _remember(self, state: FloatArray, command: FloatArray | None = None) -> None:
        """Note where the joints are, for a later braking step.

        Args:
            state: The last valid state, shape ``(n, k)``.
            command: The command applied from ``state`` on, shape ``(n,)``; the joints are then
                one sample ahead of ``state``. ``None``: they are at ``state``.

        Only the references are kept (the state one sample ahead is computed by
        :meth:`_braking_state`, only when a braking step needs it): the arrays must not change
        until the next call. The measured state of :meth:`_measured_state` is the controller's
        own copy; pass copies of commands handed to the caller.
        """
        self._origin, self._origin_command = state, command

    def _braking_state(self) -> FloatArray:
        """The state a braking step starts from, ``(n, k)``: what :meth:`_remember` noted."""
        if self._origin is None:
            return np.zeros((self.n_joints, self.order))
        if self._origin_command is None:
            return self._origin
        E, g = self._hold()
        return self._origin @ E.T + self._origin_command[:, None] * g

    def _hold(self) -> tuple[FloatArray, FloatArray]:
        """One-sample transition ``(E, g)`` of one joint (computed once, then cached)."""
        if self._hold_cache is None:
            self._hold_cache = zero_order_hold(self.order, self.sample_time)
        return self._hold_cache

    def _brake(
        self,
        reason: str,
        start: float,
        previous: FloatArray | None = None,
        *,
        solve_time: float = 0.0,
        iterations: int = 0,
        solves: int = 0,
    ) -> StepResult:
        """A FAULT cycle: the :func:`braking_command` from the last valid state.

        It brakes from the cycle's measurement when that was valid (the solver or the
        kinematics failed), else from the last valid state moved one sample ahead by the
        command that followed it; either way the state is then moved ahead by the braking
        command, so that a run of faulty cycles keeps braking from where the joints are
        predicted to be, never from a stale velocity (which would keep decelerating through
        zero and out of the bounds).

        Args:
            reason: What went wrong (the cycle's status).
            start: ``time.perf_counter()`` at the start of the cycle.
            previous: Last command, to respect the bound on q^(k+1); ``None``: not bounded.
            solve_time: Time already spent in solvers this cycle [s].
            iterations: Solver iterations this cycle.
            solves: QP solves this cycle.
        """
        state = self._braking_state()
        command = braking_command(state, self.bounds, self.order, self.sample_time, previous)
        self._remember(state.copy(), command.copy())  # the caller gets ``command``
        total = time.perf_counter() - start
        return StepResult(
            command=command,
            level=Level.FAULT,
            status=reason,
            iterations=iterations,
            solves=solves,
            build_time=total - solve_time,
            solve_time=solve_time,
        )

    def _measured_state(self, xi: ArrayLike) -> FloatArray | None:
        """ξ as an ``(n, k)`` array, or ``None`` if it contains NaN/inf (a faulty measurement).

        The array is a copy: the caller may reuse its buffer for the next measurement.

        Raises:
            InvalidInputError: On a wrong shape (a programming error, not a sensor fault).
        """
        try:
            state = np.array(xi, dtype=float)
        except (TypeError, ValueError) as error:
            raise InvalidInputError(f"state must hold numbers only, got {xi!r}") from error
        if state.shape != self._measured_shape:
            raise InvalidInputError(
                f"state must have shape {self._measured_shape}, got {state.shape}"
            )
        if not np.logical_and.reduce(np.isfinite(state)):  # (.all() goes through Python)
            return None
        return state.reshape(self._state_shape)

    @cached_property
    def _measured_shape(self) -> tuple[int]:
        """``(n k,)``: the shape of a measured state ξ."""
        return (self.n_joints * self.order,)

    @cached_property
    def _state_shape(self) -> tuple[int, int]:
        """``(n, k)``: the state as a matrix, one row per joint."""
        return (self.n_joints, self.order)


def cycle_time(t: object, name: str) -> float:
    """A cycle's time [s] as a float; anything but a finite real number is an error.

    Raises:
        InvalidInputError: On a string, a bool, an array, NaN or inf, naming ``name``.
    """
    if isinstance(t, bool) or not isinstance(t, int | float | np.integer | np.floating):
        raise InvalidInputError(f"{name} must be a number of seconds, got {t!r}")
    value = float(t)
    if not math.isfinite(value):
        raise InvalidInputError(f"{name} must be finite, got {value!r}")
    return value


def braking_command(
    state: FloatArray,
    bounds: JointBounds,
    order: int,
    sample_time: float,
    previous: FloatArray | None = None,
) -> FloatArray:
    """A command within the bounds that brings the joints toward rest.

    The target is zero velocity (k = 1), the acceleration that cancels the velocity in one
    sample (k = 2) or the jerk that cancels the acceleration (k = 3); it is clipped first to
    what the bound on q^(k+1) allows from the previous command (if given), then to the bounds
    on q^(k) itself.

    Args:
        state: Last valid (or predicted) state, shape ``(n, k)``.
        bounds: Joint bounds.
        order: k.
        sample_time: T [s].
        previous: Command applied during the last sample, shape ``(n,)``.
    """
    target = np.zeros(state.shape[0]) if order == 1 else -state[:, order - 1] / sample_time
    if order < 3 and previous is not None:
        rate_lo, rate_hi = bounds.of(order + 1)
        target = np.clip(target, previous + rate_lo * sample_time, previous + rate_hi * sample_time)
    return np.clip(target, *bounds.of(order))


def as_initial_state(xi0: ArrayLike, bounds: JointBounds, order: int) -> FloatArray:
    """Validate ξ0 (shape, finite, inside the bounds) and return a copy, shape ``(n k,)``."""
    state = as_float_array("initial state", xi0, (bounds.n_joints * order,))
    bounds.check_state(state, order)
    return state
