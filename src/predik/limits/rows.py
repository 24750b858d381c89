r"""Linear inequality rows over the horizon, affine in the cycle's parameters.

Every limit is written as

.. math::  \text{lower} - M z \le G u \le \text{upper} - M z,

where u is the stacked input of the horizon and ``z = [ξ0; u_prev]`` collects what changes from
one cycle to the next (the current state and the input applied during the last sample). ``G``,
``M`` and the constant bounds are built once; per cycle only ``M @ z`` is computed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..validation import FloatArray, readonly


class InequalityRows(NamedTuple):
    """Rows ``lower - M z <= G u <= upper - M z``.

    Attributes:
        G: Row matrix, shape ``(r, n c)``.
        M: Parameter matrix, shape ``(r, n k + n)``.
        lower: Constant lower bounds, shape ``(r,)`` (may be ``-inf``).
        upper: Constant upper bounds, shape ``(r,)`` (may be ``+inf``).
        soft: True for rows that may be relaxed when the hard problem is infeasible, ``(r,)``.
        derivative: Which derivative of q each row bounds (0 position, 1 velocity, …), ``(r,)``.
        time: Instant each row refers to, relative to t0 [s], ``(r,)``.
    """

    G: FloatArray
    M: FloatArray
    lower: FloatArray
    upper: FloatArray
    soft: np.ndarray
    derivative: np.ndarray
    time: FloatArray

    @property
    def n_rows(self) -> int:
        """Number of rows r."""
        return int(self.G.shape[0])


def stack_rows(parts: list[InequalityRows], n_input: int, n_param: int) -> InequalityRows:
    """Concatenate row blocks, drop rows unbounded on both sides and exact duplicates.

    Of a set of identical rows the first is kept, so a hard row at an early instant wins over a
    soft copy of itself later in the horizon (e.g. the constant position beyond the control
    horizon for k = 1).
    """
    if not parts:
        empty = np.zeros((0, n_input))
        return InequalityRows(
            empty,
            np.zeros((0, n_param)),
            np.zeros(0),
            np.zeros(0),
            np.zeros(0, bool),
            np.zeros(0, int),
            np.zeros(0),
        )
    fields = [np.concatenate([getattr(p, name) for p in parts]) for name in InequalityRows._fields]
    rows = InequalityRows(*fields)
    bounded = np.isfinite(rows.lower) | np.isfinite(rows.upper)
    # Rounded, so that rows equal up to floating-point noise (e.g. the constant velocity after
    # the control horizon for k = 2, computed as a difference of ramps) count as duplicates.
    key = np.round(np.column_stack((rows.G, rows.M, rows.lower, rows.upper))[bounded], 12)
    _, first = np.unique(key, axis=0, return_index=True)
    keep = np.flatnonzero(bounded)[np.sort(first)]
    return InequalityRows(*(readonly(np.ascontiguousarray(f[keep])) for f in rows))
