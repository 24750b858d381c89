r"""Purely local redundancy resolution: the QPs (3) and (4) of the paper, one sample ahead.

At each cycle the command u (q̇ for k = 1, q̈ for k = 2) held over the next sample solves

.. math::

    \min_u \|u - u_0(\xi)\|^2
    \quad\text{s.t.}\quad J(q)\,u = r, \quad u_{lo}(\xi) \le u \le u_{hi}(\xi),

the paper's :math:`\tfrac12 e(u)^T e(u)` with the linear :math:`e(u) = u - u_0`: the task part
of u has the least norm (the effort term of (38)) and its null-space part is the attraction
:math:`u_0` toward q̄,

- k = 1: :math:`u_0 = -K_p (q - \bar q)`;
- k = 2: :math:`u_0 = -K_p (q - \bar q) - K_d \dot q`.

**The predictive controller's objective at the same strength.** The gains are derived from the
objective (38) with (41) that the predictive controller minimises, with the same W, q̄ and λ
(:class:`~predik.controllers.tuning.Tuning`): :math:`u_0` is the optimal feedback of
:math:`\int \|W(q - \bar q)\|^2 + \lambda \|u\|^2 dt` for the k-th order integrator without task
or bounds (the infinite-horizon LQR, which the predictive controller's horizon approaches once
it is several time constants long). With :math:`S = (W^T W)^{1/2}`, the continuous-time
algebraic Riccati equation gives

- k = 1: :math:`K_p = S / \sqrt\lambda`, a first-order attraction with time constant
  :math:`\sqrt\lambda` (71 ms for the paper's λ = 5·10⁻³, W = I);
- k = 2: :math:`K_p = S / \sqrt\lambda`, :math:`K_d = (2 K_p)^{1/2}`: a damping ratio of
  :math:`1/\sqrt2` at the natural frequency :math:`\lambda^{-1/4}` (3.8 rad/s).

The one-step form :math:`\|W(q(t+T) - \bar q)\|^2 + \lambda\|u\|^2` is not used: it weighs the
joint-range term :math:`T^2/\lambda` (k = 1) or :math:`T^4/(4\lambda)` (k = 2) of the effort
term, 2·10⁻⁴ and 5·10⁻¹¹ with the paper's numbers, so that it resolves the redundancy by least
norm and never pursues the joint range (docs/design.md, "Local baselines"). ``range_gain`` and
``range_damping`` override K_p and K_d (``[options.local-qp]`` in scenario files).

The task row r is

- k = 1, (3) with CLIK: :math:`r = \dot x_d(t + T/2) + K e(t)`;
- k = 2, (4) with CLIK: :math:`r = \ddot x_d(t + T/2) - \dot J\dot q + K_d \dot e + K_p e`, with
  :math:`\dot e = \dot x_d(t) - J\dot q`, task gains :math:`K^2` and :math:`2K`: a critically
  damped error with a double pole at -K, the bandwidth of the predictive controller's CLIK
  (K = 100 s⁻¹ by default), so that both controllers get the same feedback.

The feed-forward is read at the middle of the sample, where a zero-order-hold command matches the
reference's average over the sample to second order.

The joint bounds become one-step bounds on u (Flacco et al. 2012):

- k = 1: position reachable in one step, :math:`(Q_{min} - q)/T \le u \le (Q_{max} - q)/T`; the
  velocity bounds as the box; with ``rate_limit`` the acceleration bounds as
  :math:`\dot q_{prev} + T\ddot Q_{min} \le u \le \dot q_{prev} + T\ddot Q_{max}` together with the
  braking-distance velocity bound below;
- k = 2: position reachable in one step,
  :math:`2(Q_{min} - q - T\dot q)/T^2 \le u \le 2(Q_{max} - q - T\dot q)/T^2`; velocity, with the
  braking distance, :math:`(V_{lo} - \dot q)/T \le u \le (V_{hi} - \dot q)/T` where
  :math:`V_{hi} = \min(\dot Q_{max}, \sqrt{2|\ddot Q_{min}|(Q_{max} - q)})` (the joint can
  still stop before its upper limit) and symmetrically :math:`V_{lo}`; the acceleration bounds
  as the box.

**Obstacles** (``LocalQPConfig(collision=...)``, a scenario's
:class:`~predik.collision.avoidance.CollisionAvoidance`): the one-step distance constraint of
differential IK (Drake's DiffIK, mink's ``CollisionAvoidanceLimit``), predik's distance rows
(:mod:`predik.cycle.distance`) one sample ahead instead of over the horizon. At each cycle the
scene's pairs are evaluated at the measured q and at the time t + T where the next sample
lands (moving obstacles), and the ``distance_rows`` nearest pairs get, with the same margin and
the same linearisation :math:`d(q(t+T)) \approx d(q) + \nabla d(q)^T (q(t+T) - q)`,

- k = 1: :math:`d + T\,\nabla d^T u \ge d_{margin}`, i.e.
  :math:`\nabla d^T u \ge (d_{margin} - d)/T`;
- k = 2: :math:`d + \nabla d^T (T\dot q + \tfrac{T^2}{2} u) \ge d_{margin}`, i.e.
  :math:`\nabla d^T u \ge 2(d_{margin} - d - T\,\nabla d^T\dot q)/T^2`, and the braking row
  below (at k = 1 too with ``rate_limit``, where u is the velocity of the next sample and the
  row reads :math:`\nabla d^T u \ge -\sqrt{2 a_n (d - d_{margin})^+}`, as the joints' braking
  speeds :math:`V_{lo}, V_{hi}` bound u there; without the reachability clamp of the joints'
  rows: an unreachable braking row makes the cycle a :attr:`Level.SOFT_STATE` one).

*Why this form.* The velocity damper of Faverjon and Tournassoud / Kanoun et al.,
:math:`\dot d \ge -\xi (d - d_s)/(d_i - d_s)`, is what mink implements as
:math:`\nabla d^T \dot q \ge -\gamma (d - d_{margin})/T` (its default γ = 0.85); at k = 1 the
position form above is that damper with γ = 1 and no influence distance, the one that lets a
pair close its whole gap to the margin in one sample and no more. It has no gain of its own to
tune, so the comparison with the predictive controller's rows changes only what differs: one
sample ahead instead of the horizon.

*Braking* (k = 2, and k = 1 with ``rate_limit``). One sample ahead, the position row lets a
pair arrive at the margin at any speed, and the acceleration box may then not stop it in the
next sample (the issue's "a one-step velocity damper knows nothing of the acceleration it will
take to stop"). As for the joint limits (the braking velocity :math:`V_{hi}` above), the
distance's rate at the next sample is held to the speed from which the pair can still stop
before the margin:

.. math::

    \nabla d^T (\dot q + T u) \ge -\sqrt{2\,a_n\,(d - d_{margin})^+},

where d plays the role of the distance to the limit and :math:`a_n` that of
:math:`|\ddot Q_{min}|`: the rate :math:`\ddot d = \nabla d^T \ddot q` at which the pair can be
slowed. The task equality is hard, so the pair is slowed by a motion of the task's null space:
along :math:`v = N\nabla d`, :math:`N = I - J^+ J` (the direction of the null space that
changes d fastest), scaled to the acceleration box, :math:`\ddot q = \alpha v` with
:math:`\alpha = \min_i \{\ddot Q_{max,i}/v_i : v_i > 0;\ \ddot Q_{min,i}/v_i : v_i < 0\}`,

.. math::  a_n = \alpha\,\nabla d^T N \nabla d = \alpha \|v\|^2

(:func:`null_space_deceleration`). The first choice that comes to mind, the largest
:math:`\nabla d^T\ddot q` of the box, :math:`\sum_i |\partial_i d|\,\ddot Q_{max,i}`, counts
every joint's whole acceleration, most of which would move the end effector off its path:
on ``planar4-obstacle`` at k = 2 its row never binds (the run is that of the position rows
alone, link 2 down to 1.68 cm from the disc, 3.2 mm inside the margin), where the
null-space rate keeps it to 1.98 cm (measured; tests/test_local_collision.py). Like the
joint-limit bound it still neglects what the task itself takes of the box, the change of ∇d
along the way and the obstacles' own speed: a necessary condition for stopping, not a
sufficient one. A pair the null space cannot move (:math:`v = 0`) has :math:`a_n = 0`: it
may not approach at all, and the ladder relaxes the row if the task must push it closer.

The distance rows are state-derived rows like the one-step bounds: soft at
:attr:`Level.SOFT_STATE`. A pair beyond the scene's reach (distance ``inf``) leaves its rows
unbounded (a row the solver ignores), so the QP keeps its size from cycle to cycle.

Fallback (as the predictive controller, never a crash): the shared ladder of
:mod:`predik.cycle.ladder` without task scaling. If the hard QP is infeasible the
state-derived rows (position, velocity, braking) become soft and the box on u stays hard
(:attr:`Level.SOFT_STATE`); if that fails too, the task equality becomes a penalty
(:attr:`Level.TASK_RELAXED`), first with the rows hard, then with every row soft and no task;
if every solve fails the braking command is sent (:attr:`Level.FAULT`). Each cycle's level is
reported in :class:`StepResult`.

**Per cycle.** :meth:`LocalQPController.build` is the plain version of the cycle's QP: the task's
public (validated) methods, :func:`one_step_bounds` and
:meth:`~predik.qp.problem.QuadraticProgram.from_matrices`. :meth:`~LocalQPController.step`
writes the same QP in place with :class:`LocalQPWorkspace` (tested against ``build()`` to 1e-12
over whole closed-loop runs), as the predictive controller's
:class:`~predik.cycle.workspace.CycleWorkspace` does: the per-cycle cost of the baseline is then
its kinematics and its QP, not Python overhead, so that cycle times compare like with like.
``LocalQPConfig(workspace=False)`` runs ``build()`` every cycle instead.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..collision.avoidance import CollisionAvoidance
from ..collision.scene import Distances
from ..costs.terms import weight_matrix
from ..cycle.ladder import CycleSolution, FallbackLadder, fallback_ladder
from ..exceptions import InvalidInputError, PredikError
from ..limits.bounds import JointBounds
from ..qp.problem import QuadraticProgram
from ..qp.solvers import make_solver
from ..tasks.orientation import OrientationReference
from ..tasks.reference import CartesianReference, SampledReference
from ..tasks.task import Evaluation, Task, check_initial_error
from ..validation import FloatArray, as_float_array, as_order, as_positive_float
from .base import Controller, StepResult, as_initial_state, cycle_time
from .tuning import Tuning


@dataclass(frozen=True)
class LocalQPConfig:
    """Tuning of :class:`LocalQPController`.

    Attributes:
        order: k: 1 for the velocity-level QP (3), 2 for the acceleration-level QP (4).
        sample_time: T [s].
        input_weight: λ of the objective (38) (the scenario's λ, 5·10⁻³ in the paper): with W,
            it sets the attraction gains (module docstring).
        range_weight: W of (41): None (identity), a scalar, a diagonal ``(n,)`` or an
            ``(n, n)`` matrix.
        range_reference: q̄ [rad], ``(n,)``; None: the middle of the position bounds.
        range_gain: K_p of the attraction toward q̄ [1/s for k = 1, 1/s² for k = 2]: None
            (the gain of the predictive objective, :func:`attraction_gains`), a scalar, a
            diagonal ``(n,)`` or an ``(n, n)`` matrix; 0 gives least-norm resolution.
        range_damping: K_d of the attraction [1/s], k = 2 only: None (derived from K_p), a
            scalar, a diagonal ``(n,)`` or an ``(n, n)`` matrix.
        clik_gain: K [1/s]; k = 2 uses K² and 2K. 0 disables the feedback.
        rate_limit: k = 1 only: also bound q̈ through the previous command (and add the
            braking-distance term), which the predictive controller does not do by default.
        solver: QP backend name.
        solver_settings: Options passed to the backend.
        task_penalty: Weight of the task residual when the task must be relaxed (last resort).
        start_tolerance: Largest accepted task error at the initial state.
        workspace: Write each cycle's QP in place (:class:`LocalQPWorkspace`); False builds it
            with :meth:`LocalQPController.build` every cycle (same results, slower).
        collision: Obstacles (and self-collision pairs) and the margin d_margin: the one-step
            distance rows of the module docstring; None: no distance rows (a scenario's
            ``collision``, passed by :func:`~predik.scenarios.baselines.make_local_qp`).
        distance_rows: Pairs that get rows per cycle (the nearest ones; at most the scene's
            pairs): None takes the avoidance's ``pairs_per_instant``. Each pair gets one row
            at k = 1, two (position, braking) at k = 2 and at k = 1 with ``rate_limit``.
    """

    order: int = 1
    sample_time: float = 1e-3
    input_weight: float = 5e-3
    range_weight: ArrayLike | None = None
    range_reference: ArrayLike | None = None
    range_gain: ArrayLike | None = None
    range_damping: ArrayLike | None = None
    clik_gain: float = 100.0
    rate_limit: bool = False
    solver: str = "daqp"
    solver_settings: dict[str, Any] = field(default_factory=dict)
    task_penalty: float = 1e4
    start_tolerance: float = 1e-3
    workspace: bool = True
    collision: CollisionAvoidance | None = None
    distance_rows: int | None = None

    def __post_init__(self) -> None:
        if as_order(self.order) not in (1, 2):
            raise InvalidInputError(
                f"order of the local QP must be 1 (velocity, (3)) or 2 (acceleration, (4)), "
                f"got {self.order!r}"
            )
        as_positive_float("sample_time", self.sample_time)
        as_positive_float("input_weight", self.input_weight)
        as_positive_float("clik_gain", self.clik_gain, allow_zero=True)
        as_positive_float("task_penalty", self.task_penalty)
        as_positive_float("start_tolerance", self.start_tolerance)
        self.tuning  # noqa: B018 - validates W and q̄
        for name in ("range_gain", "range_damping"):
            if getattr(self, name) is not None:
                as_float_array(name, getattr(self, name))
        if self.collision is not None and not isinstance(self.collision, CollisionAvoidance):
            raise InvalidInputError(
                f"collision must be a CollisionAvoidance or None, got "
                f"{type(self.collision).__name__}"
            )
        if self.distance_rows is not None:
            rows = self.distance_rows
            if isinstance(rows, bool) or not isinstance(rows, int | np.integer) or rows < 1:
                raise InvalidInputError(
                    f"distance_rows must be a positive integer (pairs per cycle), got {rows!r}"
                )
            if self.collision is None:
                raise InvalidInputError(
                    f"distance_rows = {rows!r} needs obstacles: give collision (a scenario "
                    f"with [[obstacles]]) or leave distance_rows unset"
                )

    @property
    def distance_pairs(self) -> int:
        """Pairs with distance rows per cycle: 0 without ``collision``."""
        if self.collision is None:
            return 0
        rows = self.distance_rows or self.collision.pairs_per_instant
        return min(int(rows), self.collision.scene.n_pairs)

    @property
    def tuning(self) -> Tuning:
        """The shared settings of this configuration."""
        return Tuning(**{name: getattr(self, name) for name in _SHARED})

    @classmethod
    def from_tuning(cls, tuning: Tuning, **options: Any) -> LocalQPConfig:
        """The local QP of ``tuning``; ``options``: the fields that are not the tuning's."""
        return cls(**{name: getattr(tuning, name) for name in _SHARED}, **options)


# Every field of Tuning is a LocalQPConfig field of the same name and meaning.
_SHARED = tuple(f.name for f in fields(Tuning))


def attraction_gains(
    range_weight: FloatArray, input_weight: float, order: int
) -> tuple[FloatArray, FloatArray]:
    r"""K_p and K_d of the optimal feedback of (38) with (41) for k-th order integrators.

    The infinite-horizon LQR of :math:`\int \|W(q - \bar q)\|^2 + \lambda\|u\|^2 dt` with
    :math:`u = q^{(k)}`, without task or bounds: :math:`K_p = S/\sqrt\lambda` with
    :math:`S = (W^T W)^{1/2}`, and for k = 2 :math:`K_d = (2K_p)^{1/2}` (module docstring).

    Args:
        range_weight: W, ``(n, n)``.
        input_weight: λ > 0.
        order: k, 1 or 2.

    Returns:
        ``(K_p, K_d)``, each ``(n, n)``, symmetric positive semi-definite; K_d is zero for
        k = 1.
    """
    K_p = _psd_sqrt(range_weight.T @ range_weight) / np.sqrt(input_weight)
    if order == 1:
        return K_p, np.zeros_like(K_p)
    return K_p, _psd_sqrt(2.0 * K_p)


def _psd_sqrt(matrix: FloatArray) -> FloatArray:
    """The symmetric square root of a symmetric positive semi-definite matrix."""
    values, vectors = np.linalg.eigh(matrix)
    return (vectors * np.sqrt(np.maximum(values, 0.0))) @ vectors.T


def one_step_bounds(
    state: FloatArray,
    bounds: JointBounds,
    order: int,
    sample_time: float,
    previous: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Rows ``lo <= u <= hi`` that keep the joints inside their bounds after one sample.

    Args:
        state: ξ as ``(n, k)`` (columns q, q̇, …).
        bounds: Joint bounds.
        order: k, 1 or 2.
        sample_time: T [s].
        previous: k = 1 with a rate limit: the previous command q̇ [rad/s], shape ``(n,)``;
            ``None`` for no acceleration rows.

    Returns:
        ``(lo, hi)`` of shape ``(r, n)``: r = 1 (position) for k = 1 without ``previous``,
        2 (position, acceleration with braking) with it, 2 (position, velocity with braking)
        for k = 2. Each row pair is ordered (``lo <= hi``) for any state inside the position
        bounds; the box on u itself (velocity for k = 1, acceleration for k = 2) is not
        included. Units: those of u.
    """
    T = sample_time
    q = state[:, 0]
    q_lo, q_hi = bounds.of(0)
    a_lo, a_hi = bounds.of(2)
    room_up = np.maximum(q_hi - q, 0.0)
    room_down = np.maximum(q - q_lo, 0.0)
    # Braking distance: largest speed toward a limit from which the joint can still stop
    # (0·inf, an unbounded joint without deceleration, counts as no limit).
    with np.errstate(invalid="ignore"):
        stop_up = np.nan_to_num(np.sqrt(2.0 * np.abs(a_lo) * room_up), nan=np.inf, posinf=np.inf)
        stop_down = np.nan_to_num(
            np.sqrt(2.0 * np.abs(a_hi) * room_down), nan=np.inf, posinf=np.inf
        )
    v_hi = np.minimum(bounds.of(1)[1], stop_up)
    v_lo = np.maximum(bounds.of(1)[0], -stop_down)
    if order == 1:
        rows_lo = [(q_lo - q) / T]
        rows_hi = [(q_hi - q) / T]
        if previous is not None:
            # The reachable speeds, held to the braking speeds where they allow it: a joint
            # that cannot reach a braking speed within one sample brakes at its bound instead
            # (the row then stays ordered and the acceleration bound holds).
            step_lo, step_hi = previous + T * a_lo, previous + T * a_hi
            rows_lo.append(np.minimum(np.maximum(step_lo, v_lo), step_hi))
            rows_hi.append(np.maximum(np.minimum(step_hi, v_hi), step_lo))
        return np.stack(rows_lo), np.stack(rows_hi)
    qd = state[:, 1]
    free = q + T * qd
    return (
        np.stack((2.0 * (q_lo - free) / T**2, (v_lo - qd) / T)),
        np.stack((2.0 * (q_hi - free) / T**2, (v_hi - qd) / T)),
    )


def one_step_distance_rows(
    distances: Distances,
    state: FloatArray,
    margin: float,
    bounds: JointBounds,
    jacobian: FloatArray,
    order: int,
    sample_time: float,
    pairs: int,
    braking: bool,
) -> tuple[FloatArray, FloatArray]:
    r"""Rows ``D u >= lower`` that keep the nearest pairs ``margin`` apart after one sample.

    The rows of the module docstring ("Obstacles"): for each of the ``pairs`` nearest pairs, a
    position row (k = 1: :math:`\nabla d^T u \ge (d_{margin} - d)/T`; k = 2:
    :math:`\nabla d^T u \ge 2(d_{margin} - d - T\nabla d^T\dot q)/T^2`), and with ``braking``
    a braking row, k = 2: :math:`\nabla d^T u \ge (-\sqrt{2 a_n (d - d_{margin})^+} -
    \nabla d^T\dot q)/T`; k = 1 (u is the velocity of the next sample):
    :math:`\nabla d^T u \ge -\sqrt{2 a_n (d - d_{margin})^+}`; :math:`a_n` of
    :func:`null_space_deceleration`.

    Args:
        distances: The scene's pairs at the measured q and the time t + T.
        state: ξ as ``(n, k)``.
        margin: d_margin [m].
        bounds: Joint bounds (the acceleration box gives :math:`a_n`).
        jacobian: J(q) of the task, ``(m, n)``: the null space of :math:`a_n` (unused
            without ``braking``).
        order: k, 1 or 2.
        sample_time: T [s].
        pairs: Pairs that get rows (at most the scene's): the nearest, ties by pair index.
        braking: Add the braking rows (the controller's choice: at k = 2, and at k = 1 with
            the rate limit).

    Returns:
        ``(D, lower)``, ``(r, n)`` and ``(r,)`` with r = ``pairs``, or 2 ``pairs`` with
        ``braking`` (the position rows, then the braking rows, pair by pair in the same order).
        A pair beyond the scene's reach (distance ``inf``) has a zero row and ``lower = -inf``.
        Units: those of u times m/rad.
    """
    T = sample_time
    nearest = np.argsort(distances.distance, kind="stable")[:pairs]
    d = distances.distance[nearest]
    used = ~np.isposinf(d)  # a NaN stays, for the QP's validation to refuse
    gradient = np.where(used[:, None], distances.gradient[nearest], 0.0)
    d = np.where(used, d, margin)  # a placeholder for unused pairs (their rows are -inf)
    if order == 1:
        position = (margin - d) / T
    else:
        rate = gradient @ state[:, 1]  # ḋ = ∇dᵀ q̇
        position = 2.0 * (margin - d - T * rate) / T**2
    if not braking:
        return gradient, np.where(used, position, -np.inf)
    a_n = null_space_deceleration(gradient, jacobian, *bounds.of(2))
    with np.errstate(invalid="ignore"):
        stop = np.sqrt(2.0 * a_n * np.maximum(d - margin, 0.0))
    stop = np.nan_to_num(stop, nan=np.inf, posinf=np.inf)  # ∞·0: stops in no distance
    slowed = -stop if order == 1 else (-stop - rate) / T
    return (
        np.concatenate((gradient, gradient)),
        np.where(np.concatenate((used, used)), np.concatenate((position, slowed)), -np.inf),
    )


def null_space_deceleration(
    gradient: FloatArray, jacobian: FloatArray, a_lo: FloatArray, a_hi: FloatArray
) -> FloatArray:
    r""":math:`a_n`: how fast each pair's distance can be made to grow by the task's null space.

    :math:`a_n = \alpha \|v\|^2` with :math:`v = (I - J^+J)\nabla d` and α the largest
    step with :math:`\alpha v` inside the acceleration box (module docstring, "Braking"):
    the :math:`\ddot d = \nabla d^T \ddot q` of the acceleration :math:`\alpha v`, which
    leaves the task's acceleration unchanged (:math:`J\alpha v = 0`).

    Args:
        gradient: ∇d per pair, ``(p, n)``.
        jacobian: J of the task, ``(m, n)``.
        a_lo: The acceleration box's lower side [rad/s²], ``(n,)``, non-positive.
        a_hi: Its upper side, ``(n,)``, non-negative.

    Returns:
        :math:`a_n` [m/s²] per pair, ``(p,)``: 0 where v = 0, ``inf`` where v moves only
        joints with an unbounded acceleration.
    """
    n = jacobian.shape[1]
    v = gradient @ (np.eye(n) - np.linalg.pinv(jacobian) @ jacobian)  # (N ∇d)ᵀ, N symmetric
    with np.errstate(divide="ignore", invalid="ignore"):
        steps = np.where(v > 0.0, a_hi / v, np.where(v < 0.0, a_lo / v, np.inf))
        a_n = steps.min(axis=1) * np.einsum("pn,pn->p", v, v)
    return np.nan_to_num(a_n, nan=0.0, posinf=np.inf)  # v = 0: ∞·0, no rate


class LocalQPController(Controller):
    """The local QP (3) (k = 1) or (4) (k = 2), with the fallbacks of the module docstring.

    Args:
        task: The Cartesian task (m rows).
        bounds: Joint bounds.
        config: Tuning; see :class:`LocalQPConfig`.

    Attributes:
        problem: The hard QP of the last cycle (None before the first): with the workspace
            (default) the same object rewritten in place every cycle (``problem.copy()`` keeps
            one), else a new object each cycle.
        workspace: Where the cycles are written (:class:`LocalQPWorkspace`), or None
            (``LocalQPConfig(workspace=False)``: :meth:`build` every cycle).
    """

    name = "local-qp"

    def __init__(self, task: Task, bounds: JointBounds, config: LocalQPConfig | None = None):
        self.config = config or LocalQPConfig()
        self.task = task
        self.bounds = bounds
        self.order = k = self.config.order
        self.sample_time = self.config.sample_time
        n = bounds.n_joints
        tuning = self.config.tuning
        self.range_gain, self.range_damping = self._gains(tuning, n)
        # ‖u − u_0‖²: H = 2 I, g = −2 u_0.
        self._H = 2.0 * np.eye(n)
        self._H.setflags(write=False)
        self._q_bar = tuning.reference(bounds.mid_range)
        self._lb, self._ub = bounds.of(k)
        self._rows = 1 if (k == 1 and not self.config.rate_limit) else 2
        self._G = np.tile(np.eye(n), (self._rows, 1))  # (r n, n)
        self._G.setflags(write=False)
        # Distance rows (before the one-step rows): ``pairs`` per cycle, twice with braking.
        self._pairs = self.config.distance_pairs
        self._distance_braking = k == 2 or self.config.rate_limit
        self._distance_rows = self._pairs * (2 if self._distance_braking else 1)
        solver = make_solver(self.config.solver, self.config.solver_settings)
        self._solver = solver.workspace()
        self.ladder = FallbackLadder(fallback_ladder(self.config.task_penalty), solver)
        self._previous: FloatArray = np.zeros(n)  # k = 1: last velocity command [rad/s]
        self._started = False
        self.problem: QuadraticProgram | None = None
        self.workspace = LocalQPWorkspace(self) if self.config.workspace else None

    def __repr__(self) -> str:
        return f"LocalQPController(order={self.order}, n_joints={self.n_joints})"

    def _gains(self, tuning: Tuning, n: int) -> tuple[FloatArray, FloatArray]:
        """K_p, K_d: the configured ones, or those of the predictive objective."""
        K_p, K_d = attraction_gains(tuning.weight_matrix(n), tuning.input_weight, self.order)
        if self.config.range_gain is not None:
            K_p = weight_matrix(self.config.range_gain, n, "range_gain")
            if self.order == 2 and self.config.range_damping is None:
                K_d = _psd_sqrt(2.0 * _psd_sqrt(K_p.T @ K_p))
        if self.config.range_damping is not None:
            K_d = weight_matrix(self.config.range_damping, n, "range_damping")
        return K_p, K_d if self.order == 2 else np.zeros_like(K_p)

    def attraction(self, state: FloatArray) -> FloatArray:
        """u_0 of the module docstring at the state ξ ``(n, k)``, in the units of u."""
        u_0 = -self.range_gain @ (state[:, 0] - self._q_bar)
        if self.order == 2:
            u_0 -= self.range_damping @ state[:, 1]
        return u_0

    def qp_size(self) -> dict[str, int]:
        """Variables n, equalities m, inequality rows: distance rows and r n one-step rows.

        The box on u is not included.
        """
        return {
            "variables": self.n_joints,
            "equalities": self.task.dim,
            "inequalities": self._distance_rows + self._rows * self.n_joints,
        }

    def reset(self, xi0: ArrayLike, t0: float = 0.0) -> None:
        """Validate ξ0 (bounds, task start) and forget the previous run."""
        t0 = cycle_time(t0, "t0")
        state = as_initial_state(xi0, self.bounds, self.order).reshape(self.n_joints, self.order)
        check_initial_error(self.task, state[:, 0], self.config.start_tolerance, t0)
        self._previous = np.zeros(self.n_joints)  # the arm starts at rest
        self._remember(state)
        self._solver.reset()
        self.ladder.reset()
        self._start(t0)

    def task_row(self, state: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
        """``(J, r)`` of the task equality ``J u = r`` at state ξ ``(n, k)`` and time t.

        Shapes ``(m, n)`` and ``(m,)``; r in m/s (k = 1) or m/s² (k = 2).
        """
        task, K, T = self.task, self.config.clik_gain, self.sample_time
        q = state[:, 0]
        J = task.jacobian(q)
        error = task.error(q, t)
        if self.order == 1:
            return J, task.desired_velocity(t + 0.5 * T) + K * error
        qd = state[:, 1]
        error_rate = task.desired_velocity(t) - J @ qd
        reference = (
            task.desired_acceleration(t + 0.5 * T)
            - task.bias_acceleration(q, qd)
            + 2.0 * K * error_rate
            + K**2 * error
        )
        return J, reference

    def distance_rows(self, state: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
        """``(D, lower)`` of the cycle's distance rows ``D u >= lower`` at ξ ``(n, k)``, time t.

        :func:`one_step_distance_rows` of the scene's pairs at the measured q and the time
        t + T; empty ``(0, n)`` and ``(0,)`` without ``collision``.
        """
        avoidance, T = self.config.collision, self.sample_time
        if avoidance is None:
            return np.zeros((0, self.n_joints)), np.zeros(0)
        found = avoidance.scene.distances(state[:, 0], t + T)
        braking = self._distance_braking
        jacobian = self.task.jacobian(state[:, 0]) if braking else np.zeros((0, self.n_joints))
        return one_step_distance_rows(
            found,
            state,
            avoidance.margin,
            self.bounds,
            jacobian,
            self.order,
            T,
            self._pairs,
            braking,
        )

    def build(self, state: FloatArray, t: float) -> QuadraticProgram:
        """The hard QP of the cycle at time t from the state ξ ``(n, k)``.

        Rows: the task equality, then the distance rows (with ``collision``), then the
        one-step rows.
        """
        J, reference = self.task_row(state, t)
        g = -2.0 * self.attraction(state)
        previous = self._previous if (self.order == 1 and self.config.rate_limit) else None
        lo, hi = one_step_bounds(state, self.bounds, self.order, self.sample_time, previous)
        G, lower, upper = self._G, lo.ravel(), hi.ravel()
        if self._pairs:
            D, distance_lower = self.distance_rows(state, t)
            G = np.vstack((D, G))
            lower = np.concatenate((distance_lower, lower))
            upper = np.concatenate((np.full(distance_lower.size, np.inf), upper))
        return QuadraticProgram.from_matrices(
            self._H, g, J, reference, G, lower, upper, self._lb, self._ub
        )

    def _solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> CycleSolution:
        """The hard QP (warm), then the fallback ladder (module docstring).

        ``changed_rows``: see :meth:`~predik.qp.solvers.SolverWorkspace.solve`.
        """
        return self.ladder.solve(problem, self._solver.solve(problem, changed_rows))

    def step(self, xi: ArrayLike, t: float) -> StepResult:
        """Build and solve the cycle's QP; the command is clipped to the box exactly."""
        start, state = self._begin_cycle(xi, t)
        if state is None:
            return self._fault("state measurement contains NaN or inf", start)
        self._remember(state)  # a failure this cycle brakes from the measurement
        workspace, changed_rows = self.workspace, None
        previous = self._previous if (self.order == 1 and self.config.rate_limit) else None
        try:
            if workspace is not None and workspace.write(state, t, previous):
                problem, changed_rows = workspace.problem, workspace.changed_rows
            else:  # build() also raises the validated error of rows the workspace refused
                problem = self.build(state, t)
        except InvalidInputError as error:  # NaN or inf from the kinematics or the reference
            return self._fault(f"task rows are not finite: {error}", start)
        self.problem = problem
        try:
            solution, level, solves = self._solve(problem, changed_rows)
        except (PredikError, ArithmeticError, RuntimeError, ValueError) as error:
            return self._fault(f"QP solver raised {error!r}", start, solves=1)
        if solution.x is None:
            return self._fault(
                f"QP failed: {solution.status} {solution.raw}",
                start,
                solution.solve_time,
                solution.iterations,
                solves,
            )
        # np.clip's values in two ufunc calls (np.clip goes through Python).
        command = np.maximum(solution.x, self._lb)
        np.minimum(command, self._ub, out=command)
        self._previous = command if self.order == 1 else self._previous
        self._remember(state, command.copy())  # the caller gets ``command``
        total = time.perf_counter() - start
        return StepResult(
            command=command,
            level=level,
            status=solution.status,
            iterations=solution.iterations,
            solves=solves,
            build_time=total - solution.solve_time,
            solve_time=solution.solve_time,
        )

    def _fault(
        self,
        reason: str,
        start: float,
        solve_time: float = 0.0,
        iterations: int = 0,
        solves: int = 0,
    ) -> StepResult:
        """Send the braking command from the last valid state and flag the cycle."""
        result = self._brake(
            reason, start, solve_time=solve_time, iterations=iterations, solves=solves
        )
        self._previous = result.command if self.order == 1 else self._previous
        self._solver.reset()
        return result


class LocalQPWorkspace:
    r"""The cycles of a :class:`LocalQPController` written in place: the fast path of ``step()``.

    It writes the QP of :meth:`LocalQPController.build` (the plain version it is tested against,
    to 1e-12 over whole closed-loop runs) without the validation of constant data and with
    the reference read from tables, as :class:`~predik.cycle.workspace.CycleWorkspace` does for
    the predictive controller:

    - **One QP, allocated once** with the dataclass constructor (no validation: H = 2I, the
      rows G = [I; I] and the box are constant and were checked once). Per cycle only
      :math:`g = 2K_p(q - \bar q)\ (+\,2K_d\dot q)`, the task row ``J u = r`` and the bounds of
      the one-step rows are written, and the warm solver is told that only the m task rows of
      A changed (:attr:`changed_rows`), and the distance rows after them with ``collision``.
    - **Reference tables.** At t = j T exactly (``simulate()`` passes ``t = j * T``), x_d(t) of
      the error comes from tables of the task's
      :meth:`~predik.tasks.task.Task.reference_evaluations` at the samples j T (filled by the
      references' own ``evaluate()``, :func:`_as_evaluated`), through
      :meth:`~predik.tasks.task.Task.cycle_terms_from_samples` (one kinematic pass); the
      feed-forward from a table of the task's own ``desired_velocity`` and
      ``desired_acceleration`` at the instants ``build()`` uses: ẋ_d(t) and, at the middle of
      the sample t + T/2, ẋ_d (k = 1) or ẍ_d (k = 2). Each table is a
      :class:`~predik.tasks.reference.SampledReference` window, evaluated once per 1024 cycles
      and made again when the task's references are replaced.
    - **The one-step bounds** of :func:`one_step_bounds` with both sides of each row as one
      ``(2, n)`` array ``[lower; upper]`` written into the QP's row bounds: the same operations
      on the same values (lower sides negated and back, which is exact); an unbounded joint's
      ``0·∞`` braking term is NaN and ``np.fmin`` reads it as no limit (``np.nan_to_num`` in
      the plain version).
    - The bias J̇q̇ is ``task.bias_acceleration(q, q̇)`` at the measured state, as in ``build()``.
    - **The distance rows** (with ``collision``) of :func:`one_step_distance_rows`, the same
      operations written into their rows of A and their lower sides (the upper sides stay ∞).

    The QP is then the one of ``build()`` to the last bit on the built-in scenarios (the
    fused kinematics of a task may round differently from its ``error`` and ``jacobian``, e.g.
    the scalar log map of :class:`~predik.tasks.pose.PoseTask`). :meth:`write` declines
    (returns False) where it would not write what ``build()`` does: a time off the sample grid,
    a task without reference evaluations, a task whose fused per-cycle methods are not its own
    (a subclass that overrides ``error`` or ``jacobian`` only, e.g. to inject faults), or rows
    that ``build()`` refuses (not finite). The controller then calls ``build()``, which also
    raises the validated error of refused rows.

    Args:
        controller: The controller whose cycles are written (its gains, q̄, H, G and box).

    Attributes:
        problem: The cycle's QP, rewritten by every :meth:`write`.
        changed_rows: m plus the distance rows: the rows of ``problem.A`` that change from
            cycle to cycle (the first ones).
    """

    def __init__(self, controller: LocalQPController) -> None:
        self.task = task = controller.task
        bounds = controller.bounds
        self.order, self.sample_time = controller.order, controller.sample_time
        T, n, m, rows = self.sample_time, bounds.n_joints, task.dim, controller._rows
        distance_rows = controller._distance_rows
        K = controller.config.clik_gain
        self._K, self._2K, self._K2 = K, 2.0 * K, K**2  # the products build() forms
        self._K_p, self._K_d, self._q_bar = (
            controller.range_gain,
            controller.range_damping,
            controller._q_bar,
        )
        n_rows = m + distance_rows + rows * n
        A = np.zeros((n_rows, n))
        A[m + distance_rows :] = controller._G
        # [lower; upper] of every row, so that both sides of a one-step row are one (2, n) view.
        self._sides_buffer = np.zeros((2, n_rows))
        self.problem = QuadraticProgram(
            controller._H.copy(),
            np.zeros(n),
            A,
            self._sides_buffer[0],
            self._sides_buffer[1],
            controller._lb.copy(),
            controller._ub.copy(),
            m,
            np.zeros(n_rows, dtype=bool),
        )
        self.changed_rows = m + distance_rows
        self._A_eq = A[:m]
        self._b_eq, self._b_eq_lower = self._sides_buffer[1, :m], self._sides_buffer[0, :m]
        # Distance rows D u >= lower: D and lower rewritten every cycle, the upper side ∞.
        self._avoidance = controller.config.collision
        self._pairs = controller._pairs
        self._braking_rows = controller._distance_braking
        self._D = A[m : m + distance_rows]
        self._distance_lower = self._sides_buffer[0, m : m + distance_rows]
        self._sides_buffer[1, m : m + distance_rows] = np.inf
        one_step = self._sides_buffer[:, m + distance_rows :].reshape(2, rows, n)  # a view
        self._position_rows = one_step[:, 0]
        self._second_rows = one_step[:, 1] if rows == 2 else None  # rate (k = 1) or velocity
        # Constants of one_step_bounds, (2, n) as [lower side; upper side].
        q_lo, q_hi = bounds.of(0)
        v_lo, v_hi = bounds.of(1)
        a_lo, a_hi = bounds.of(2)
        self._acceleration = (a_lo, a_hi)
        self._limits = np.stack((q_lo, q_hi))
        self._sides = np.array([[-1.0], [1.0]])
        # Room toward the lower limit brakes with a_hi, toward the upper one with a_lo.
        self._braking = np.stack((2.0 * np.abs(a_hi), 2.0 * np.abs(a_lo)))
        self._speed_caps = np.stack((-v_lo, v_hi))
        self._rate_steps = np.stack((T * a_lo, T * a_hi))
        self._steps = np.zeros((2, n))  # q̇_prev + T [a_lo; a_hi]
        # Only an infinite bound can make 0·∞ (NaN) in the braking term: silence it only then.
        self._unbounded = not (np.isfinite(self._braking).all() and np.isfinite(self._limits).all())
        self._room = np.zeros((2, n))
        self._offset = np.zeros(n)  # q − q̄, then q + T q̇
        self._rate = np.zeros(m)  # 2K (ẋ_d − J q̇)
        self._term = np.zeros(m)  # K² e
        self._configurations = np.zeros((2, n))  # [q; q]: the error at q, J at q
        self._zero_steps = np.zeros(1, dtype=np.intp)
        self._fused = _owns_fused_methods(task)
        self._evaluations: tuple[Evaluation, ...] = ()
        self._references: tuple[SampledReference, ...] = ()
        self._feedforward: SampledReference | None = None

    def write(self, state: FloatArray, t: float, previous: FloatArray | None) -> bool:
        """Write the QP of ``build(state, t)`` into :attr:`problem`; False if it declines.

        Args:
            state: ξ as ``(n, k)``, finite.
            t: Time [s], finite.
            previous: k = 1 with a rate limit: the previous command q̇ [rad/s], ``(n,)``; else
                None.

        Returns:
            False (nothing usable written) for a task it cannot serve or rows ``build()``
            refuses (class docstring).
        """
        index = self._sample(t) if self._fused else None
        if index is None:
            return False
        evaluations = self.task.reference_evaluations()
        if not evaluations:
            return False
        if evaluations != self._evaluations:  # first use, or a reference replaced
            T = self.sample_time
            self._evaluations = evaluations
            self._references = tuple(SampledReference(_as_evaluated(e), T) for e in evaluations)
            self._feedforward = SampledReference(self._task_feedforward, T)
        if not self._write_task_row(state, index):
            return False
        self._write_attraction(state)
        if self._pairs and not self._write_distance_rows(state, t):
            return False
        return self._write_one_step_rows(state, previous)

    def _write_task_row(self, state: FloatArray, index: int) -> bool:
        """A_eq = J(q), b_eq = r of :meth:`LocalQPController.task_row` at t = j T.

        Returns False if J or r is not finite.
        """
        task, q = self.task, state[:, 0]
        self._configurations[:] = q
        samples = tuple([table.at(index, self._zero_steps) for table in self._references])
        error, _, J = task.cycle_terms_from_samples(self._configurations, samples)
        assert self._feedforward is not None
        velocity, ahead = self._feedforward.at(index, self._zero_steps)
        feedforward = ahead[0]
        J = J[0]
        b = self._b_eq
        if self.order == 1:  # r = ẋ_d(t + T/2) + K e
            np.multiply(error, self._K, out=b)
            b += feedforward
        else:  # r = ẍ_d(t + T/2) − J̇q̇ + 2K (ẋ_d(t) − J q̇) + K² e
            qd = state[:, 1]
            rate = self._rate
            np.matmul(J, qd, out=rate)
            np.subtract(velocity, rate, out=rate)
            rate *= self._2K
            np.subtract(feedforward, task.bias_acceleration(q, qd), out=b)
            b += rate
            np.multiply(error, self._K2, out=self._term)
            b += self._term
        self._A_eq[:] = J
        self._b_eq_lower[:] = b
        # A NaN or inf anywhere in J or r makes one of the sums non-finite (sums of finite
        # kinematics do not overflow; if one did, build() would accept the rows after all).
        return math.isfinite(np.add.reduce(J, None) + np.add.reduce(b))

    def _sample(self, t: float) -> int | None:
        """The sample j if t = j T exactly (the instants of the tables), else None."""
        T = self.sample_time
        if not 0.0 <= t < 2.0**52 * T:  # the tables index samples by int64
            return None
        index = round(t / T)
        return index if index * T == t else None

    def _task_feedforward(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """ẋ_d(t) and the task row's feed-forward at t + T/2: ẋ_d (k = 1) or ẍ_d (k = 2).

        The task's public methods at the instants ``build()`` evaluates them (``t + 0.5 * T``
        as ``build()`` forms it), for the feed-forward table.
        """
        ahead = times + 0.5 * self.sample_time
        task = self.task
        rows = task.desired_velocity(ahead) if self.order == 1 else task.desired_acceleration(ahead)
        return task.desired_velocity(times), rows

    def _write_attraction(self, state: FloatArray) -> None:
        """The gradient g = −2 u_0 = 2 (K_p (q − q̄) + K_d q̇), as ``build()`` rounds it."""
        g, offset = self.problem.g, self._offset
        np.subtract(state[:, 0], self._q_bar, out=offset)
        np.matmul(self._K_p, offset, out=g)
        if self.order == 2:
            g += self._K_d @ state[:, 1]
        g *= 2.0

    def _write_distance_rows(self, state: FloatArray, t: float) -> bool:
        """The rows of :func:`one_step_distance_rows` at q and t + T, in place.

        The same operations on the same values as the plain function. Returns False if a
        distance or a gradient is NaN (``build()`` refuses such rows).
        """
        avoidance, T, p = self._avoidance, self.sample_time, self._pairs
        assert avoidance is not None
        margin = avoidance.margin
        found = avoidance.scene.distances(state[:, 0], t + T)
        nearest = np.argsort(found.distance, kind="stable")[:p]
        d = found.distance[nearest]
        unused = np.isposinf(d)
        gradient, lower = self._D[:p], self._distance_lower
        np.take(found.gradient, nearest, axis=0, out=gradient)
        gradient[unused] = 0.0
        d[unused] = margin
        position = lower[:p]
        np.subtract(margin, d, out=position)
        if self.order == 1:  # (d_margin - d) / T
            position /= T
        else:  # 2 (d_margin - d - T ḋ) / T²
            rate = gradient @ state[:, 1]
            position -= T * rate
            position *= 2.0
            position /= T**2
        if self._braking_rows:  # -√(2 a_n (d - d_margin)⁺), then (· - ḋ) / T at k = 2
            a_n = null_space_deceleration(gradient, self._A_eq, *self._acceleration)
            with np.errstate(invalid="ignore"):
                stop = np.sqrt(2.0 * a_n * np.maximum(d - margin, 0.0))
            stop = np.nan_to_num(stop, nan=np.inf, posinf=np.inf)
            slowed = lower[p:]
            np.negative(stop, out=slowed)
            if self.order == 2:
                slowed -= rate
                slowed /= T
            self._D[p:] = gradient
            unused = np.concatenate((unused, unused))
        lower[unused] = -np.inf
        return math.isfinite(np.add.reduce(self._D, None)) and not np.isnan(lower).any()

    def _write_one_step_rows(self, state: FloatArray, previous: FloatArray | None) -> bool:
        """The rows' bounds of :func:`one_step_bounds`; False if a row's sides are unordered."""
        T, q = self.sample_time, state[:, 0]
        position = self._position_rows
        if self.order == 1:  # (Q - q) / T
            np.subtract(self._limits, q, out=position)
            position /= T
            if previous is None:
                return True
            rate = self._second_rows
            assert rate is not None
            # [max(q̇_prev + T a_lo, V_lo); min(q̇_prev + T a_hi, V_hi)], the lower side as the
            # negated minimum of the negated values; then each side within the other's
            # reachable speed, as one_step_bounds does.
            steps = self._steps
            np.add(previous, self._rate_steps, out=steps)
            np.multiply(steps, self._sides, out=rate)
            np.minimum(rate, self._braking_speeds(q), out=rate)
            rate *= self._sides
            np.minimum(rate[0], steps[1], out=rate[0])
            np.maximum(rate[1], steps[0], out=rate[1])
            return True
        qd, free = state[:, 1], self._offset
        np.multiply(qd, T, out=free)
        free += q  # q + T q̇
        np.subtract(self._limits, free, out=position)  # 2 (Q - q - T q̇) / T²
        position *= 2.0
        position /= T**2
        velocity = self._second_rows
        assert velocity is not None
        np.multiply(self._sides, self._braking_speeds(q), out=velocity)  # (V - q̇) / T
        velocity -= qd
        velocity /= T
        return True  # V_lo <= 0 <= V_hi and Q_min < Q_max: ordered for any state

    def _braking_speeds(self, q: FloatArray) -> FloatArray:
        r"""``[-V_lo; V_hi]``, ``(2, n)``: the velocity bounds with the braking distance.

        :math:`V_{hi} = \min(\dot Q_{max}, \sqrt{2|\ddot Q_{min}|(Q_{max} - q)^+})` and
        :math:`-V_{lo} = \min(-\dot Q_{min}, \sqrt{2|\ddot Q_{max}|(q - Q_{min})^+})` (a view
        of a buffer, rewritten by the next call).
        """
        room = self._room
        np.subtract(self._limits, q, out=room)
        room *= self._sides  # [q - Q_min; Q_max - q]
        np.maximum(room, 0.0, out=room)
        if self._unbounded:
            with np.errstate(invalid="ignore"):  # 0·∞: NaN, no limit for fmin below
                room *= self._braking
        else:
            room *= self._braking
        np.sqrt(room, out=room)
        np.fmin(self._speed_caps, room, out=room)
        return room


def _owns_fused_methods(task: Task) -> bool:
    """Whether the task's fused per-cycle methods agree with its ``error`` and ``jacobian``.

    :meth:`~predik.tasks.task.Task.cycle_terms` and ``cycle_terms_from_samples`` compute the
    error and J without calling ``error`` and ``jacobian``; a subclass that overrides either
    of those alone (e.g. a test's task that returns NaN) must be evaluated through them.
    """
    cls = type(task)

    def owner(name: str) -> type:
        return next(c for c in cls.__mro__ if name in vars(c))

    fused = (owner("cycle_terms"), owner("cycle_terms_from_samples"))
    return all(issubclass(f, owner(name)) for f in fused for name in ("error", "jacobian"))


def _as_evaluated(evaluation: Evaluation) -> Evaluation:
    """A task's reference evaluation as the task's own methods compute it, for a table.

    The evaluations of :meth:`~predik.tasks.task.Task.reference_evaluations` are bound
    methods of the references: :meth:`CartesianReference.position_and_velocity` and
    :meth:`OrientationReference.rotation_and_rate`, the first two results of the reference's
    ``evaluate()`` up to rounding. A table evaluates once per window, so it can afford
    ``evaluate()`` itself, which ``task.error()`` calls: its samples then give the error of
    ``build()`` to the last bit (a rounding apart is enough for a closed loop through soft
    fallback cycles to drift 1e-8 apart). Any other evaluation is tabled as it is.
    """
    reference = getattr(evaluation, "__self__", None)
    if isinstance(reference, CartesianReference):
        exact = evaluation == reference.position_and_velocity
    elif isinstance(reference, OrientationReference):
        exact = evaluation == reference.rotation_and_rate
    else:
        return evaluation
    return partial(_value_and_rate, reference.evaluate) if exact else evaluation


def _value_and_rate(
    evaluate: Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]],
    times: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """The first two results of a reference's ``evaluate(times)``."""
    value, rate, _ = evaluate(times)
    return value, rate
