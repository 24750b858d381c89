"""Control instants t̄ and prediction instants τ of the horizon (Section 3.1, Table 1).

All times are relative to the current instant t0 and in seconds. The input is a staircase
(piecewise-constant) function: step ``i`` (1-based, as in the paper) holds ``u_i`` on
``[b_{i-1}, b_i)`` with ``b_0 = 0``. ``control_ends`` stores ``b_1 … b_c``; the paper's
``Δt̄ = [b_1 - b_0, …, b_c - b_{c-1}]`` is :attr:`TimeGrid.control_durations`.

Table 1 lists t̄ as ``0, T, …, 5T, 10T, …, 25T``: these are the instants at which the steps
*start*; see docs/design.md, "Control instants", and :meth:`TimeGrid.from_step_starts`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .exceptions import InvalidInputError
from .validation import FloatArray, as_increasing, as_positive_float, check_time, readonly

Tail = Literal["zero", "hold", "viable"]
TAILS: tuple[Tail, ...] = ("zero", "hold", "viable")


@dataclass(frozen=True)
class TimeGrid:
    """The horizons of one predictive cycle.

    Attributes:
        sample_time: Period T of the control loop [s]; the first input is applied for T.
        control_ends: Ends ``b_1 < … < b_c`` of the input steps [s], shape ``(c,)``.
        prediction_times: Prediction instants ``τ_1 < … < τ_p`` [s], shape ``(p,)``.
        tail: Input after the control horizon ``b_c``: ``"zero"`` (eq. 19 read literally,
            the default), ``"hold"`` (the last step lasts for ever) or ``"viable"``: predicted
            as ``"zero"``, but the bound rows after ``b_c`` are replaced by rows that keep
            every joint able to brake to rest within its bounds
            (:mod:`predik.limits.viability`).
    """

    sample_time: float
    control_ends: FloatArray
    prediction_times: FloatArray
    tail: Tail = "zero"
    control_durations: FloatArray = field(init=False, repr=False)
    prediction_weights: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        sample_time = as_positive_float("sample_time", self.sample_time)
        ends = as_increasing("control_ends", self.control_ends)
        taus = as_increasing("prediction_times", self.prediction_times)
        _check_size("the number of control_ends", ends.size, MAX_CONTROL_STEPS)
        _check_size("the number of prediction_times", taus.size, MAX_PREDICTION_INSTANTS)
        if self.tail not in TAILS:
            raise InvalidInputError(f"tail must be one of {TAILS}, got {self.tail!r}")
        if ends[-1] > taus[-1] * (1.0 + 1e-12):
            raise InvalidInputError(
                f"control_ends[-1] = {float(ends[-1])!r} s lies beyond the last prediction instant "
                f"{float(taus[-1])!r} s: the inputs after it would influence no prediction"
            )
        _check_first_step("control_ends[0]", float(ends[0]), sample_time)
        object.__setattr__(self, "sample_time", sample_time)
        object.__setattr__(self, "control_ends", readonly(ends))
        object.__setattr__(self, "prediction_times", readonly(taus))
        # Δt̄ of (38): durations of the input steps, (c,)
        object.__setattr__(
            self, "control_durations", readonly(np.diff(np.concatenate(([0.0], ends))))
        )
        # Δτ̄ of (38): diag(τ_1, τ_2 - τ_1, …), (p,)
        object.__setattr__(
            self, "prediction_weights", readonly(np.diff(np.concatenate(([0.0], taus))))
        )

    @property
    def n_control(self) -> int:
        """Number c of control instants (input steps)."""
        return int(self.control_ends.size)

    @property
    def n_prediction(self) -> int:
        """Number p of prediction instants."""
        return int(self.prediction_times.size)

    @property
    def control_horizon(self) -> float:
        """End ``b_c`` of the last input step [s]."""
        return float(self.control_ends[-1])

    @property
    def prediction_horizon(self) -> float:
        """Last prediction instant ``τ_p`` [s]."""
        return float(self.prediction_times[-1])

    @classmethod
    def from_step_starts(
        cls,
        step_starts: ArrayLike,
        prediction_times: ArrayLike,
        sample_time: float,
        tail: Tail = "zero",
    ) -> TimeGrid:
        """Build a grid from the instants at which the input steps start (Table 1's t̄).

        The first start must be 0. Step ``i`` ends where step ``i+1`` starts; the last step
        lasts as long as the one before it (one step only: one sample).

        Args:
            step_starts: ``t̄ = [0, t̄_2, …, t̄_c]`` [s], strictly increasing.
            prediction_times: ``τ_1 … τ_p`` [s], strictly increasing and positive.
            sample_time: Period T [s].
            tail: Input after the control horizon, ``"zero"`` or ``"hold"``.
        """
        starts = as_increasing("step_starts", step_starts, strictly_positive=False)
        if starts[0] != 0.0:
            raise InvalidInputError(f"step_starts[0] must be 0, got {starts[0]}")
        T = as_positive_float("sample_time", sample_time)
        if starts.size > 1:
            _check_first_step("step_starts[1]", float(starts[1]), T)
        last = starts[-1] - starts[-2] if starts.size > 1 else T
        ends = np.concatenate((starts[1:], [starts[-1] + last]))
        return cls(sample_time, ends, as_increasing("prediction_times", prediction_times), tail)

    @classmethod
    def table1(cls, sample_time: float = 1e-3, tail: Tail = "zero") -> TimeGrid:
        """The paper's Table 1: ``N_p = 40`` prediction and ``N_c = 10`` control instants.

        τ = T, 2T, …, 5T, 10T, …, 30T, 40T, …, 80T, 105T, …, 705T and
        t̄ = 0, T, …, 5T, 10T, …, 25T (step starts), so that the steps end at the first ten
        prediction instants ``T … 5T, 10T … 30T``.
        """
        T = as_positive_float("sample_time", sample_time)
        multiples = np.concatenate(
            (
                np.arange(1, 6),  # T … 5T
                np.arange(10, 31, 5),  # 10T … 30T
                np.arange(40, 81, 10),  # 40T … 80T
                np.arange(105, 706, 25),  # 105T … 705T
            )
        )
        # Steps start at 0, T … 5T, 10T … 25T; their ends are taken from τ itself so that they
        # equal the first ten prediction instants bit for bit (25T + 5T can differ from 30T).
        return cls(T, multiples[:10] * T, multiples * T, tail)

    @classmethod
    def growing(
        cls,
        sample_time: float = 1e-3,
        n_control: int = 10,
        factor: float = 2.0,
        tail: Tail = "zero",
    ) -> TimeGrid:
        """Table 1's prediction instants with input steps growing by ``factor``.

        The steps end at T, factor·T, factor²·T, …: the control horizon covers most of the
        0.705 s prediction horizon with few steps, so the plan can brake before a far bound
        instead of coasting into it with the zero tail (the k = 2 infeasibility of
        docs/design.md, "The zero tail's coast"), at the cost of a coarse input far ahead (the
        paper's argument for irregular instants).

        Args:
            sample_time: T [s].
            n_control: Number c of input steps.
            factor: Ratio of consecutive step ends, > 1.
            tail: Input after the control horizon.
        """
        T = as_positive_float("sample_time", sample_time)
        n_control = _count("n_control", n_control, MAX_CONTROL_STEPS)
        if not factor > 1.0:
            raise InvalidInputError(f"factor must be > 1, got {factor!r}")
        taus = cls.table1(T).prediction_times
        with np.errstate(over="ignore"):  # factor = 1e308 overflows: refused just below
            ends = float(factor) ** np.arange(n_control) * T
        if not np.isfinite(ends[-1]):
            raise InvalidInputError(
                f"factor = {factor!r} with n_control = {n_control}: the last step would end at "
                f"factor^{n_control - 1} T, beyond the largest float and the last prediction "
                f"instant {float(taus[-1])!r} s; give a smaller factor or fewer steps"
            )
        return cls(T, ends, taus, tail)

    @classmethod
    def four_step(cls, sample_time: float = 1e-3, tail: Tail = "zero") -> TimeGrid:
        """:meth:`growing` with 4 steps growing 8-fold: steps ending at T, 8T, 64T, 512T.

        The URDF robots' default (scenario files, ``panda-circle``): on a 7-joint arm the cycle
        is about half Table 1's and every fallback level fits a 1 ms period
        (docs/performance.md, "Fallback cycles").
        """
        return cls.growing(sample_time, n_control=4, factor=8.0, tail=tail)

    @classmethod
    def doubling(cls, sample_time: float = 1e-3, tail: Tail = "zero") -> TimeGrid:
        """:meth:`growing` with 10 steps ending at T, 2T, 4T, …, 512T (same QP size as Table 1)."""
        return cls.growing(sample_time, 10, 2.0, tail)

    @classmethod
    def uniform(
        cls,
        sample_time: float,
        n_control: int,
        n_prediction: int,
        tail: Tail = "zero",
    ) -> TimeGrid:
        """Classic discrete-time MPC grid: every instant one sample apart."""
        T = as_positive_float("sample_time", sample_time)
        c, p = (
            _count("n_control", n_control, MAX_CONTROL_STEPS),
            _count("n_prediction", n_prediction, MAX_PREDICTION_INSTANTS),
        )
        return cls(T, T * np.arange(1, c + 1), T * np.arange(1, p + 1), tail)

    @classmethod
    def geometric(
        cls,
        sample_time: float,
        n_control: int,
        n_prediction: int,
        prediction_horizon: float,
        control_horizon: float | None = None,
        tail: Tail = "zero",
    ) -> TimeGrid:
        """Irregular grid: the first instant at T, then spacing growing geometrically.

        Useful for scaling studies: any number of instants spanning a fixed horizon.

        Args:
            sample_time: Period T [s].
            n_control: Number c of input steps.
            n_prediction: Number p of prediction instants.
            prediction_horizon: Last prediction instant τ_p [s].
            control_horizon: Last step end b_c [s]; default ``prediction_horizon / 20``,
                at least ``c`` samples.
            tail: Input after the control horizon.
        """
        T = as_positive_float("sample_time", sample_time)
        horizon = as_positive_float("prediction_horizon", prediction_horizon)
        check_time("prediction_horizon", horizon)  # the bisection's r**count overflows at 1e308
        n_control = _count("n_control", n_control, MAX_CONTROL_STEPS)
        n_prediction = _count("n_prediction", n_prediction, MAX_PREDICTION_INSTANTS)
        if control_horizon is None:
            control_horizon = max(horizon / 20.0, n_control * T)
        control_horizon = as_positive_float("control_horizon", control_horizon)
        check_time("control_horizon", control_horizon)
        return cls(
            T,
            _geometric_instants(T, n_control, control_horizon),
            _geometric_instants(T, n_prediction, horizon),
            tail,
        )


MAX_CONTROL_STEPS = 200
"""Most input steps (control instants) of a grid. Table 1 has 10; each cycle solves a QP of
n × c variables, which with c = 1000 takes half a minute per cycle on a 4-joint arm, and
c = 2**31 cannot even be allocated."""
MAX_PREDICTION_INSTANTS = 1000
"""Most prediction instants of a grid (Table 1 has 40): each adds n k rows to every QP."""


def _count(name: str, value: int, largest: int) -> int:
    """A number of instants: an integer in 1 … ``largest``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise InvalidInputError(f"{name} must be an integer >= 1, got {value!r}")
    _check_size(name, int(value), largest)
    return int(value)


def _check_size(name: str, count: int, largest: int) -> None:
    """Refuse more instants than ``largest``: a QP too large to solve every cycle."""
    if count > largest:
        raise InvalidInputError(
            f"{name} must be at most {largest} (Table 1 has 10 input steps and 40 prediction "
            f"instants; every cycle solves a QP that grows with both), got {count}"
        )


def _check_first_step(name: str, end: float, sample_time: float) -> None:
    """Refuse a first input step shorter than one sample: that input is applied for T."""
    if end < sample_time * (1.0 - 1e-12):
        raise InvalidInputError(
            f"{name} = {end!r} s is shorter than sample_time = {sample_time!r} s: the first "
            "input is applied for a whole sample, so its step must last at least T; lengthen "
            "the first step or shorten sample_time"
        )


def _geometric_instants(first: float, count: int, last: float) -> FloatArray:
    """``count`` increasing instants from ``first`` to ``last`` with geometric spacing."""
    if count < 1:
        raise InvalidInputError(f"number of instants must be >= 1, got {count}")
    if count == 1:
        return np.array([first])
    if last < count * first * (1.0 - 1e-12):
        raise InvalidInputError(
            f"a horizon of {last!r} s cannot hold {count} instants at least {first!r} s apart"
        )
    if np.isclose(last, count * first):
        return first * np.arange(1, count + 1)
    # Solve first * (r**count - 1) / (r - 1) == last for the ratio r > 1 by bisection.
    low, high = 1.0, 2.0
    while first * (high**count - 1.0) / (high - 1.0) < last:
        high *= 2.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if first * (mid**count - 1.0) / (mid - 1.0) < last:
            low = mid
        else:
            high = mid
    spacing = first * high ** np.arange(count)
    instants = np.cumsum(spacing)
    instants[-1] = last
    return instants
