r"""The k-th order integrator model of the joints and its prediction matrices (eqs. 5–29).

Every joint is a chain of k integrators, :math:`q_i(s) = u_i(s)/s^k` (5), with state
:math:`\xi_i = [q_i, \dot q_i, …, q_i^{(k-1)}]` (6) and input :math:`u_i = q_i^{(k)}`.
For the chain, :math:`e^{\tilde A\tau}` is the upper-triangular matrix of
:math:`\tau^{j}/j!`, and with the staircase input of Section 3.1 the d-th derivative has the
closed form

.. math::

    q^{(d)}(\tau) = \sum_{r=d}^{k-1} \frac{\tau^{r-d}}{(r-d)!}\,\xi_r
        + \sum_{i=1}^{c} u_i\,\frac{(\tau-b_{i-1})_+^{k-d} - (\tau-b_i)_+^{k-d}}{(k-d)!},

which is eqs. (18)–(23) evaluated exactly (no matrix exponential). With the ``"hold"`` tail the
last step never ends, so its second term is dropped. With the ``"viable"`` tail at k = 3 and a
``tail_pole`` p, the joints are predicted to brake after the control horizon, under
:math:`q^{(3)} = -p^2 \dot q - 2 p \ddot q` (:func:`braking_flow`; docs/design.md, "The
viable tail"). For ``d = k`` the input itself is returned,
as a left limit: at a step end :math:`b_i` the value is :math:`u_i` (docs/design.md,
"Task instants").

Orderings follow the paper: ξ is joint-major (15); the stacked input
:math:`u_{(\bar t)} = [u(b_1); …; u(b_c)]` and the predictions
:math:`\hat q^{(d)} = [q^{(d)}(\tau_1); …; q^{(d)}(\tau_p)]` are time-major (29). So
:math:`F_d = F^{\mathrm{joint}}_d \otimes I_n`, and :math:`L_d` is the joint-major rearrangement of
:math:`L^{\mathrm{joint}}_d \otimes I_n`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import factorial

import numpy as np
from numpy.typing import ArrayLike

from .exceptions import InvalidInputError
from .timegrid import Tail, TimeGrid
from .validation import FloatArray, as_float_array, as_order, readonly


def joint_response(
    order: int,
    derivative: int,
    times: FloatArray,
    control_ends: FloatArray,
    tail: Tail,
    tail_pole: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Prediction matrices of one joint: ``q^(d)(times) = L ξ_joint + F u_joint``.

    Args:
        order: Integrator order k.
        derivative: Derivative d, ``0 <= d <= k``.
        times: Instants relative to t0 [s], shape ``(p,)``, non-negative.
        control_ends: Step ends ``b_1 … b_c`` [s], shape ``(c,)``.
        tail: ``"zero"``, ``"hold"`` or ``"viable"`` (zero input after ``b_c``, unless k = 3
            and ``tail_pole`` is given: then the brake of :func:`braking_flow`).
        tail_pole: The brake's pole p > 0 [1/s] (``"viable"``, k = 3 only).

    Returns:
        ``(L, F)`` with shapes ``(p, k)`` and ``(p, c)``.
    """
    if tail == "viable" and order == 3 and tail_pole is not None:
        return _braked_response(derivative, times, control_ends, tail_pole)
    k, d = order, derivative
    if not 0 <= d <= k:
        raise InvalidInputError(f"derivative must be in 0..{k}, got {d}")
    tau = times[:, None]  # (p, 1)
    # Free response: row of C A^d e^{Aτ} for one joint, (p, k)
    powers = np.arange(k) - d  # exponent of τ for state entry r
    L = np.where(
        powers >= 0,
        tau ** np.maximum(powers, 0) / np.array([factorial(max(int(e), 0)) for e in powers]),
        0.0,
    )
    starts = np.concatenate(([0.0], control_ends[:-1]))  # b_{i-1}, (c,)
    m = k - d
    if m == 0:
        # The input itself, as a left limit: u_i on (b_{i-1}, b_i].
        after_start = (tau > starts).astype(float)
        after_end = (tau > control_ends).astype(float)
    else:
        after_start = np.maximum(tau - starts, 0.0) ** m / factorial(m)
        after_end = np.maximum(tau - control_ends, 0.0) ** m / factorial(m)
    if tail == "hold":
        after_end[:, -1] = 0.0
    F = after_start - after_end  # (p, c)
    return L, F


def braking_flow(pole: FloatArray, after: FloatArray) -> FloatArray:
    r"""The k = 3 brake's motion as a linear map of the state it starts from.

    Under :math:`q^{(3)} = -p^2 \dot q - 2 p \ddot q` (critically damped) from
    :math:`(q, \dot q, \ddot q)`, with :math:`s = e^{-pt}`:

    .. math::

        \dot q(t) &= s\,(\dot q + (\ddot q + p \dot q)\,t), \qquad
        \ddot q(t) = s\,(\ddot q - p(\ddot q + p \dot q)\,t),\\
        q(t) &= q + \dot q\,\frac{1 - s}{p} + (\ddot q + p\dot q)\,\frac{1 - s(1 + pt)}{p^2},
        \qquad q(\infty) = q + \frac{2 \dot q}{p} + \frac{\ddot q}{p^2}.

    Args:
        pole: p > 0 per joint [1/s], ``(n,)``.
        after: t ≥ 0 since the brake began, per instant and joint [s], ``(m, n)``; ``inf``
            for rest.

    Returns:
        ``(m, 4, 3, n)``: entry ``[i, d, r, j]`` maps state entry r (q, q̇, q̈) of joint j to its
        d-th derivative (q, q̇, q̈, jerk) at ``after[i, j]``.
    """
    p, t = pole, after
    at_rest = np.isinf(t)
    pt = np.where(at_rest, 0.0, p * t)
    s = np.where(at_rest, 0.0, np.exp(-pt))
    one, zero = np.ones_like(s), np.zeros_like(s)
    t_finite = np.where(at_rest, 0.0, t)
    drift = (1.0 - s * (1.0 + pt)) / p  # the velocity-coupled part of q(t), times p
    response = np.array(
        [
            [one, (1.0 - s) / p + drift, drift / p],
            [zero, s * (1.0 + pt), s * t_finite],
            [zero, -(p**2) * s * t_finite, s * (1.0 - pt)],
            [zero, -(p**2) * s * (1.0 - pt), -p * s * (2.0 - pt)],
        ]
    )  # (4, 3, m, n)
    return np.moveaxis(response, 2, 0)


def _braked_response(
    derivative: int, times: FloatArray, control_ends: FloatArray, pole: float
) -> tuple[FloatArray, FloatArray]:
    """:func:`joint_response` for k = 3 with the brake after ``b_c``.

    Up to ``b_c`` the staircase's closed form, after it :func:`braking_flow` of the state at
    ``b_c``.
    """
    L, F = joint_response(3, derivative, times, control_ends, "zero")
    b_c = control_ends[-1]
    after = times > b_c * (1.0 + 1e-12)
    if after.any():
        start = [joint_response(3, r, np.array([b_c]), control_ends, "zero") for r in range(3)]
        flow = braking_flow(np.array([pole]), (times[after] - b_c)[:, None])[:, derivative, :, 0]
        L[after] = flow @ np.vstack([L_r for L_r, _ in start])  # (m, 3) @ (3, k)
        F[after] = flow @ np.vstack([F_r for _, F_r in start])  # (m, 3) @ (3, c)
    return L, F


def stack_free_response(L_joint: FloatArray, n_joints: int) -> FloatArray:
    """Whole-arm L from one joint's: time-major rows, joint-major ξ columns, (p n, n k)."""
    p, k = L_joint.shape
    eye = np.eye(n_joints)
    return np.einsum("jr,il->jilr", L_joint, eye).reshape(p * n_joints, n_joints * k)


@dataclass(frozen=True)
class PredictionModel:
    r"""Prediction matrices :math:`L_d, F_d` of (29) for an n-joint arm, built once.

    ``predict`` and the ``L``/``F`` matrices agree:
    ``q_hat_d == L(d) @ xi0 + F(d) @ u`` (vectors) ``== predict(xi0, u, d).ravel()``.

    Attributes:
        order: Integrator order k (1 velocity, 2 acceleration, 3 jerk control).
        n_joints: Number n of joints.
        grid: The control and prediction instants.
        tail_pole: With the grid's ``"viable"`` tail at k = 3, the pole p [1/s] of the brake
            predicted after ``b_c`` (:func:`braking_flow`); None: zero input after ``b_c``.
    """

    order: int
    n_joints: int
    grid: TimeGrid
    tail_pole: float | None = None
    _joint: dict[int, tuple[FloatArray, FloatArray]] = field(init=False, repr=False)
    _dense: dict[int, tuple[FloatArray, FloatArray]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        order = as_order(self.order)
        if isinstance(self.n_joints, bool) or not isinstance(self.n_joints, int | np.integer):
            raise InvalidInputError(f"n_joints must be an integer, got {self.n_joints!r}")
        if self.n_joints < 1:
            raise InvalidInputError(f"n_joints must be >= 1, got {self.n_joints}")
        if not isinstance(self.grid, TimeGrid):
            raise InvalidInputError(f"grid must be a TimeGrid, got {type(self.grid).__name__}")
        if self.tail_pole is not None:
            pole = float(self.tail_pole) if isinstance(self.tail_pole, int | float) else np.nan
            if isinstance(self.tail_pole, bool) or not (np.isfinite(pole) and pole > 0.0):
                raise InvalidInputError(
                    f"tail_pole must be a positive number [1/s] or None, got {self.tail_pole!r}"
                )
            object.__setattr__(self, "tail_pole", pole)
        object.__setattr__(self, "order", order)
        object.__setattr__(self, "n_joints", int(self.n_joints))
        joint: dict[int, tuple[FloatArray, FloatArray]] = {}
        dense: dict[int, tuple[FloatArray, FloatArray]] = {}
        for d in range(order + 1):
            L_j, F_j = joint_response(
                order,
                d,
                self.grid.prediction_times,
                self.grid.control_ends,
                self.grid.tail,
                self.tail_pole,
            )
            joint[d] = (readonly(L_j), readonly(F_j))
            dense[d] = (
                readonly(stack_free_response(L_j, self.n_joints)),  # (n p, n k)
                readonly(np.kron(F_j, np.eye(self.n_joints))),  # (n p, n c)
            )
        object.__setattr__(self, "_joint", joint)
        object.__setattr__(self, "_dense", dense)

    @property
    def n_state(self) -> int:
        """Size n k of the whole-arm state ξ."""
        return self.n_joints * self.order

    @property
    def n_input(self) -> int:
        r"""Size n c of the stacked input :math:`u_{(\bar t)}`."""
        return self.n_joints * self.grid.n_control

    def L(self, derivative: int) -> FloatArray:
        """Free-response matrix :math:`L_d` of (29), read-only, shape ``(n p, n k)``."""
        return self._dense[self._check_derivative(derivative)][0]

    def F(self, derivative: int) -> FloatArray:
        """Forced-response matrix :math:`F_d` of (29), read-only, shape ``(n p, n c)``."""
        return self._dense[self._check_derivative(derivative)][1]

    def joint_matrices(self, derivative: int) -> tuple[FloatArray, FloatArray]:
        """One joint's ``(L, F)`` at the prediction instants, shapes ``(p, k)`` and ``(p, c)``."""
        return self._joint[self._check_derivative(derivative)]

    def at(self, times: ArrayLike, derivative: int) -> tuple[FloatArray, FloatArray]:
        """One joint's ``(L, F)`` at arbitrary instants ``times`` [s] relative to t0.

        Used for the control instants of the task constraint (33) (``F_1c``, ``L_1c``) and for
        reading the previous cycle's prediction one sample later.
        """
        instants = as_float_array("times", times, (None,))
        if (instants < 0.0).any():
            raise InvalidInputError(f"times must be non-negative, got {instants.min()}")
        return joint_response(
            self.order,
            self._check_derivative(derivative),
            instants,
            self.grid.control_ends,
            self.grid.tail,
            self.tail_pole,
        )

    def predict(self, xi0: ArrayLike, u: ArrayLike, derivative: int) -> FloatArray:
        """Predicted :math:`q^{(d)}` at the prediction instants, shape ``(p, n)``.

        Args:
            xi0: Joint-major state ξ0, shape ``(n k,)`` (15).
            u: Time-major stacked input, shape ``(n c,)``.
            derivative: d in ``0..k``.
        """
        L_j, F_j = self.joint_matrices(derivative)
        state = self.state_matrix(xi0)
        inputs = as_float_array("u", u, (self.n_input,)).reshape(self.grid.n_control, -1)
        return L_j @ state.T + F_j @ inputs  # (p, n)

    def state_matrix(self, xi0: ArrayLike) -> FloatArray:
        """ξ0 reshaped to ``(n, k)``: row i is ``[q_i, q̇_i, …, q_i^(k-1)]``."""
        return as_float_array("xi0", xi0, (self.n_state,)).reshape(self.n_joints, self.order)

    def _check_derivative(self, derivative: int) -> int:
        if not 0 <= derivative <= self.order:
            raise InvalidInputError(
                f"derivative must be in 0..{self.order} for order {self.order}, got {derivative}"
            )
        return int(derivative)


def zero_order_hold(order: int, duration: float) -> tuple[FloatArray, FloatArray]:
    """Exact one-joint transition over ``duration`` with a constant input.

    Returns ``(E, g)`` with ``ξ(t + h) = E ξ(t) + g u``; ``E = e^{Ã h}`` (upper triangular,
    ``h^j / j!``) and ``g = ∫_0^h e^{Ãγ} dγ B̃ = [h^k/k!, …, h]``. Shapes ``(k, k)``, ``(k,)``.
    """
    k = as_order(order)
    h = float(duration)
    E = np.zeros((k, k))
    for r in range(k):
        for c in range(r, k):
            E[r, c] = h ** (c - r) / factorial(c - r)
    g = np.array([h ** (k - r) / factorial(k - r) for r in range(k)])
    return E, g
