r"""The cost terms of Sections 3.4–3.5, integrals approximated as in (38).

- :class:`StateTracking`: :math:`\int \|W(q^{(d)}(t) - r)\|^2 dt \approx
  \sum_j \Delta\tau_j \|W(q^{(d)}(\tau_j) - r)\|^2`, any derivative d < k;
- :class:`JointRangeAvailability`: (41), the case d = 0 with r = q̄ (mid-range by default);
- :class:`InputEffort`: :math:`\lambda\int u^2 dt \approx \lambda\, u^T\overline{\Delta t}\,u`,
  the second term of (38) and (39);
- :class:`MinimumEffort`: (40), every derivative from 1 to k (the paper's sum runs over d; its
  integrand reads :math:`q^{(k)}`, a typo for :math:`q^{(d)}`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..limits.bounds import JointBounds
from ..model import PredictionModel, stack_free_response
from ..validation import FloatArray, as_float_array, as_positive_float
from .base import Cost, CostSum, QuadraticCost


def weight_matrix(weight: ArrayLike | None, n: int, name: str = "W") -> FloatArray:
    """W as an (n, n) matrix from None (identity), a scalar, a diagonal (n,) or (n, n).

    Raises:
        InvalidInputError: Another shape, or a value that is not finite; named ``name``.
    """
    if weight is None:
        return np.eye(n)
    W = as_float_array(name, weight)
    if W.ndim == 0:
        return float(W) * np.eye(n)
    if W.shape == (n,):
        return np.diag(W)
    if W.shape == (n, n):
        return W
    raise InvalidInputError(
        f"{name} must be a scalar or have shape ({n},) or ({n}, {n}), got {W.shape}"
    )


HELD_RANGE = 1e-12
"""A position range narrower than this [rad or m] holds its joint: :func:`range_weights` gives
it weight 0 (it cannot move, and 2 / 1e-300 would overflow the Hessian)."""


def range_weights(bounds: JointBounds, unbounded_range: ArrayLike = 2.0 * np.pi) -> FloatArray:
    r"""The diagonal of W that makes (41) measure each joint in its own range.

    .. math::  W_{ii} = \frac{2}{q_{i,max} - q_{i,min}},

    so that :math:`W(q - \bar q)` is the displacement in half ranges (±1 at the bounds when
    q̄ is mid-range): a prismatic joint's metres and a revolute joint's radians, a narrow
    joint's and a wide joint's motion, count alike. A joint unbounded on either side
    (a continuous joint, a URDF without limits) has no range: it gets the weight of a range of
    ``unbounded_range`` instead (a full turn, 2π rad, by default: the circle a continuous joint
    lives on; the scenario layer gives 2 m for an unbounded prismatic joint); a held joint (a
    range narrower than :data:`HELD_RANGE`) gets 0.

    Args:
        bounds: The joint bounds (their positions).
        unbounded_range: The range [rad or m] assumed for unbounded joints, scalar or ``(n,)``,
            positive.

    Returns:
        The diagonal ``(n,)``, finite and non-negative [1/rad or 1/m].
    """
    lo, hi = bounds.of(0)
    assumed = np.broadcast_to(as_float_array("unbounded_range", unbounded_range), lo.shape).astype(
        float
    )
    if not (assumed > 0.0).all():
        raise InvalidInputError(f"unbounded_range must be positive, got {unbounded_range!r}")
    with np.errstate(invalid="ignore"):  # inf - inf on a joint unbounded on both sides
        width = np.where(np.isfinite(lo) & np.isfinite(hi), hi - lo, assumed)
    held = width < HELD_RANGE
    return np.where(held, 0.0, 2.0 / np.where(held, 1.0, width))


class StateTracking(Cost):
    r"""Track a constant reference with a derivative of q over the prediction instants.

    Args:
        derivative: d in ``0..k-1``.
        W: Weight, scalar, diagonal ``(n,)`` or matrix ``(n, n)``; default identity.
        reference: r, shape ``(n,)``; default 0.
        weight: Scalar factor.
    """

    def __init__(
        self,
        derivative: int,
        W: ArrayLike | None = None,
        reference: ArrayLike | None = None,
        weight: float = 1.0,
    ) -> None:
        self.derivative = int(derivative)
        self.W = None if W is None else as_float_array("W", W)
        self.reference = (
            None if reference is None else as_float_array("reference", reference, (None,))
        )
        self.weight = as_positive_float("weight", weight, allow_zero=True)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(derivative={self.derivative}, weight={self.weight})"

    def _reference(self, model: PredictionModel, bounds: JointBounds) -> FloatArray:
        if self.reference is None:
            return np.zeros(model.n_joints)
        return self.reference

    def build(self, model: PredictionModel, bounds: JointBounds) -> QuadraticCost:
        """``H = 2 F_dᵀ D F_d``, ``N = [2 F_dᵀ D L_d, 0]``, ``g0 = -2 F_dᵀ D r``."""
        n, d = model.n_joints, self.derivative
        if not 0 <= d < model.order:
            raise InvalidInputError(
                f"{type(self).__name__} derivative must be in 0..{model.order - 1}, got {d}"
            )
        reference = self._reference(model, bounds)
        if reference.shape != (n,):
            raise InvalidInputError(f"reference must have shape ({n},), got {reference.shape}")
        W = weight_matrix(self.W, n)
        # D = Δτ̄ ⊗ WᵀW, (n p, n p), applied by blocks without forming it.
        weights = model.grid.prediction_weights  # (p,)
        WtW = W.T @ W
        F, L = model.F(d), model.L(d)
        p = weights.size
        DF = (weights[:, None, None] * (WtW @ F.reshape(p, n, -1))).reshape(n * p, -1)
        DL = (weights[:, None, None] * (WtW @ L.reshape(p, n, -1))).reshape(n * p, -1)
        scale = 2.0 * self.weight
        H = scale * F.T @ DF
        N = np.hstack((scale * F.T @ DL, np.zeros((model.n_input, n))))
        g0 = -scale * DF.T @ np.tile(reference, p)
        return QuadraticCost(0.5 * (H + H.T), N, g0)


class JointRangeAvailability(StateTracking):
    """Joint-range availability (41): keep q near q̄ (mid-range by default) over the horizon.

    Args:
        W: Weighting matrix of (41); default identity.
        reference: q̄, shape ``(n,)``; default the middle of the position bounds.
        weight: Scalar factor.
    """

    def __init__(
        self, W: ArrayLike | None = None, reference: ArrayLike | None = None, weight: float = 1.0
    ) -> None:
        super().__init__(0, W, reference, weight)

    def __repr__(self) -> str:
        return f"JointRangeAvailability(weight={self.weight})"

    def _reference(self, model: PredictionModel, bounds: JointBounds) -> FloatArray:
        return bounds.mid_range if self.reference is None else self.reference


class InputEffort(Cost):
    r"""λ Σ_i Δt̄_i ‖u_i‖², the control-effort term of (38) and (39): λ ∫ ‖u‖² dt.

    With the k = 3 viable tail the input goes on after :math:`b_c` as the brake's jerk
    :math:`-p^2 \dot q - 2p \ddot q` (:func:`~predik.model.braking_flow`), and the integral
    runs on over it: :math:`λ \int_{b_c}^\infty ‖q^{(3)}‖^2 dt = λ\, x^T P x` with
    :math:`x = (\dot q, \ddot q)(b_c)` per joint and
    :math:`P = \begin{bmatrix} p^3/4 & p^2/2 \\ p^2/2 & 5p/4 \end{bmatrix}` (closed form of the
    integral; the brake's Lyapunov equation). Without it the brake is free, and the plan
    leaves every deceleration to it (docs/design.md, "The viable tail").

    Args:
        weight: λ >= 0 (Table 1: 5·10⁻³); with λ = 0 another term must make the Hessian
            positive definite.
    """

    def __init__(self, weight: float = 1.0) -> None:
        self.weight = as_positive_float("weight", weight, allow_zero=True)

    def __repr__(self) -> str:
        return f"InputEffort(weight={self.weight})"

    def build(self, model: PredictionModel, bounds: JointBounds) -> QuadraticCost:
        """``H = 2 λ (Δt̄ ⊗ I_n)``, plus the brake's ``2 λ F_bᵀ P F_b`` with a k = 3 brake."""
        n = model.n_joints
        H = 2.0 * self.weight * np.diag(np.repeat(model.grid.control_durations, n))
        N = np.zeros((model.n_input, model.n_state + n))
        if model.tail_pole is not None:
            p = model.tail_pole
            P = np.array([[p**3 / 4.0, p**2 / 2.0], [p**2 / 2.0, 5.0 * p / 4.0]])
            b_c = np.array([model.grid.control_horizon])
            # (q̇, q̈)(b_c) of every joint: L ξ0 + F u, rows joint-major within each derivative.
            L_b = np.vstack([stack_free_response(model.at(b_c, d)[0], n) for d in (1, 2)])
            F_b = np.vstack([np.kron(model.at(b_c, d)[1], np.eye(n)) for d in (1, 2)])
            weight = 2.0 * self.weight * np.kron(P, np.eye(n))  # (2n, 2n)
            H = H + F_b.T @ weight @ F_b
            N[:, : model.n_state] = F_b.T @ weight @ L_b
        return QuadraticCost(H, N, np.zeros(model.n_input))


class MinimumEffort(Cost):
    """Minimum effort (40): Σ_{d=1}^{k-1} ∫‖q^(d)‖² + ∫‖u‖²; for k = 1 this is (39).

    Args:
        weight: Scalar factor.
    """

    def __init__(self, weight: float = 1.0) -> None:
        self.weight = as_positive_float("weight", weight, allow_zero=True)

    def __repr__(self) -> str:
        return f"MinimumEffort(weight={self.weight})"

    def build(self, model: PredictionModel, bounds: JointBounds) -> QuadraticCost:
        """Sum of :class:`StateTracking` for d = 1 … k-1 and :class:`InputEffort`."""
        terms: tuple[Cost, ...] = (
            *(StateTracking(d, weight=self.weight) for d in range(1, model.order)),
            InputEffort(self.weight),
        )
        return CostSum(terms).build(model, bounds)


def paper_cost(input_weight: float = 5e-3) -> Cost:
    """The cost of the paper's Section 4: (38) with e of (41), W = I, q̄ = mid-range.

    Args:
        input_weight: λ of (38) (Table 1: 5·10⁻³).
    """
    return JointRangeAvailability() + InputEffort(input_weight)
