r"""Quadratic costs over the horizon, affine in the cycle's parameters ``z = [ξ0; u_prev]``.

A cost builds once into

.. math::  \eta(u) = \tfrac12 u^T H u + (g_0 + N z)^T u + \text{const},

so that only ``N @ z`` is computed per cycle. Costs add: ``JointRangeAvailability() +
InputEffort(5e-3)`` is the paper's (38) with (41).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from ..limits.bounds import JointBounds
from ..model import PredictionModel
from ..validation import FloatArray


class QuadraticCost(NamedTuple):
    """``½ uᵀ H u + (g0 + N z)ᵀ u``.

    Attributes:
        H: Hessian, shape ``(n c, n c)``, symmetric positive semi-definite.
        N: Parameter gradient, shape ``(n c, n k + n)``.
        g0: Constant gradient, shape ``(n c,)``.
    """

    H: FloatArray
    N: FloatArray
    g0: FloatArray

    def __add__(self, other: object) -> QuadraticCost:  # type: ignore[override,unused-ignore]
        if not isinstance(other, QuadraticCost):
            return NotImplemented
        return QuadraticCost(self.H + other.H, self.N + other.N, self.g0 + other.g0)


class Cost(ABC):
    """A term of the objective. Subclasses implement :meth:`build`."""

    @abstractmethod
    def build(self, model: PredictionModel, bounds: JointBounds) -> QuadraticCost:
        """Matrices of the cost for this model and these bounds."""

    def __add__(self, other: Cost) -> Cost:
        return CostSum((self, other))


class CostSum(Cost):
    """Sum of costs."""

    def __init__(self, terms: tuple[Cost, ...]) -> None:
        flat: list[Cost] = []
        for term in terms:
            flat.extend(term.terms if isinstance(term, CostSum) else (term,))
        self.terms: tuple[Cost, ...] = tuple(flat)

    def __repr__(self) -> str:
        return " + ".join(repr(t) for t in self.terms)

    def build(self, model: PredictionModel, bounds: JointBounds) -> QuadraticCost:
        """Sum of the terms' matrices."""
        built = [term.build(model, bounds) for term in self.terms]
        total = built[0]
        for item in built[1:]:
            total = total + item
        return total


def zero_cost(model: PredictionModel) -> QuadraticCost:
    """The zero cost of the right shapes."""
    nv = model.n_input
    return QuadraticCost(
        np.zeros((nv, nv)), np.zeros((nv, model.n_state + model.n_joints)), np.zeros(nv)
    )
