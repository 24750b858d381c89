"""A robot behind a protocol, and a loop paced on the wall clock.

A real arm is driven through its vendor's interface at a fixed rate: libfranka calls back
every millisecond, ur_rtde and ros2_control expect a command each period. predik talks to any
of them through :class:`RobotInterface`: read the measured state, write the command (the input
q^(k) and, for k ≥ 2, the q, q̇, q̈ it leads to at the end of the period, which position- and
velocity-controlled arms want). :class:`SimulatedRobot` is the exact integrator plant behind the
same protocol, and :class:`Pacer` runs a loop at the sample rate on the wall clock and measures
how late each command is (docs/realtime.md shows how a bridge to a real arm plugs in).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, as_order, as_positive_float
from .metrics import RealtimeStats, latency_stats
from .plant import IntegratorPlant


@dataclass(frozen=True)
class JointCommand:
    """What the controller sends for one period.

    Attributes:
        input: The input u = q^(k) held over the period, ``(n,)``.
        position: q at the end of the period under that input, ``(n,)``.
        velocity: q̇ at the end of the period, ``(n,)``.
        acceleration: q̈ at the end of the period (k ≥ 2; for k = 1 zero), ``(n,)``.
    """

    input: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray

    @classmethod
    def from_end_state(cls, command: ArrayLike, end_state: ArrayLike, order: int) -> JointCommand:
        """The command u and the state ξ it reaches at the end of the period.

        Args:
            command: u = q^(k), ``(n,)``.
            end_state: Joint-major ξ = [q, q̇, …, q^(k-1)] per joint after the period, ``(n k,)``.
            order: k.
        """
        k = as_order(order)
        u = np.asarray(command, dtype=float)
        end = np.asarray(end_state, dtype=float).reshape(u.size, k)
        position, velocity, acceleration = (
            end[:, d] if d < k else (u if d == k else np.zeros_like(u)) for d in range(3)
        )
        return cls(u, position, velocity, acceleration)


@runtime_checkable
class RobotInterface(Protocol):
    """A robot predik can drive: one :meth:`read` and one :meth:`write` per period.

    Attributes:
        n_joints: n.
        order: k of the commands it takes (1: velocity, 2: acceleration, 3: jerk).
        sample_time: Its control period T [s].
    """

    n_joints: int
    order: int
    sample_time: float

    def read(self) -> FloatArray:
        """The measured state ξ = [q, q̇, …, q^(k-1)] per joint, joint-major, ``(n k,)``."""
        ...

    def write(self, command: JointCommand) -> None:
        """Send the command for the period now starting."""
        ...


class SimulatedRobot:
    """The exact integrator plant behind :class:`RobotInterface`, in lock step.

    Each :meth:`write` moves the robot by one period under the command's input, whenever it
    comes: a late command delays the motion instead of holding the previous one for a period as
    a real arm's servo would; :class:`Pacer` counts those periods as deadline misses.

    Args:
        order: k.
        initial_state: ξ0, joint-major, ``(n k,)``.
        sample_time: T [s].
    """

    def __init__(self, order: int, initial_state: ArrayLike, sample_time: float) -> None:
        self.order = as_order(order)
        self.sample_time = as_positive_float("sample_time", sample_time)
        state = np.asarray(initial_state, dtype=float).ravel()
        if state.size % self.order:
            raise InvalidInputError(
                f"initial_state has {state.size} entries, not a multiple of the order {order}"
            )
        self.n_joints = state.size // self.order
        self._state = as_float_array("initial_state", state, (self.n_joints * self.order,))
        self._plant = IntegratorPlant(self.order, self.n_joints, self.sample_time)

    def __repr__(self) -> str:
        return f"SimulatedRobot(order={self.order}, n_joints={self.n_joints})"

    def read(self) -> FloatArray:
        """The state now (a copy)."""
        return self._state.copy()

    def write(self, command: JointCommand) -> None:
        """Advance one period with ``command.input`` held."""
        self._state = self._plant.advance(self._state, command.input)


class Pacer:
    """Start cycle i at ``t0 + i T`` on the wall clock and time its command.

    A cycle waits for its period by spinning on the clock, as real-time loops do on a core of
    their own: a loop that sleeps lets the CPU idle, and the next cycle then runs on a cold
    core (measured here: the paper's k = 2 cycle took 265 µs after a sleep, 127 µs spinning;
    docs/realtime.md). ``sleep=True`` sleeps until shortly before the period instead, to share
    the core. A cycle that starts late starts at once and the loop catches up, periods are not
    skipped. A command written more than T after its period began missed its deadline.

    Args:
        sample_time: T [s].
        cycles: Cycles the loop will run (the latency array's size).
        clock: Seconds of a monotonic clock (default :func:`time.perf_counter`).
        sleep: Sleep until ``spin`` seconds before each period (default: spin throughout).
        sleeper: Sleeps that many seconds (default :func:`time.sleep`).
        spin: With ``sleep``, how long before a period to stop sleeping and spin [s] (a
            sleep may overshoot by a scheduler tick).
    """

    def __init__(
        self,
        sample_time: float,
        cycles: int,
        clock: Callable[[], float] = time.perf_counter,
        sleep: bool = False,
        sleeper: Callable[[float], None] = time.sleep,
        spin: float = 2e-4,
    ) -> None:
        self.sample_time = as_positive_float("sample_time", sample_time)
        self.latency = np.full(int(cycles), np.nan)
        self._clock, self._sleeper = clock, sleeper
        self._spin = spin if sleep else np.inf
        self._start: float | None = None

    def wait(self, cycle: int) -> None:
        """Return when cycle ``cycle``'s period begins (at once for the first, or if late)."""
        if self._start is None:
            self._start = self._clock()
            return
        due = self._start + cycle * self.sample_time
        ahead = due - self._clock()
        if ahead > self._spin:
            self._sleeper(ahead - self._spin)
        while self._clock() < due:
            pass

    def sent(self, cycle: int) -> None:
        """Record that cycle ``cycle``'s command has been written."""
        if self._start is None:
            raise InvalidInputError("Pacer.sent() before the first wait()")
        self.latency[cycle] = self._clock() - (self._start + cycle * self.sample_time)

    def stats(self, cycles: int | None = None) -> RealtimeStats:
        """Deadline misses and latency over the first ``cycles`` cycles (default all)."""
        latency = self.latency[: len(self.latency) if cycles is None else cycles]
        latency = latency[np.isfinite(latency)]
        return RealtimeStats(
            deadline_misses=int(np.count_nonzero(latency > self.sample_time)),
            latency_s=latency_stats(latency),
        )
