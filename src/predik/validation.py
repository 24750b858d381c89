"""Input checks shared by every public constructor.

Each function returns a clean ``float64`` copy of its argument or raises
:class:`~predik.exceptions.InvalidInputError` with a message of the form
``"<name> must have shape (4,), got (3,)"``. Copies matter: a user who later edits the array they
passed in must not change a controller that was built from it. Booleans and strings are never
numbers here (NumPy and ``float`` would read ``True`` as 1 and ``"2"`` as 2). :func:`located`
names the section of a scenario file in the errors raised while it is read.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidInputError, ScenarioError

FloatArray = NDArray[np.floating[Any]]


def as_float_array(
    name: str,
    value: ArrayLike,
    shape: Sequence[int | None] | None = None,
    *,
    allow_inf: bool = False,
) -> FloatArray:
    """Convert ``value`` to a new float64 array and check its shape and values.

    Args:
        name: Name of the parameter, used in error messages.
        value: Anything NumPy can turn into an array.
        shape: Expected shape; ``None`` entries match any length.
        allow_inf: Accept ``±inf`` (for unbounded limits). NaN is never accepted.

    Returns:
        A writable float64 copy of ``value``.

    Raises:
        InvalidInputError: On a shape mismatch, a non-numeric value (NumPy would read ``True``
            as 1 and ``"2"`` as 2: booleans and strings are refused), NaN or (unless allowed)
            inf.
    """
    bad = _first_non_number(value)
    if bad is not None:
        inside = "" if bad is value else f" in {value!r}"
        raise InvalidInputError(f"{name} must hold numbers only, got {bad!r}{inside}")
    try:
        array = np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(
            f"{name} must be a number or a list of numbers (rows of equal length), got {value!r}"
        ) from error
    if shape is not None:
        expected = tuple(shape)
        pairs = zip(array.shape, expected, strict=False)
        if array.ndim != len(expected) or any(w is not None and g != w for g, w in pairs):
            shown = "(" + ", ".join("*" if s is None else str(s) for s in expected)
            shown += ",)" if len(expected) == 1 else ")"
            raise InvalidInputError(f"{name} must have shape {shown}, got {array.shape}")
    if np.isnan(array).any():
        index = tuple(int(i) for i in np.argwhere(np.isnan(array))[0])
        raise InvalidInputError(f"{name} contains NaN at index {index if array.ndim else ()}")
    if not allow_inf and np.isinf(array).any():
        index = tuple(int(i) for i in np.argwhere(np.isinf(array))[0])
        raise InvalidInputError(f"{name} must be finite, got inf at index {index}")
    return array


MAX_MAGNITUDE = 1e6
"""Largest magnitude of a finite length, coordinate or joint position [m or rad].

No manipulator reaches a thousand kilometres or turns a joint by a million radians: a larger
finite value is a typo (or a stand-in for "unbounded", which is ``inf`` where allowed), and
values near the largest float (1e308) overflow the products and norms computed from them."""


MAX_TIME = 1e9
"""Longest duration [s] of a task, a sample or a grid's horizon: 31 years. Squares of times
near 1e154 s overflow (the timing laws' s = a t²/2)."""


def check_magnitude(
    name: str,
    values: ArrayLike,
    unit: str,
    reason: str = "no robot is that large",
    limit: float = MAX_MAGNITUDE,
) -> None:
    """Raise :class:`InvalidInputError` naming an entry of ``values`` beyond ±``limit``.

    Args:
        name: The quantity, for the message (``"center"``).
        values: A number or an array; infinite entries pass (their callers decide on them).
        unit: Its unit, for the message (``"m"``).
        reason: Why, for the message.
        limit: The largest magnitude accepted (:data:`MAX_MAGNITUDE`, :data:`MAX_TIME`).
    """
    array = np.asarray(values, dtype=float)
    huge = np.isfinite(array) & (np.abs(array) > limit)
    if huge.any():
        index = tuple(int(i) for i in np.argwhere(huge)[0])
        where = f" at index {index}" if array.ndim else ""
        raise InvalidInputError(
            f"{name} must lie within ±{limit:g} {unit}, got {float(array[index])!r}"
            f"{where}: {reason}"
        )


def check_time(name: str, values: ArrayLike) -> None:
    """Raise :class:`InvalidInputError` if a time [s] in ``values`` exceeds :data:`MAX_TIME`."""
    array = np.asarray(values, dtype=float)
    late = np.isfinite(array) & (array > MAX_TIME)
    if late.any():
        index = tuple(int(i) for i in np.argwhere(late)[0])
        where = f" at index {index}" if array.ndim else ""
        raise InvalidInputError(
            f"{name} must be at most {MAX_TIME:g} s (31 years), got {float(array[index])!r}{where}"
        )


def as_positive_float(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Check that ``value`` is a finite positive (or, if allowed, non-negative) number.

    Booleans and strings are refused (``float`` would read ``True`` as 1 and ``"2"`` as 2).
    """
    if _first_non_number(value) is not None:
        raise InvalidInputError(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from error
    if not np.isfinite(number) or number < 0.0 or (number == 0.0 and not allow_zero):
        qualifier = "non-negative" if allow_zero else "positive"
        raise InvalidInputError(f"{name} must be a finite {qualifier} number, got {value!r}")
    return number


def as_number(name: str, value: Any) -> float:
    """``value`` as a float: an int or a float, not a boolean, a string or a list."""
    if isinstance(value, _NOT_NUMBERS) or not isinstance(value, int | float | np.number):
        raise InvalidInputError(f"{name} must be a number, got {value!r}")
    return float(value)


def as_integer(name: str, value: Any) -> int:
    """``value`` as an int: a float (2.0 or 2.9) and a boolean are refused."""
    if isinstance(value, _NOT_NUMBERS) or not isinstance(value, int | np.integer):
        raise InvalidInputError(f"{name} must be an integer, got {value!r}")
    return int(value)


def as_flag(name: str, value: Any) -> bool:
    """``value`` as a bool: only ``True`` and ``False`` (1 and "yes" are refused)."""
    if not isinstance(value, bool | np.bool_):
        raise InvalidInputError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def as_text(name: str, value: Any) -> str:
    """``value`` as a str (a number is refused rather than converted)."""
    if not isinstance(value, str):
        raise InvalidInputError(f"{name} must be a string, got {value!r}")
    return value


def as_table(name: str, value: Any) -> dict[str, Any]:
    """``value`` as a dict (a TOML table), e.g. a backend's settings."""
    if not isinstance(value, dict):
        raise InvalidInputError(f"{name} must be a table, got {value!r}")
    return value


def check_keys(table: Any, allowed: Sequence[str], where: str) -> None:
    """Raise :class:`ScenarioError` naming the first key of ``table`` not in ``allowed``."""
    for key in table:
        if key not in allowed:
            raise ScenarioError(
                f"unknown key {key!r} in {where}; allowed keys: {', '.join(allowed)}"
            )


@contextmanager
def located(where: str) -> Iterator[None]:
    """Put ``where`` (e.g. ``"[task]"``) before the message of an input error raised inside.

    The error becomes a :class:`~predik.exceptions.ScenarioError`, so that a scenario file's
    reader learns the section of the key a constructor refused. A ScenarioError passes as it
    is: its message already says where.
    """
    try:
        yield
    except ScenarioError:
        raise
    except InvalidInputError as error:
        raise ScenarioError(f"{where} {error}") from error


def as_increasing(name: str, value: ArrayLike, *, strictly_positive: bool = True) -> FloatArray:
    """Check that ``value`` is a non-empty, strictly increasing 1-D array of finite times."""
    times = as_float_array(name, value, (None,))
    if times.size == 0:
        raise InvalidInputError(f"{name} must not be empty")
    check_time(name, times)
    steps = np.diff(times)
    if (steps <= 0.0).any():
        i = int(np.argmax(steps <= 0.0))
        raise InvalidInputError(
            f"{name} must be strictly increasing, got {name}[{i}] = {times[i]} "
            f">= {name}[{i + 1}] = {times[i + 1]}"
        )
    if strictly_positive and times[0] <= 0.0:
        raise InvalidInputError(f"{name} must be positive, got {name}[0] = {times[0]}")
    return times


def as_order(value: int) -> int:
    """Check the integrator order k of (5): 1 (velocity), 2 (acceleration) or 3 (jerk)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value not in (1, 2, 3):
        raise InvalidInputError(f"order must be 1, 2 or 3, got {value!r}")
    return int(value)


_NOT_NUMBERS = (bool, np.bool_, str, bytes)


def _first_non_number(value: Any) -> Any:
    """The first boolean or string in ``value`` (a scalar, nested lists or an array), or None."""
    if isinstance(value, np.ndarray):
        return value if value.dtype.kind in "bUS" else None
    if isinstance(value, _NOT_NUMBERS):
        return value
    if isinstance(value, list | tuple):
        for item in value:
            found = _first_non_number(item)
            if found is not None:
                return found
    return None


def readonly(array: FloatArray) -> FloatArray:
    """Mark a precomputed constant array read-only and return it."""
    array.setflags(write=False)
    return array
