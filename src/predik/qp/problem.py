r"""The QP of one control cycle, as data that can be inspected, saved and solved.

.. math::

    \min_x \tfrac12 x^T H x + g^T x \quad\text{s.t.}\quad
    A_{eq} x = b_{eq},\; h_{lower} \le G x \le h_{upper},\; lb \le x \le ub.

Equality and inequality rows are stored in one matrix ``A`` (equalities first) with
``lower``/``upper`` bounds, which is what active-set solvers consume; the usual names
(``A_eq``, ``b_eq``, ``G``, ``h_lower``, ``h_upper``) are views into it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from os import PathLike

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array


@dataclass
class QuadraticProgram:
    """A convex QP with equality, two-sided inequality and box constraints.

    Attributes:
        H: Hessian, ``(nv, nv)``, symmetric positive definite.
        g: Linear term, ``(nv,)``.
        A: Constraint rows, ``(n_eq + n_in, nv)``; the first ``n_eq`` rows are equalities.
        lower: Lower bounds of the rows, ``(n_eq + n_in,)`` (equal to ``upper`` on equalities).
        upper: Upper bounds of the rows, ``(n_eq + n_in,)``.
        lb: Lower bounds of x, ``(nv,)``.
        ub: Upper bounds of x, ``(nv,)``.
        n_eq: Number of equality rows.
        soft: Rows that a solver may relax if the problem is infeasible, ``(n_eq + n_in,)``.
    """

    H: FloatArray
    g: FloatArray
    A: FloatArray
    lower: FloatArray
    upper: FloatArray
    lb: FloatArray
    ub: FloatArray
    n_eq: int
    soft: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def __post_init__(self) -> None:
        if self.soft.size == 0 and self.A.shape[0] > 0:
            self.soft = np.zeros(self.A.shape[0], dtype=bool)

    @classmethod
    def from_matrices(
        cls,
        H: ArrayLike,
        g: ArrayLike,
        A_eq: ArrayLike | None = None,
        b_eq: ArrayLike | None = None,
        G: ArrayLike | None = None,
        h_lower: ArrayLike | None = None,
        h_upper: ArrayLike | None = None,
        lb: ArrayLike | None = None,
        ub: ArrayLike | None = None,
    ) -> QuadraticProgram:
        """Build and validate a QP from the usual blocks (copies every array).

        Missing blocks mean "no such constraint"; a missing side of ``G`` is infinite.
        """
        Hm = as_float_array("H", H, (None, None))
        nv = Hm.shape[0]
        if Hm.shape != (nv, nv):
            raise InvalidInputError(f"H must be square, got shape {Hm.shape}")
        if not np.allclose(Hm, Hm.T, atol=1e-10 * max(1.0, np.abs(Hm).max())):
            raise InvalidInputError("H must be symmetric")
        gv = as_float_array("g", g, (nv,))
        Ae = np.zeros((0, nv)) if A_eq is None else as_float_array("A_eq", A_eq, (None, nv))
        be = np.zeros(0) if b_eq is None else as_float_array("b_eq", b_eq, (Ae.shape[0],))
        Gm = np.zeros((0, nv)) if G is None else as_float_array("G", G, (None, nv))
        r = Gm.shape[0]
        hl = (
            np.full(r, -np.inf)
            if h_lower is None
            else as_float_array("h_lower", h_lower, (r,), allow_inf=True)
        )
        hu = (
            np.full(r, np.inf)
            if h_upper is None
            else as_float_array("h_upper", h_upper, (r,), allow_inf=True)
        )
        lbv = (
            np.full(nv, -np.inf) if lb is None else as_float_array("lb", lb, (nv,), allow_inf=True)
        )
        ubv = np.full(nv, np.inf) if ub is None else as_float_array("ub", ub, (nv,), allow_inf=True)
        for name, lo, hi in (("h_lower", hl, hu), ("lb", lbv, ubv)):
            if (lo > hi).any():
                i = int(np.argmax(lo > hi))
                raise InvalidInputError(f"{name}[{i}] = {lo[i]} exceeds its upper bound {hi[i]}")
        return cls(
            Hm,
            gv,
            np.vstack((Ae, Gm)),
            np.concatenate((be, hl)),
            np.concatenate((be, hu)),
            lbv,
            ubv,
            int(Ae.shape[0]),
        )

    @property
    def n_variables(self) -> int:
        """Number of variables nv."""
        return int(self.H.shape[0])

    @property
    def n_inequalities(self) -> int:
        """Number of two-sided inequality rows (the box on x not included)."""
        return int(self.A.shape[0] - self.n_eq)

    @property
    def A_eq(self) -> FloatArray:
        """Equality rows, ``(n_eq, nv)``."""
        return self.A[: self.n_eq]

    @property
    def b_eq(self) -> FloatArray:
        """Equality right-hand side, ``(n_eq,)``."""
        return self.upper[: self.n_eq]

    @property
    def G(self) -> FloatArray:
        """Inequality rows, ``(n_in, nv)``."""
        return self.A[self.n_eq :]

    @property
    def h_lower(self) -> FloatArray:
        """Lower bounds of the inequality rows, ``(n_in,)``."""
        return self.lower[self.n_eq :]

    @property
    def h_upper(self) -> FloatArray:
        """Upper bounds of the inequality rows, ``(n_in,)``."""
        return self.upper[self.n_eq :]

    def objective(self, x: ArrayLike) -> float:
        """½ xᵀ H x + gᵀ x."""
        v = np.asarray(x, dtype=float)
        return float(0.5 * v @ self.H @ v + self.g @ v)

    def violations(self, x: ArrayLike) -> dict[str, float]:
        """Largest violation of each kind of constraint at x (0 where all hold)."""
        v = np.asarray(x, dtype=float)
        rows = self.A @ v
        eq = rows[: self.n_eq] - self.upper[: self.n_eq]
        ineq = np.maximum(
            self.lower[self.n_eq :] - rows[self.n_eq :], rows[self.n_eq :] - self.upper[self.n_eq :]
        )
        box = np.maximum(self.lb - v, v - self.ub)
        hard = ~self.soft[self.n_eq :]

        def top(values: FloatArray) -> float:
            return float(max(0.0, values.max())) if values.size else 0.0

        return {
            "equality": float(np.abs(eq).max()) if eq.size else 0.0,
            "inequality_hard": top(ineq[hard]),
            "inequality_soft": top(ineq[~hard]),
            "bounds": top(box),
        }

    def one_sided(self) -> tuple[FloatArray, FloatArray]:
        """Inequalities as ``G1 x <= h1`` (finite sides only), for solvers that want that."""
        G, lo, hi = self.G, self.h_lower, self.h_upper
        upper_rows, lower_rows = np.isfinite(hi), np.isfinite(lo)
        return (
            np.vstack((G[upper_rows], -G[lower_rows])),
            np.concatenate((hi[upper_rows], -lo[lower_rows])),
        )

    def copy(self) -> QuadraticProgram:
        """Deep copy (the controller reuses its buffers from cycle to cycle)."""
        return QuadraticProgram(
            self.H.copy(),
            self.g.copy(),
            self.A.copy(),
            self.lower.copy(),
            self.upper.copy(),
            self.lb.copy(),
            self.ub.copy(),
            self.n_eq,
            self.soft.copy(),
        )

    def save(self, path: str | PathLike[str]) -> None:
        """Write the QP to a ``.npz`` file (reload with :meth:`load`)."""
        np.savez(
            path,
            H=self.H,
            g=self.g,
            A=self.A,
            lower=self.lower,
            upper=self.upper,
            lb=self.lb,
            ub=self.ub,
            n_eq=self.n_eq,
            soft=self.soft,
        )

    @classmethod
    def load(cls, path: str | PathLike[str]) -> QuadraticProgram:
        """Read a QP written by :meth:`save`."""
        with np.load(path) as data:
            return cls(
                data["H"],
                data["g"],
                data["A"],
                data["lower"],
                data["upper"],
                data["lb"],
                data["ub"],
                int(data["n_eq"]),
                data["soft"].astype(bool),
            )
