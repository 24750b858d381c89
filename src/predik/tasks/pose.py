r"""The full-pose task (6 rows): end-effector position and orientation on SO(3).

Frame convention (Pinocchio's ``LOCAL_WORLD_ALIGNED``, at the end-effector origin, world axes):

.. math::
    e(q, t) = \begin{bmatrix} p_d(t) - p(q) \\ \operatorname{Log}(R_d(t)\,R(q)^T) \end{bmatrix},
    \qquad
    J(q) = \begin{bmatrix} J_v(q) \\ J_\omega(q) \end{bmatrix},
    \qquad
    \dot x_d = \begin{bmatrix} \dot p_d \\ \omega_d \end{bmatrix},

so ``R_d = Exp(e_ω) R``: the orientation error is the world-axes rotation vector [rad] that
carries the actual frame onto the reference. The task rows of (32)-(33) impose
``J_ω q̇ = ω_d (+ K e_ω)``, the standard angle-axis CLIK: exact tracking (e = 0, ω = ω_d) keeps
e = 0, and the error decays at rate K for small errors. pink and mink write the same error in
the frame's local axes (``Log(T_dᵀ T)``); the two agree up to the rotation R(q) of the axes.

An axis selection keeps some rows: ``axes`` among "xyz" for the position, ``rotation_axes``
among "xyz" for the rotation about the world axes (a rotation selection is meaningful for
small errors, where the components of Log decouple).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..robots.base import Robot
from ..validation import FloatArray
from .orientation import FixedOrientation, OrientationReference, so3_log, so3_log_one
from .reference import CartesianReference
from .task import (
    Evaluation,
    Task,
    check_clock,
    check_reference_reachable,
    instants,
    parse_axes,
)


@runtime_checkable
class PoseRobot(Robot, Protocol):
    """A :class:`~predik.robots.base.Robot` that also gives the frame's full pose."""

    def frame_pose(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Position ``(..., 3)`` [m] and rotation matrix ``(..., 3, 3)`` in the world."""
        ...

    def frame_jacobian(self, q: FloatArray) -> FloatArray:
        """``[J_v; J_ω]`` in world axes at the frame origin, ``(..., 6, n)``."""
        ...

    def frame_bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """``J̇ q̇ = [p̈; ω̇]`` at q̈ = 0, ``(..., 6)``."""
        ...


def _selection(axes: str | None, name: str) -> tuple[int, ...]:
    """Rows of "xyz" selected by ``axes`` (``None``: all, ``""``: none)."""
    if axes == "":
        return ()
    try:
        return parse_axes(axes, 3)
    except InvalidInputError as error:
        raise InvalidInputError(
            f"{name} must be distinct letters of 'xyz' (or '' for none), got {axes!r}"
        ) from error


class PoseTask(Task):
    """Track the end-effector pose: position along ``position``, orientation along ``orientation``.

    Args:
        robot: Kinematics with frame poses (e.g. :class:`~predik.robots.pinocchio.PinocchioRobot`).
        position: The position reference p_d(t), 3-D.
        orientation: The orientation reference R_d(t), or a rotation matrix held fixed.
        axes: Position rows kept, e.g. ``"xz"``; ``None`` all, ``""`` none.
        rotation_axes: Rotation rows kept (world axes); ``None`` all, ``""`` none.

    Attributes:
        dim: Number m of rows (position rows first, then rotation rows).
        position_rows: Indices of the rows in metres.
        orientation_rows: Indices of the rows in radians.
        duration: The longer of the two references' durations [s].
    """

    _position_types: tuple[type, ...] = (CartesianReference,)  # a subclass's references

    def __init__(
        self,
        robot: PoseRobot,
        position: CartesianReference,
        orientation: OrientationReference | ArrayLike,
        axes: str | None = None,
        rotation_axes: str | None = None,
    ) -> None:
        if not isinstance(robot, PoseRobot):
            raise InvalidInputError(
                "robot must give frame poses and 6-row Jacobians (frame_pose, frame_jacobian, "
                f"frame_bias_acceleration), got {type(robot).__name__}"
            )
        if not isinstance(position, self._position_types):
            raise InvalidInputError(
                f"position must be a {self._position_types[0].__name__}, got "
                f"{type(position).__name__}"
            )
        if position.dim != 3:
            raise InvalidInputError(
                f"position must be a 3-D reference, got dimension {position.dim}"
            )
        if not isinstance(orientation, OrientationReference):
            orientation = FixedOrientation(orientation)
        self.robot = robot
        self.position = position
        self.orientation = orientation
        linear = _selection(axes, "axes")
        angular = _selection(rotation_axes, "rotation_axes")
        if not linear and not angular:
            raise InvalidInputError("axes and rotation_axes must not both be empty")
        self._rows = np.array(linear + tuple(3 + i for i in angular), dtype=int)
        self._linear, self._angular = list(linear), list(angular)
        self._all_rows = self._rows.size == 6  # no row selection: no fancy-index copies
        self.dim = int(self._rows.size)
        self.position_rows = tuple(range(len(linear)))
        self.orientation_rows = tuple(range(len(linear), self.dim))
        self.duration = max(position.duration, orientation.duration)

    def __repr__(self) -> str:
        return (
            f"PoseTask(robot={self.robot!r}, position={self.position!r}, "
            f"orientation={self.orientation!r})"
        )

    def jacobian(self, q: FloatArray) -> FloatArray:
        """Selected rows of ``[J_v; J_ω]``, shape ``(..., m, n)``."""
        J = self.robot.frame_jacobian(q)
        return J if self._all_rows else J[..., self._rows, :]

    def error(self, q: FloatArray, t: ArrayLike) -> FloatArray:
        """``[p_d − p; Log(R_d Rᵀ)]`` on the selected rows [m, rad], shape ``(..., m)``."""
        p, R = self.robot.frame_pose(q)
        p_d = self.position.evaluate(t)[0]
        R_d = self.orientation.evaluate(t)[0]
        rotation = so3_log(R_d @ np.swapaxes(R, -1, -2))
        linear = (p_d - p)[..., self._linear]
        return np.concatenate((linear, rotation[..., self._angular]), axis=-1)

    def desired_velocity(self, t: ArrayLike) -> FloatArray:
        """``[ṗ_d; ω_d]`` on the selected rows [m/s, rad/s]."""
        v = self.position.evaluate(t)[1][..., self._linear]
        w = self.orientation.evaluate(t)[1][..., self._angular]
        return np.concatenate((v, w), axis=-1)

    def cycle_terms(
        self, configurations: FloatArray, sigma: float, offsets: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Error at σ, ``[ṗ_d; ω_d]`` at σ + offsets and J(q̂_i).

        See :meth:`~predik.tasks.task.Task.cycle_terms`. One forward kinematics at q0 and one
        scalar log map give the error; both references are evaluated once, at
        ``[σ, σ + offsets]``.
        """
        check_clock(sigma)
        times = instants(sigma, offsets)
        p_d, v = self.position.position_and_velocity(times)
        R_d, w = self.orientation.rotation_and_rate(times)
        return self._linearized(configurations, p_d[0], R_d[0], v[1:], w[1:])

    def reference_evaluations(self) -> tuple[Evaluation, ...]:
        """``(p_d, ṗ_d)`` and ``(R_d, ω_d)`` of the two references at an array of times."""
        return (self.position.position_and_velocity, self.orientation.rotation_and_rate)

    def cycle_terms_from_samples(
        self,
        configurations: FloatArray,
        samples: tuple[tuple[FloatArray, FloatArray], ...],
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`cycle_terms` from the samples of both references at σ and σ + b_i."""
        (p_d, v), (R_d, w) = samples
        return self._linearized(configurations, p_d, R_d, v, w)

    def _linearized(
        self,
        configurations: FloatArray,
        p_d: FloatArray,
        R_d: FloatArray,
        v: FloatArray,
        w: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``[p_d - p; Log(R_d Rᵀ)]`` at q0, ``[ṗ_d; ω_d]`` and J(q̂_i), on the selected rows."""
        p, R = self.robot.frame_pose(configurations[0])
        full = np.empty(6)
        np.subtract(p_d, p, out=full[:3])
        full[3:] = so3_log_one(R_d @ R.T)
        feedforward = np.empty((v.shape[0], 6))
        feedforward[:, :3] = v
        feedforward[:, 3:] = w
        jacobian = self.jacobian(configurations[1:])
        if self._all_rows:
            return full, feedforward, jacobian
        return full[self._rows], feedforward[:, self._rows], jacobian

    def desired_acceleration(self, t: ArrayLike) -> FloatArray:
        """``[p̈_d; ω̇_d]`` on the selected rows [m/s², rad/s²]."""
        a = self.position.evaluate(t)[2][..., self._linear]
        alpha = self.orientation.evaluate(t)[2][..., self._angular]
        return np.concatenate((a, alpha), axis=-1)

    def bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """Selected rows of ``J̇ q̇``."""
        return self.robot.frame_bias_acceleration(q, qd)[..., self._rows]

    def check_workspace(self, samples: int = 2001) -> None:
        """Raise :class:`WorkspaceError` at the first sampled position out of reach."""
        check_reference_reachable(self.robot, self.position, samples)
