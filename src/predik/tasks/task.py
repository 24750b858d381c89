"""Tasks: what the controllers need from a Cartesian objective, batched over configurations.

A task has m rows. It gives the task Jacobian J(q) of (2), the error between the reference and
the current configuration (for the CLIK feedback of docs/design.md, "Task-space feedback
(CLIK)"), the feed-forward velocity ẋ_d(t) of (32)–(33), the acceleration ẍ_d(t) and the bias
J̇q̇ of (4).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError, WorkspaceError
from ..robots.base import Robot, position_and_jacobian
from ..validation import FloatArray, as_float_array
from .reference import CartesianReference

_AXES = "xyz"
Evaluation = Callable[[FloatArray], tuple[FloatArray, FloatArray]]  # a reference at times t


class Task(ABC):
    """Base class of the tasks the controllers track.

    Attributes:
        dim: Number m of task rows.
        duration: Duration of the reference [s].
        position_rows: Indices of the rows measured in metres.
        orientation_rows: Indices of the rows measured in radians.
    """

    dim: int
    duration: float
    position_rows: tuple[int, ...]
    orientation_rows: tuple[int, ...] = ()

    @abstractmethod
    def jacobian(self, q: FloatArray) -> FloatArray:
        """J(q), shape ``(..., m, n)``."""

    @abstractmethod
    def error(self, q: FloatArray, t: ArrayLike) -> FloatArray:
        """Reference minus actual, ``x_d(t) ⊖ f(q)``, shape ``(..., m)``."""

    @abstractmethod
    def desired_velocity(self, t: ArrayLike) -> FloatArray:
        """ẋ_d(t), shape ``(*t.shape, m)``."""

    @abstractmethod
    def desired_acceleration(self, t: ArrayLike) -> FloatArray:
        """ẍ_d(t), shape ``(*t.shape, m)``."""

    @abstractmethod
    def bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """J̇(q, q̇) q̇, shape ``(..., m)``."""

    def cycle_terms(
        self, configurations: FloatArray, sigma: float, offsets: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """What one predictive cycle needs from the task, in one call.

        Args:
            configurations: ``[q0; q̂_1; …; q̂_c]``, shape ``(c + 1, n)``: the measured joint
                positions, then the linearisation points of (33) at the control instants.
            sigma: Task clock σ [s] of the cycle.
            offsets: Times after σ of the control instants [s], shape ``(c,)``.

        Returns:
            The error ``x_d(σ) ⊖ f(q0)``, shape ``(m,)``; the feed-forward velocities
            ``ẋ_d(σ + offsets)`` of (33), shape ``(c, m)``; the Jacobians ``J(q̂_i)``,
            shape ``(c, m, n)``.

        Raises:
            InvalidInputError: If σ is NaN or infinite.

        The default calls :meth:`error`, :meth:`desired_velocity` and :meth:`jacobian`; tasks
        override it to evaluate their reference once at the c + 1 instants and the kinematics in
        one pass.
        """
        check_clock(sigma)
        q0, q_lin = configurations[0], configurations[1:]
        return self.error(q0, sigma), self.desired_velocity(sigma + offsets), self.jacobian(q_lin)

    def reference_evaluations(self) -> tuple[Evaluation, ...]:
        """The task's references as unvalidated evaluations at an array of times.

        A cycle on the sample grid may read them from tables of the samples k T
        (:class:`~predik.tasks.reference.SampledReference`, kept by the cycle's workspace) and
        pass the values to :meth:`cycle_terms_from_samples`. The default, no evaluation, makes
        the workspace evaluate the task through :meth:`cycle_terms`. The evaluations are bound
        methods of the references: they compare unequal once a reference is replaced, which
        tells a workspace to make its tables again.
        """
        return ()

    def cycle_terms_from_samples(
        self,
        configurations: FloatArray,
        samples: tuple[tuple[FloatArray, FloatArray], ...],
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`cycle_terms` from the references' samples at σ and at σ + offsets.

        Args:
            configurations: ``[q0; q̂_1; …; q̂_c]``, shape ``(c + 1, n)``.
            samples: For each of :meth:`reference_evaluations`, its value at σ and its rates
                at the control instants σ + b_i, shape ``(c, …)``.
        """
        raise NotImplementedError(f"{type(self).__name__} has no reference evaluations")

    def observe(self, t: float) -> None:  # noqa: B027 - optional hook
        """The controller's task clock reached t [s] (called at the start of every cycle).

        The default does nothing; a streaming task takes the targets of its recorded stream
        stamped up to t (:mod:`predik.tasks.streaming`).
        """

    def target_error_norms(self, q: FloatArray, t: ArrayLike) -> FloatArray | None:
        """Position error [m] against the raw targets of a stream, per sample; None: no stream.

        The metrics' ``target_error_*`` (:mod:`predik.tasks.streaming`); the default, None,
        leaves them out.
        """
        return None

    def check_workspace(self) -> None:  # noqa: B027 - optional hook
        """Raise :class:`~predik.exceptions.WorkspaceError` if the reference leaves reach.

        The default checks nothing.
        """

    def progress(self, t: float) -> float:
        """Fraction of the task done at task time t [s], 0..1: here the fraction of its duration.

        Tasks along a path give the fraction of the path instead (:meth:`PositionTask.progress`).
        """
        return float(np.clip(t / self.duration, 0.0, 1.0)) if self.duration > 0 else 1.0

    def error_norms(self, q: FloatArray, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Norms of the position error [m] and of the orientation error [rad] per sample."""
        e = self.error(q, t)
        pos = np.linalg.norm(e[..., list(self.position_rows)], axis=-1)
        rot = np.linalg.norm(e[..., list(self.orientation_rows)], axis=-1)
        return pos, rot


def check_clock(sigma: float) -> None:
    """Raise the message of ``as_float_array("t", σ)`` if the scalar time σ is not finite."""
    if not math.isfinite(sigma):
        if math.isnan(sigma):
            raise InvalidInputError("t contains NaN at index ()")
        raise InvalidInputError("t must be finite, got inf at index ()")


def instants(sigma: float, offsets: FloatArray) -> FloatArray:
    """``[σ, σ + offsets]``, shape ``(c + 1,)``: the instants of one cycle's reference."""
    times = np.empty(offsets.shape[0] + 1)
    times[0] = sigma
    np.add(sigma, offsets, out=times[1:])
    return times


def parse_axes(axes: str | None, dim: int) -> tuple[int, ...]:
    """Turn an axis selection such as ``"xz"`` into row indices; ``None`` selects all."""
    if axes is None:
        return tuple(range(dim))
    if (
        not isinstance(axes, str)
        or not axes
        or any(a not in _AXES[:dim] for a in axes)
        or len(set(axes)) != len(axes)
    ):
        raise InvalidInputError(f"axes must be distinct letters of {_AXES[:dim]!r}, got {axes!r}")
    return tuple(_AXES.index(a) for a in axes)


class PositionTask(Task):
    """Track the end-effector position of ``robot`` along ``reference``.

    Args:
        robot: Kinematics, whose ``position_dim`` equals ``reference.dim``.
        reference: The Cartesian reference x_d(t).
        axes: Selected axes, e.g. ``"xz"``; default all.
    """

    _reference_types: tuple[type, ...] = (CartesianReference,)  # a subclass's references

    def __init__(self, robot: Robot, reference: CartesianReference, axes: str | None = None):
        if not isinstance(reference, self._reference_types):
            raise InvalidInputError(
                f"reference must be a {self._reference_types[0].__name__}, got "
                f"{type(reference).__name__}"
            )
        if reference.dim != robot.position_dim:
            raise InvalidInputError(
                f"reference has dimension {reference.dim} but the robot's end-effector position "
                f"has dimension {robot.position_dim}"
            )
        self.robot = robot
        self.reference = reference
        self._rows = parse_axes(axes, robot.position_dim)
        self._all_rows = self._rows == tuple(range(robot.position_dim))  # no row selection
        self.dim = len(self._rows)
        self.position_rows = tuple(range(self.dim))
        self.duration = reference.duration

    def __repr__(self) -> str:
        return f"PositionTask(robot={self.robot!r}, reference={self.reference!r})"

    def jacobian(self, q: FloatArray) -> FloatArray:
        """Rows of the position Jacobian, shape ``(..., m, n)``."""
        J = self.robot.position_jacobian(q)
        return J if self._all_rows else J[..., self._rows, :]

    def error(self, q: FloatArray, t: ArrayLike) -> FloatArray:
        """``x_d(t) - f(q)`` on the selected axes."""
        x_d = self.reference.evaluate(t)[0]
        return (x_d - self.robot.position(q))[..., self._rows]

    def desired_velocity(self, t: ArrayLike) -> FloatArray:
        """ẋ_d(t) on the selected axes."""
        return self.reference.evaluate(t)[1][..., self._rows]

    def cycle_terms(
        self, configurations: FloatArray, sigma: float, offsets: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Error at σ, ẋ_d at σ + offsets and J(q̂_i): one reference and one kinematic pass.

        See :meth:`Task.cycle_terms`; x_d and ẋ_d come from
        :meth:`~predik.tasks.reference.CartesianReference.position_and_velocity` at the
        c + 1 instants ``[σ, σ + offsets]``, f(q0) and J(q̂_i) from the robot's
        ``position_and_jacobian`` at the c + 1 configurations.
        """
        check_clock(sigma)
        p, v = self.reference.position_and_velocity(instants(sigma, offsets))
        return self._linearized(configurations, p[0], v[1:])

    def reference_evaluations(self) -> tuple[Evaluation, ...]:
        """``(reference.position_and_velocity,)``: x_d and ẋ_d at an array of times."""
        return (self.reference.position_and_velocity,)

    def cycle_terms_from_samples(
        self,
        configurations: FloatArray,
        samples: tuple[tuple[FloatArray, FloatArray], ...],
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`cycle_terms` from x_d(σ) and ẋ_d(σ + b_i), one kinematic pass."""
        ((position, velocity),) = samples
        return self._linearized(configurations, position, velocity)

    def _linearized(
        self, configurations: FloatArray, position: FloatArray, velocity: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Error ``x_d(σ) - f(q0)``, ẋ_d and J(q̂_i) on the selected axes, one kinematic pass."""
        x, J = position_and_jacobian(self.robot, configurations)
        error = position - x[0]
        if self._all_rows:
            return error, velocity, J[1:]
        rows = list(self._rows)
        return error[rows], velocity[:, rows], J[1:, rows, :]

    def progress(self, t: float) -> float:
        """Fraction of the path done at task time t [s]: the timing law's s(t), 0..1."""
        return float(self.reference.timing(t)[0])

    def desired_acceleration(self, t: ArrayLike) -> FloatArray:
        """ẍ_d(t) on the selected axes."""
        return self.reference.evaluate(t)[2][..., self._rows]

    def bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """J̇q̇ on the selected axes."""
        return self.robot.position_bias_acceleration(q, qd)[..., self._rows]

    def check_workspace(self, samples: int = 2001) -> None:
        """Raise :class:`WorkspaceError` at the first sampled reference point out of reach."""
        check_reference_reachable(self.robot, self.reference, samples)


def check_reference_reachable(
    robot: Robot, reference: CartesianReference, samples: int = 2001
) -> None:
    """Raise :class:`WorkspaceError` at the first of ``samples`` reference points out of reach.

    Args:
        robot: Kinematics (its ``workspace_contains`` is a necessary condition).
        reference: The position reference.
        samples: Evenly spaced instants over the duration.
    """
    times = np.linspace(0.0, reference.duration, samples)
    points = reference.evaluate(times)[0]
    inside = np.asarray(robot.workspace_contains(points), dtype=bool)
    if not inside.all():
        i = int(np.argmin(inside))
        raise WorkspaceError(
            f"the reference leaves the workspace of {robot!r}: at t = {times[i]:.4g} s "
            f"it asks for the point {np.round(points[i], 6).tolist()}"
        )


def check_initial_error(
    task: Task, q0: ArrayLike, tolerance: float = 1e-3, t0: float = 0.0
) -> None:
    """Raise if the task's reference at ``t0`` is not met by the initial configuration ``q0``.

    Args:
        task: The task.
        q0: Initial joint positions, shape ``(n,)``.
        tolerance: Largest accepted error norm (metres and radians alike).
        t0: Time of the initial state [s].
    """
    q = as_float_array("q0", q0, (None,))
    error = task.error(q, t0)
    norm = float(np.linalg.norm(error))
    if norm > tolerance:
        raise WorkspaceError(
            f"the initial configuration q0 = {np.round(q, 6).tolist()} misses the task's start by "
            f"{norm:.4g} (tolerance {tolerance:g}); the error is {np.round(error, 6).tolist()}"
        )
