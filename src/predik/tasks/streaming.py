r"""Streaming references (servo mode): targets that arrive while the robot moves.

The caller pushes the latest target — a position, or a pose, optionally with a velocity — at any
cycle (:meth:`StreamingReference.push`); the reference over the horizon is generated online
with bounded Cartesian velocity, acceleration and jerk per axis by Ruckig (``pip install
"predik[servo]"``). Each push starts a new time-optimal, jerk-limited trajectory from the
reference's state at the push time (position, velocity and acceleration of the trajectory then
in force) to the target, so the reference is C² (its jerk bounded) whatever the stream does.

The orientation is generated as a rotation vector relative to the orientation R_a of the
reference when the target arrived:

.. math::
    R_d(t) = \operatorname{Exp}(r(t))\,R_a, \qquad
    \omega_d = J_l(r)\,\dot r, \qquad
    \dot\omega_d = J_l(r)\,\ddot r + \dot J_l(r, \dot r)\,\dot r,

with r(t) one Ruckig trajectory per push from ``(0, ω_d, ω̇_d)`` (exact: J_l(0) = I and
J̇_l(0, ṙ) ṙ = ½ ṙ × ṙ = 0) to ``r* = Log(R_target R_aᵀ)``, and J_l the left Jacobian of SO(3)
(:func:`so3_left_jacobian`). The bounds hold on r's derivatives per axis; since the singular
values of J_l(r) are 1 and sinc(‖r‖/2) ≤ 1, ‖ω_d‖ ≤ ‖ṙ‖.

History: every segment is kept, so ``x_d(t)`` for a past t is the reference that was in force
then (the metrics evaluate the task error after the run). Causality: a push at time t changes
x_d only after t (the new segment starts from the old one's state at t). With a recorded
stream (:class:`TargetStream`, :meth:`StreamingReference.replay`), the controller's task clock
σ pushes each target when it reaches the target's stamp (:meth:`StreamingReference.observe`,
which every controller calls at the start of its cycle through
:meth:`~predik.tasks.task.Task.observe`): the stream is in task time, so a controller that
slows its task clock down receives the targets later, as a time-scaled reference would.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError, WorkspaceError
from ..robots.base import Robot
from ..validation import FloatArray, as_float_array, as_positive_float, check_time, readonly
from .orientation import OrientationReference, as_rotation, skew, so3_exp, so3_log_one
from .pose import PoseRobot, PoseTask
from .task import Evaluation, PositionTask

try:
    import ruckig

    RUCKIG_AVAILABLE = True
except ImportError:  # pragma: no cover - depends on the installation
    RUCKIG_AVAILABLE = False

RUCKIG_MISSING = (
    "a streaming reference needs the ruckig package, which is not installed: "
    "pip install 'predik[servo]' (or pip install ruckig)"
)

_SMALL = 1e-2  # [rad]: below it the coefficients of J_l and its rate come from their series


# --- SO(3): the left Jacobian and its rate ------------------------------------------------


def _coefficients(theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    r"""``α = (1 − cos θ)/θ²``, ``β = (θ − sin θ)/θ³`` and ``α'(θ)/θ``, ``β'(θ)/θ``.

    Series below :data:`_SMALL` (their truncation error is below 1e-13 there).
    """
    small = theta < _SMALL
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    s, c = np.sin(t), np.cos(t)
    alpha = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - c) / t**2)
    beta = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0, (t - s) / t**3)
    alpha1 = np.where(
        small, -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0, (t * s - 2.0 * (1.0 - c)) / t**4
    )
    beta1 = np.where(
        small,
        -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0,
        ((1.0 - c) * t - 3.0 * (t - s)) / t**5,
    )
    return alpha, beta, alpha1, beta1


def so3_left_jacobian(r: ArrayLike) -> FloatArray:
    r"""The left Jacobian of SO(3), ``d/dt Exp(r) = [J_l(r) ṙ]× Exp(r)``, shape ``(..., 3, 3)``.

    .. math::
        J_l(r) = I + \frac{1 - \cos\theta}{\theta^2} [r]_\times
            + \frac{\theta - \sin\theta}{\theta^3} [r]_\times^2, \quad \theta = \|r\|.
    """
    r = np.asarray(r, dtype=float)
    alpha, beta, _, _ = _coefficients(np.linalg.norm(r, axis=-1))
    K = skew(r)
    return np.eye(3) + alpha[..., None, None] * K + beta[..., None, None] * (K @ K)


def so3_left_jacobian_inverse(r: ArrayLike) -> FloatArray:
    r"""``J_l(r)⁻¹ = I − ½[r]× + (1/θ² − (1 + cos θ)/(2 θ sin θ)) [r]×²``, ``(..., 3, 3)``.

    Defined for θ = ‖r‖ < 2π (rotation vectors of a log map have θ ≤ π).
    """
    r = np.asarray(r, dtype=float)
    theta = np.linalg.norm(r, axis=-1)
    small = theta < _SMALL
    t = np.where(small, 1.0, theta)
    gamma = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        1.0 / t**2 - (1.0 + np.cos(t)) / (2.0 * t * np.sin(t)),
    )
    K = skew(r)
    return np.eye(3) - 0.5 * K + gamma[..., None, None] * (K @ K)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` over the last axis (3), without :func:`numpy.cross`'s axis handling."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def rotation_vector_rates(
    r: FloatArray, rd: FloatArray, rdd: FloatArray
) -> tuple[FloatArray, FloatArray]:
    r"""World angular velocity and acceleration of ``R = Exp(r) R_a`` (R_a constant).

    .. math::
        \omega = J_l(r)\,\dot r = \dot r + \alpha\, r\times\dot r
            + \beta\, r\times(r\times\dot r),

        \dot\omega = J_l(r)\,\ddot r + \frac{\alpha'}{\theta}(r\cdot\dot r)\,r\times\dot r
            + \frac{\beta'}{\theta}(r\cdot\dot r)\,r\times(r\times\dot r)
            + \beta\,\dot r\times(r\times\dot r),

    with α, β the coefficients of :func:`so3_left_jacobian` and θ = ‖r‖.

    Args:
        r: r [rad], shape ``(..., 3)``.
        rd: ṙ [rad/s], shape ``(..., 3)``.
        rdd: r̈ [rad/s²], shape ``(..., 3)``.

    Returns:
        ω [rad/s] and ω̇ [rad/s²], shape ``(..., 3)``.
    """
    alpha, beta, alpha1, beta1 = _coefficients(np.sqrt(np.sum(r * r, axis=-1)))
    alpha, beta = alpha[..., None], beta[..., None]
    cross = _cross(r, rd)
    double = _cross(r, cross)
    omega = rd + alpha * cross + beta * double
    cross_a = _cross(r, rdd)
    jl_rdd = rdd + alpha * cross_a + beta * _cross(r, cross_a)
    dot = np.sum(r * rd, axis=-1, keepdims=True)
    omega_dot = (
        jl_rdd
        + alpha1[..., None] * dot * cross
        + beta1[..., None] * dot * double
        + beta * _cross(rd, cross)
    )
    return omega, omega_dot


def _angular_velocity(r: FloatArray, rd: FloatArray) -> FloatArray:
    """ω = J_l(r) ṙ of :func:`rotation_vector_rates` alone (the per-cycle hot path)."""
    alpha, beta, _, _ = _coefficients(np.sqrt(np.sum(r * r, axis=-1)))
    cross = _cross(r, rd)
    result: FloatArray = rd + alpha[..., None] * cross + beta[..., None] * _cross(r, cross)
    return result


def _exp_and_rate(r: Sequence[float], rd: Sequence[float]) -> tuple[list[list[float]], list[float]]:
    """``Exp(r)`` and ``ω = J_l(r) ṙ`` of one rotation vector, in scalar arithmetic.

    With θ = ‖r‖, a = sin θ / θ and b = (1 − cos θ)/θ²: ``Exp(r) = I + a K + b K²`` and the
    coefficients of J_l are α = b and β = (θ − sin θ)/θ³ = (1 − a)/θ² (series below
    :data:`_SMALL`, as in :func:`_coefficients`).
    """
    x, y, z = r
    u, v, w = rd
    t2 = x * x + y * y + z * z
    if t2 < _SMALL * _SMALL:
        a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
        beta = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
    else:
        theta = math.sqrt(t2)
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / t2
        beta = (1.0 - a) / t2
    # K² = r rᵀ − θ² I
    exp = [
        [1.0 + b * (x * x - t2), b * x * y - a * z, b * x * z + a * y],
        [b * x * y + a * z, 1.0 + b * (y * y - t2), b * y * z - a * x],
        [b * x * z - a * y, b * y * z + a * x, 1.0 + b * (z * z - t2)],
    ]
    cx, cy, cz = y * w - z * v, z * u - x * w, x * v - y * u  # r × ṙ
    dx, dy, dz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx  # r × (r × ṙ)
    return exp, [u + b * cx + beta * dx, v + b * cy + beta * dy, w + b * cz + beta * dz]


def _angular_acceleration(
    r: Sequence[float], rd: Sequence[float], rdd: Sequence[float]
) -> FloatArray:
    """ω̇ of :func:`rotation_vector_rates` for one rotation vector, in scalar arithmetic."""
    theta = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    alpha, beta, alpha1, beta1 = (float(x) for x in _coefficients(np.array(theta)))
    x, y, z = r

    def cross(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
        return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]

    c = cross(r, rd)  # r × ṙ
    d = cross(r, c)  # r × (r × ṙ)
    ca = cross(r, rdd)
    da = cross(r, ca)
    e = cross(rd, c)  # ṙ × (r × ṙ)
    dot = x * rd[0] + y * rd[1] + z * rd[2]
    return np.array(
        [
            rdd[i]
            + alpha * ca[i]
            + beta * da[i]
            + dot * (alpha1 * c[i] + beta1 * d[i])
            + beta * e[i]
            for i in range(3)
        ]
    )


# --- bounds and the per-axis generator ------------------------------------------------------


@dataclass(frozen=True)
class MotionLimits:
    """Per-axis bounds of a generated motion: ``|ẋ_i| ≤ velocity_i``, ``|ẍ_i|``, ``|x⃛_i|``.

    Attributes:
        velocity: [m/s or rad/s], a number (every axis) or one per axis.
        acceleration: [m/s² or rad/s²].
        jerk: [m/s³ or rad/s³].
    """

    velocity: float | Sequence[float]
    acceleration: float | Sequence[float]
    jerk: float | Sequence[float]

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration", "jerk"):
            values = np.atleast_1d(as_float_array(name, getattr(self, name)))
            if values.ndim != 1 or not values.size or not (values > 0.0).all():
                raise InvalidInputError(
                    f"{name} must be a positive finite number or a list of them, got "
                    f"{getattr(self, name)!r}"
                )

    def per_axis(self, dim: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The three bounds as arrays of shape ``(dim,)``.

        Raises:
            InvalidInputError: If a list has another length than ``dim``.
        """
        arrays = []
        for name in ("velocity", "acceleration", "jerk"):
            values = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            if values.size == 1:
                values = np.full(dim, float(values[0]))
            if values.shape != (dim,):
                raise InvalidInputError(
                    f"limits.{name} must be one number or {dim} numbers, got {values.tolist()}"
                )
            arrays.append(readonly(values))
        return arrays[0], arrays[1], arrays[2]


class _Generator:
    """Jerk-limited motions of ``dim`` axes: one Ruckig trajectory per push, all kept.

    Segment i is in force on ``[starts[i], starts[i + 1])``; before the first, the axes rest
    at ``initial``. After its trajectory's duration a segment goes on at the target velocity
    (Ruckig's extrapolation; zero unless the target had a velocity).
    """

    def __init__(self, initial: FloatArray, limits: tuple[FloatArray, FloatArray, FloatArray]):
        self.dim = initial.shape[0]
        self.initial = readonly(initial.copy())
        self.limits = limits
        self._starts: list[float] = []
        self._trajectories: list[Any] = []
        self._otg = ruckig.Ruckig(self.dim)
        inp = ruckig.InputParameter(self.dim)
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = (x.tolist() for x in limits)
        inp.synchronization = ruckig.Synchronization.Phase  # straight lines where possible
        self._input = inp

    @property
    def starts(self) -> list[float]:
        """Start times of the segments [s] (the generator's own list: do not change it)."""
        return self._starts

    @property
    def trajectories(self) -> list[Any]:
        """The Ruckig trajectories of the segments (the generator's own list)."""
        return self._trajectories

    def clear(self) -> None:
        """Forget every segment."""
        self._starts.clear()
        self._trajectories.clear()

    def segment(self, t: float) -> int:
        """Index of the segment in force at t (−1: before the first push)."""
        return bisect.bisect_right(self._starts, t) - 1

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at t, each ``(dim,)``."""
        i = self.segment(t)
        if i < 0:
            zero = np.zeros(self.dim)
            return self.initial.copy(), zero, zero.copy()
        p, v, a = self._trajectories[i].at_time(t - self._starts[i])
        return np.array(p), np.array(v), np.array(a)

    def drop_from(self, t: float) -> None:
        """Forget the segments starting at or after t."""
        i = bisect.bisect_left(self._starts, t)
        del self._starts[i:], self._trajectories[i:]

    def push(
        self,
        t: float,
        start: tuple[FloatArray, FloatArray, FloatArray],
        target: FloatArray,
        target_velocity: FloatArray,
    ) -> None:
        """Start a segment at t from ``start`` (p, v, a) to ``target`` at ``target_velocity``."""
        inp = self._input
        p, v, a = start
        # Rounding may put the state a few ulps beyond a bound: clip that (Ruckig would brake
        # from it). A real excess (an orientation segment starts at ṙ = ω, whose axes may
        # exceed ṙ's bounds by ½ |r × ṙ|) is left to Ruckig's braking, which stays continuous.
        vmax, amax, _ = self.limits
        v = np.where(np.abs(v) <= vmax * (1.0 + 1e-9), np.clip(v, -vmax, vmax), v)
        a = np.where(np.abs(a) <= amax * (1.0 + 1e-9), np.clip(a, -amax, amax), a)
        inp.current_position, inp.current_velocity = p.tolist(), v.tolist()
        inp.current_acceleration = a.tolist()
        inp.target_position, inp.target_velocity = target.tolist(), target_velocity.tolist()
        inp.target_acceleration = [0.0] * self.dim
        trajectory = ruckig.Trajectory(self.dim)
        result = self._otg.calculate(inp, trajectory)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise InvalidInputError(
                f"Ruckig found no trajectory to the target {target.tolist()} (target velocity "
                f"{target_velocity.tolist()}) from {p.tolist()} at {v.tolist()}: {result}; "
                "check that the target velocity is within the limits"
            )
        self._starts.append(t)
        self._trajectories.append(trajectory)

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at ``times``, each ``(*times.shape, dim)``."""
        flat = np.asarray(times, dtype=float).ravel().tolist()
        starts, trajectories = self._starts, self._trajectories
        rows = []
        rest = (self.initial.tolist(), [0.0] * self.dim, [0.0] * self.dim)
        for t in flat:
            i = bisect.bisect_right(starts, t) - 1
            rows.append(rest if i < 0 else trajectories[i].at_time(t - starts[i]))
        out = np.array(rows, dtype=float).reshape(len(flat), 3, self.dim)
        shape = (*np.shape(times), self.dim)
        return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


# --- a recorded stream ------------------------------------------------------------------------


@dataclass(frozen=True)
class TargetStream:
    """A recorded stream of targets: what a teleoperation device sent, with its time stamps.

    Attributes:
        times: Stamps [s] in task time, non-decreasing, shape ``(N,)``.
        positions: Target positions [m], ``(N, dim)``.
        rotations: Target orientations, ``(N, 3, 3)``, or None (position only).
        velocities: Target velocities [m/s], ``(N, dim)``, or None (targets at rest).
    """

    times: FloatArray
    positions: FloatArray
    rotations: FloatArray | None = None
    velocities: FloatArray | None = None

    def __post_init__(self) -> None:
        times = as_float_array("times", self.times, (None,))
        check_time("times", times)
        if times.size == 0 or (np.diff(times) < 0.0).any():
            raise InvalidInputError(
                f"times must be a non-empty, non-decreasing list of stamps, got {times.tolist()}"
            )
        n = times.size
        positions = as_float_array("positions", self.positions, (n, None))
        object.__setattr__(self, "times", readonly(times))
        object.__setattr__(self, "positions", readonly(positions))
        if self.rotations is not None:
            rotations = as_float_array("rotations", self.rotations, (n, 3, 3))
            rotations = np.stack(
                [as_rotation(f"rotations[{i}]", R) for i, R in enumerate(rotations)]
            )
            object.__setattr__(self, "rotations", readonly(rotations))
        if self.velocities is not None:
            velocities = as_float_array("velocities", self.velocities, positions.shape)
            object.__setattr__(self, "velocities", readonly(velocities))

    @property
    def dim(self) -> int:
        """Dimension of the positions."""
        return int(self.positions.shape[1])


# --- the streaming reference ------------------------------------------------------------------


class StreamingReference:
    """A Cartesian reference generated online from pushed targets (module docstring).

    It has the interface of :class:`~predik.tasks.reference.CartesianReference` that
    :class:`StreamingPositionTask` and :class:`StreamingPoseTask` read (``dim``, ``duration``,
    ``evaluate``, ``position_and_velocity``) and, with an orientation, an
    :class:`~predik.tasks.orientation.OrientationReference` as :attr:`orientation`.

    Args:
        position: The initial position [m], ``(dim,)``: the reference rests there until the
            first push.
        limits: Per-axis bounds of the generated position.
        rotation: The initial orientation, ``(3, 3)`` (``dim`` must be 3), or None.
        angular_limits: Per-axis bounds of the rotation vector r (required with ``rotation``)
            [rad/s, rad/s², rad/s³].
        duration: Duration of the task it drives [s]; default that of the replayed stream,
            else infinite.

    Attributes:
        orientation: The orientation reference (None for a position-only reference).
        stream: The recorded stream being replayed, or None.
    """

    def __init__(
        self,
        position: ArrayLike,
        limits: MotionLimits,
        rotation: ArrayLike | None = None,
        angular_limits: MotionLimits | None = None,
        duration: float | None = None,
    ) -> None:
        if not RUCKIG_AVAILABLE:
            raise InvalidInputError(RUCKIG_MISSING)
        start = as_float_array("position", position, (None,))
        if start.size not in (2, 3):
            raise InvalidInputError(
                f"position must have 2 or 3 coordinates, got {start.size}: {start.tolist()}"
            )
        if not isinstance(limits, MotionLimits):
            raise InvalidInputError(f"limits must be a MotionLimits, got {type(limits).__name__}")
        self.limits = limits
        self._position = _Generator(start, limits.per_axis(start.size))
        self.orientation: StreamedOrientation | None = None
        self._rotation: _Generator | None = None
        self._anchors: list[FloatArray] = []
        self._initial_rotation: FloatArray | None = None
        if rotation is not None:
            if start.size != 3:
                raise InvalidInputError("an orientation needs a 3-D position reference")
            if not isinstance(angular_limits, MotionLimits):
                raise InvalidInputError(
                    "angular_limits (a MotionLimits) must be given with a rotation, got "
                    f"{angular_limits!r}"
                )
            self._initial_rotation = readonly(as_rotation("rotation", rotation))
            self._rotation = _Generator(np.zeros(3), angular_limits.per_axis(3))
            self.orientation = StreamedOrientation(self)
        self.angular_limits = angular_limits
        self._targets: list[FloatArray] = []  # raw target positions, one per push
        self._target_rotations: list[FloatArray] = []
        self.stream: TargetStream | None = None
        self._cursor = 0  # stamps of the stream pushed so far
        self._clock = -math.inf  # the last observed task time
        self._duration = None if duration is None else as_positive_float("duration", duration)

    def __repr__(self) -> str:
        kind = "pose" if self.orientation is not None else "position"
        return f"StreamingReference({kind}, dim={self.dim}, segments={len(self.segment_starts)})"

    @property
    def dim(self) -> int:
        """Dimension of the positions."""
        return self._position.dim

    @property
    def duration(self) -> float:
        """Duration of the task [s]: given, else the replayed stream's last stamp, else inf."""
        if self._duration is not None:
            return self._duration
        if self.stream is not None:
            return float(self.stream.times[-1])
        return math.inf

    @property
    def segment_starts(self) -> list[float]:
        """Times of the pushes in force [s] (a copy)."""
        return list(self._position.starts)

    # -- pushing targets ---------------------------------------------------------------------

    def push(
        self,
        t: float,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        velocity: ArrayLike | None = None,
        angular_velocity: ArrayLike | None = None,
    ) -> None:
        """Make the target of time t on the new reference: x_d changes after t only.

        Args:
            t: Task time of the push [s], not before the last push (a push at the same time
                replaces it).
            position: Target position [m], ``(dim,)``.
            rotation: Target orientation ``(3, 3)``; None keeps the last target's (a pose
                reference only).
            velocity: Target velocity [m/s] (within ``limits.velocity``); default rest. After
                reaching the target the reference goes on at this velocity.
            angular_velocity: Target angular velocity [rad/s], world axes; default rest.

        Raises:
            InvalidInputError: A bad shape, a non-finite value, a time before the last push,
                a target velocity beyond the limits, or a rotation on a position reference.
        """
        t = float(t)
        if not math.isfinite(t):
            raise InvalidInputError(f"t must be a finite time, got {t!r}")
        starts = self._position.starts
        if starts and t < starts[-1]:
            raise InvalidInputError(
                f"targets must be pushed in time order: t = {t!r} s is before the last push at "
                f"{starts[-1]!r} s"
            )
        target = as_float_array("position", position, (self.dim,))
        v_target = None if velocity is None else as_float_array("velocity", velocity, (self.dim,))
        if v_target is not None and (np.abs(v_target) > self._position.limits[0]).any():
            raise InvalidInputError(
                f"velocity {v_target.tolist()} exceeds the limits' velocity "
                f"{self._position.limits[0].tolist()}"
            )
        if (rotation is not None or angular_velocity is not None) and self._rotation is None:
            raise InvalidInputError(
                "this reference has no orientation: give rotation at construction to push rotations"
            )
        R_target = None if rotation is None else as_rotation("rotation", rotation)
        w_target = (
            None
            if angular_velocity is None
            else as_float_array("angular_velocity", angular_velocity, (3,))
        )
        self._push(t, target, R_target, v_target, w_target)

    def _push(
        self,
        t: float,
        target: FloatArray,
        R_target: FloatArray | None,
        v_target: FloatArray | None,
        w_target: FloatArray | None,
    ) -> None:
        """:meth:`push` of checked values (a replayed stream's are checked when it is built)."""
        starts = self._position.starts
        rotation_push = None
        if self._rotation is not None:
            if R_target is None:
                R_target = (
                    self._target_rotations[-1]
                    if self._target_rotations
                    else self._initial_rotation_matrix()
                )
            # R_d(t) is the same before and after dropping a push at t (it starts from it).
            R_a, omega, omega_dot = self._orientation_state(t)
            r_target = so3_log_one(R_target @ R_a.T)
            rd_target = np.zeros(3)
            if w_target is not None:
                rd_target = so3_left_jacobian_inverse(r_target) @ w_target
                wmax = self._rotation.limits[0]
                if (np.abs(rd_target) > wmax).any():
                    raise InvalidInputError(
                        f"angular_velocity gives the rotation-vector rate {rd_target.tolist()}, "
                        f"beyond the angular limits' velocity {wmax.tolist()}"
                    )
            rotation_push = (R_a, omega, omega_dot, r_target, rd_target, R_target)
        if starts and t == starts[-1]:  # replaces the push of the same instant
            self._drop_from(t)
        v = np.zeros(self.dim) if v_target is None else v_target
        self._position.push(t, self._position.state(t), target, v)
        if self._rotation is not None and rotation_push is not None:
            R_a, omega, omega_dot, r_target, rd_target, R_target = rotation_push
            self._rotation.push(t, (np.zeros(3), omega, omega_dot), r_target, rd_target)
            self._anchors.append(readonly(R_a))
            self._target_rotations.append(R_target)
        self._targets.append(target)

    def _drop_from(self, t: float) -> None:
        """Forget the pushes at or after t."""
        count = bisect.bisect_left(self._position.starts, t)
        self._position.drop_from(t)
        del self._targets[count:]
        if self._rotation is not None:
            self._rotation.drop_from(t)
            del self._anchors[count:], self._target_rotations[count:]

    def _initial_rotation_matrix(self) -> FloatArray:
        """The initial orientation R_d(0) (a pose reference only)."""
        if self._initial_rotation is None:
            raise InvalidInputError("this reference has no orientation")
        return self._initial_rotation

    def _orientation_state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """R_d, ω_d and ω̇_d at one time t."""
        generator = self._rotation
        if generator is None:
            raise InvalidInputError("this reference has no orientation")
        i = generator.segment(t)
        if i < 0:
            return self._initial_rotation_matrix().copy(), np.zeros(3), np.zeros(3)
        r, rd, rdd = generator.trajectories[i].at_time(t - generator.starts[i])
        exp, omega = _exp_and_rate(r, rd)
        return np.array(exp) @ self._anchors[i], np.array(omega), _angular_acceleration(r, rd, rdd)

    # -- a recorded stream -------------------------------------------------------------------

    def replay(self, stream: TargetStream) -> None:
        """Replay ``stream``: :meth:`observe` pushes its targets as the task clock reaches them.

        Forgets every push made so far.

        Raises:
            InvalidInputError: If the stream's dimension or orientation does not match.
        """
        if not isinstance(stream, TargetStream):
            raise InvalidInputError(f"stream must be a TargetStream, got {type(stream).__name__}")
        if stream.dim != self.dim:
            raise InvalidInputError(
                f"the stream's positions have dimension {stream.dim}, the reference {self.dim}"
            )
        if (stream.rotations is None) != (self._rotation is None):
            raise InvalidInputError(
                "a pose reference replays a stream with rotations, a position reference one without"
            )
        self.stream = stream
        self.restart()

    def restart(self) -> None:
        """Forget every push: the reference rests at its initial pose again; a replay restarts."""
        self._drop_from(-math.inf)
        self._cursor = 0
        self._clock = -math.inf

    def observe(self, t: float) -> None:
        """The controller's task clock reached t: push the replayed stream's targets up to t.

        Of the targets stamped at or before t not yet pushed, the latest is pushed at t (the
        instant the controller sees it; pushing the earlier ones at the same instant would be
        replaced by it). A clock going back before the last observed time starts a new run:
        the replay restarts (:meth:`restart`). Without a replay, nothing happens.
        """
        stream = self.stream
        if stream is None:
            return
        if t < self._clock:
            self.restart()
        self._clock = t
        stop = int(np.searchsorted(stream.times, t, side="right"))
        if stop <= self._cursor:
            return
        i = stop - 1
        self._cursor = stop
        self._push(
            t,
            stream.positions[i],
            None if stream.rotations is None else stream.rotations[i],
            None if stream.velocities is None else stream.velocities[i],
            None,
        )

    # -- evaluation ----------------------------------------------------------------------------

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position [m], velocity [m/s] and acceleration [m/s²] at times ``t``, ``(*t.shape, dim)``.

        Raises:
            InvalidInputError: If a time is NaN or infinite.
        """
        times = as_float_array("t", t)
        return self._position.evaluate(times)

    def position_and_velocity(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``x_d`` [m] and ``ẋ_d`` [m/s] at times ``t`` (finite), without validation."""
        p, v, _ = self._position.evaluate(t)
        return p, v

    def _rotations(self, times: FloatArray) -> tuple[FloatArray, tuple[FloatArray, ...]]:
        """R_d ``(N, 3, 3)`` and r, ṙ, r̈ ``(N, 3)`` at the flattened ``times``."""
        generator, R0 = self._rotation, self._initial_rotation_matrix()
        if generator is None:
            raise InvalidInputError("this reference has no orientation")
        flat = np.asarray(times, dtype=float).ravel()
        r, rd, rdd = generator.evaluate(flat)
        starts = generator.starts
        # The anchor of each time's segment (R_d(0) before the first push).
        first = generator.segment(float(flat.min())) if flat.size else -1
        if flat.size and first == len(starts) - 1:  # a cycle's instants: all in the last one
            anchors = self._anchors[first] if first >= 0 else R0
        else:
            index = np.searchsorted(np.asarray(starts), flat, side="right") - 1
            anchors = np.stack([R0, *self._anchors])[index + 1]
        return so3_exp(r) @ anchors, (r, rd, rdd)

    def _orientation(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """R_d ``(*shape, 3, 3)``, ω_d [rad/s] and ω̇_d [rad/s²] ``(*shape, 3)`` at ``times``."""
        R, (r, rd, rdd) = self._rotations(times)
        omega, omega_dot = rotation_vector_rates(r, rd, rdd)
        shape = np.shape(times)
        return R.reshape(*shape, 3, 3), omega.reshape(*shape, 3), omega_dot.reshape(*shape, 3)

    def _rotation_and_rate(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """R_d and ω_d at ``times`` (the per-cycle hot path: no ω̇).

        A cycle's few instants are evaluated in scalar arithmetic (:func:`_exp_and_rate`),
        which is several times faster than NumPy on arrays of five rows.
        """
        generator = self._rotation
        if generator is None or np.size(times) > 32:
            R, (r, rd, _) = self._rotations(times)
            omega = _angular_velocity(r, rd)
            shape = np.shape(times)
            return R.reshape(*shape, 3, 3), omega.reshape(*shape, 3)
        flat = np.asarray(times, dtype=float).ravel()
        starts, trajectories = generator.starts, generator.trajectories
        R0 = self._initial_rotation_matrix()
        exps = np.empty((flat.size, 3, 3))
        omega = np.empty((flat.size, 3))
        anchors = np.empty((flat.size, 3, 3))
        for row, t in enumerate(flat.tolist()):
            i = bisect.bisect_right(starts, t) - 1
            if i < 0:
                exps[row], omega[row], anchors[row] = np.eye(3), 0.0, R0
                continue
            r, rd, _ = trajectories[i].at_time(t - starts[i])
            exps[row], omega[row] = _exp_and_rate(r, rd)
            anchors[row] = self._anchors[i]
        shape = np.shape(times)
        return np.matmul(exps, anchors).reshape(*shape, 3, 3), omega.reshape(*shape, 3)

    def targets(self, t: ArrayLike) -> tuple[FloatArray, FloatArray | None]:
        """The raw targets in force at times ``t``: the latest pushed at or before each t.

        Returns:
            Positions ``(*t.shape, dim)`` (the initial position before the first push) and,
            for a pose reference, rotations ``(*t.shape, 3, 3)`` (else None).
        """
        times = as_float_array("t", t)
        flat = times.ravel()
        index = np.searchsorted(np.asarray(self._position.starts), flat, side="right")
        positions = np.stack([self._position.initial, *self._targets])[index]
        rotations = None
        if self._initial_rotation is not None:
            stacked = np.stack([self._initial_rotation, *self._target_rotations])
            rotations = stacked[index].reshape(*times.shape, 3, 3)
        return positions.reshape(*times.shape, self.dim), rotations


class StreamedOrientation(OrientationReference):
    """The orientation part of a :class:`StreamingReference` (module docstring)."""

    def __init__(self, reference: StreamingReference) -> None:
        self.reference = reference

    def __repr__(self) -> str:
        return f"StreamedOrientation({self.reference!r})"

    @property
    def duration(self) -> float:  # type: ignore[override]
        """The reference's duration [s]."""
        return self.reference.duration

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """R_d, ω_d [rad/s] and ω̇_d [rad/s²] at times ``t`` (world axes)."""
        return self.reference._orientation(as_float_array("t", t))

    def rotation_and_rate(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """R_d and ω_d at times ``t`` (finite), without validation."""
        return self.reference._rotation_and_rate(t)


# --- the tasks --------------------------------------------------------------------------------


def _check_stream_reachable(robot: Robot, reference: StreamingReference) -> None:
    """Raise :class:`WorkspaceError` at the first replayed target out of reach."""
    stream = reference.stream
    if stream is None:
        return
    inside = np.asarray(robot.workspace_contains(stream.positions), dtype=bool)
    if not inside.all():
        i = int(np.argmin(inside))
        raise WorkspaceError(
            f"the target stream leaves the workspace of {robot!r}: at t = {stream.times[i]:.4g} s "
            f"it asks for the point {np.round(stream.positions[i], 6).tolist()}"
        )


class StreamingPositionTask(PositionTask):
    """Track the end-effector position along a :class:`StreamingReference`.

    A :class:`~predik.tasks.task.PositionTask` whose reference is generated online: the
    controllers observe the task clock every cycle (:meth:`observe`), and the workspace
    evaluates the reference every cycle (no tables of samples, which a push would leave stale).

    Args:
        robot: Kinematics, whose ``position_dim`` equals ``reference.dim``.
        reference: The streaming reference.
        axes: Selected axes, e.g. ``"xz"``; default all.
    """

    _reference_types = (StreamingReference,)
    reference: StreamingReference  # type: ignore[assignment]

    def __init__(
        self, robot: Robot, reference: StreamingReference, axes: str | None = None
    ) -> None:
        super().__init__(robot, reference, axes)  # type: ignore[arg-type]

    def __repr__(self) -> str:
        return f"StreamingPositionTask(robot={self.robot!r}, reference={self.reference!r})"

    def observe(self, t: float) -> None:
        """The task clock reached t: the reference takes the replayed targets up to t."""
        self.reference.observe(t)

    def reference_evaluations(self) -> tuple[Evaluation, ...]:
        """None: a push changes the reference, so no table of its samples may be kept."""
        return ()

    def progress(self, t: float) -> float:
        """Fraction of the duration done at task time t, 0..1."""
        return super(PositionTask, self).progress(t)

    def check_workspace(self, samples: int = 2001) -> None:
        """Raise :class:`WorkspaceError` at the first replayed target out of reach."""
        _check_stream_reachable(self.robot, self.reference)

    def latest_target(self, t: float) -> tuple[FloatArray, FloatArray | None]:
        """The raw target in force at t: position ``(dim,)``, and no rotation (None)."""
        position, _ = self.reference.targets(t)
        return position, None

    def target_error_norms(self, q: FloatArray, t: ArrayLike) -> FloatArray | None:
        """``‖target(t) − f(q)‖`` [m] on the selected axes: against the raw latest target."""
        target = self.reference.targets(t)[0]
        rows = list(self._rows)
        return np.linalg.norm((target - self.robot.position(q))[..., rows], axis=-1)


class StreamingPoseTask(PoseTask):
    """Track the end-effector pose along a :class:`StreamingReference` with an orientation.

    Args:
        robot: Kinematics with frame poses.
        reference: The streaming reference (built with a rotation).
        axes: Position rows kept; ``None`` all, ``""`` none.
        rotation_axes: Rotation rows kept (world axes); ``None`` all, ``""`` none.
    """

    _position_types = (StreamingReference,)
    position: StreamingReference  # type: ignore[assignment]

    def __init__(
        self,
        robot: PoseRobot,
        reference: StreamingReference,
        axes: str | None = None,
        rotation_axes: str | None = None,
    ) -> None:
        if not isinstance(reference, StreamingReference) or reference.orientation is None:
            raise InvalidInputError(
                f"reference must be a StreamingReference built with a rotation, got {reference!r}"
            )
        super().__init__(robot, reference, reference.orientation, axes, rotation_axes)  # type: ignore[arg-type]

    def __repr__(self) -> str:
        return f"StreamingPoseTask(robot={self.robot!r}, reference={self.position!r})"

    def observe(self, t: float) -> None:
        """The task clock reached t: the reference takes the replayed targets up to t."""
        self.position.observe(t)

    def reference_evaluations(self) -> tuple[Evaluation, ...]:
        """None: a push changes the reference, so no table of its samples may be kept."""
        return ()

    def check_workspace(self, samples: int = 2001) -> None:
        """Raise :class:`WorkspaceError` at the first replayed target out of reach."""
        _check_stream_reachable(self.robot, self.position)

    def latest_target(self, t: float) -> tuple[FloatArray, FloatArray | None]:
        """The raw target in force at t: position ``(3,)`` and rotation ``(3, 3)``."""
        return self.position.targets(t)

    def target_error_norms(self, q: FloatArray, t: ArrayLike) -> FloatArray | None:
        """``‖target(t) − p(q)‖`` [m]: the position error against the raw latest target."""
        target = self.position.targets(t)[0]
        p, _ = self.robot.frame_pose(q)
        return np.linalg.norm(target - p, axis=-1)
