r"""Orientation references R_d(t) on SO(3): held fixed, or slerp-interpolated with a timing law.

Angular velocities and accelerations are in world coordinates (the frame convention of
:mod:`predik.tasks.pose`). The maps are vectorised over leading axes:

.. math::
    \operatorname{Exp}(w) = I + \frac{\sin\theta}{\theta} [w]_\times
        + \frac{1 - \cos\theta}{\theta^2} [w]_\times^2, \quad \theta = \|w\|,

and :func:`so3_log` is its inverse on rotation angles in [0, π].
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, readonly
from .timing import TimingLaw


def skew(w: FloatArray) -> FloatArray:
    """``[w]×`` with ``[w]× v = w × v``, shape ``(..., 3, 3)``."""
    w = np.asarray(w, dtype=float)
    zero = np.zeros(w.shape[:-1])
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    rows = (
        np.stack((zero, -z, y), axis=-1),
        np.stack((z, zero, -x), axis=-1),
        np.stack((-y, x, zero), axis=-1),
    )
    return np.stack(rows, axis=-2)


def so3_exp(w: ArrayLike) -> FloatArray:
    """Rotation matrices ``Exp(w)`` ``(..., 3, 3)`` of rotation vectors ``w`` [rad] ``(..., 3)``."""
    w = np.asarray(w, dtype=float)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    K = skew(w)
    return np.eye(3) + a * K + b * (K @ K)


def so3_log(R: ArrayLike) -> FloatArray:
    """Rotation vectors ``Log(R)`` [rad] of rotation matrices, ``(..., 3, 3)`` → ``(..., 3)``.

    The angle is ``atan2(‖v‖/2, (tr R − 1)/2)`` with ``v`` the vee of ``R − Rᵀ`` (accurate near
    0); beyond π/2 the axis is read from the symmetric part of R (accurate near π).
    """
    R = np.asarray(R, dtype=float)
    v = np.stack(
        (R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]),
        axis=-1,
    )
    sin = 0.5 * np.linalg.norm(v, axis=-1)
    cos = np.clip(0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    theta = np.arctan2(sin, cos)
    # Small and medium angles: w = θ v / (2 sin θ).
    small = sin < 1e-8
    scale = np.where(small, 0.5 + theta**2 / 12.0, 0.5 * theta / np.where(small, 1.0, sin))
    w_direct = scale[..., None] * v
    # Large angles: a aᵀ = (sym(R) − cos θ I) / (1 − cos θ); pick the best-conditioned column.
    sym = 0.5 * (R + np.swapaxes(R, -1, -2)) - cos[..., None, None] * np.eye(3)
    # (Only used where cos θ < 0: then 1 − cos θ ≥ 1 and the largest diagonal entry is ≥ 1/3;
    # the guards keep the unused branch finite.)
    sym = sym / np.where(cos < 0.0, 1.0 - cos, 1.0)[..., None, None]
    diagonal = np.diagonal(sym, axis1=-2, axis2=-1)
    k = np.argmax(diagonal, axis=-1)
    column = np.take_along_axis(sym, k[..., None, None], axis=-1)[..., 0]
    pivot = np.sqrt(np.maximum(np.take_along_axis(diagonal, k[..., None], axis=-1), 1e-3))
    axis = column / pivot
    sign = np.where(np.sum(axis * v, axis=-1) < 0.0, -1.0, 1.0)
    w_large = (sign * theta)[..., None] * axis
    return np.where((cos < 0.0)[..., None], w_large, w_direct)


def so3_log_one(R: FloatArray) -> FloatArray:
    """:func:`so3_log` of one rotation matrix ``(3, 3)``, in scalar arithmetic (hot path).

    The same formulas as :func:`so3_log` (its result up to rounding) without the array
    overhead; rotations by more than π/2 go through :func:`so3_log` itself.
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    cos = 0.5 * (r00 + r11 + r22 - 1.0)
    if cos < 0.0:
        return so3_log(R)
    cos = min(cos, 1.0)
    vx, vy, vz = r21 - r12, r02 - r20, r10 - r01
    sin = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(sin, cos)
    scale = 0.5 + theta * theta / 12.0 if sin < 1e-8 else 0.5 * theta / sin
    return np.array((scale * vx, scale * vy, scale * vz))


def rpy_matrix(rpy: ArrayLike) -> FloatArray:
    r"""The rotation of roll-pitch-yaw angles [rad]: :math:`R = R_z(y) R_y(p) R_x(r)`.

    The URDF's and Pinocchio's convention (``pinocchio.rpy.rpyToMatrix``).

    Args:
        rpy: ``(roll, pitch, yaw)`` [rad], shape ``(3,)``.
    """
    roll, pitch, yaw = as_float_array("rpy", rpy, (3,))
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return Rz @ Ry @ Rx


def as_rotation(name: str, value: ArrayLike, tolerance: float = 1e-6) -> FloatArray:
    """Check a rotation matrix (orthonormal, det +1 within ``tolerance``) and return a copy.

    The copy is re-orthonormalised (nearest rotation by SVD) so that small rounding in a user's
    input does not leak into the error.

    Raises:
        InvalidInputError: If the shape is not (3, 3) or the matrix is not a rotation.
    """
    matrix = as_float_array(name, value, (3, 3))
    largest = float(np.abs(matrix).max())
    if largest > 1.0 + tolerance:  # no rotation's entry; 1e308 would overflow R Rᵀ below
        raise InvalidInputError(
            f"{name} must be a rotation matrix (RᵀR = I, det R = +1), got "
            f"{matrix.tolist()}: an entry of magnitude {largest:g} lies outside [-1, 1]"
        )
    residual = float(np.abs(matrix @ matrix.T - np.eye(3)).max())
    if residual > tolerance or np.linalg.det(matrix) < 0.0:
        raise InvalidInputError(
            f"{name} must be a rotation matrix (RᵀR = I, det R = +1), got "
            f"{np.round(matrix, 6).tolist()} (|RRᵀ − I| = {residual:.3g}, "
            f"det = {np.linalg.det(matrix):.6g})"
        )
    u, _, vt = np.linalg.svd(matrix)
    return u @ vt


class OrientationReference(ABC):
    """An orientation reference R_d(t).

    Attributes:
        duration: Time after which the reference is constant [s] (0 for a fixed one).
    """

    duration: float

    @abstractmethod
    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """R_d ``(*t.shape, 3, 3)``, ω_d [rad/s] and ω̇_d [rad/s²] ``(*t.shape, 3)``, world axes."""

    def rotation_and_rate(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """R_d and ω_d only, without validation (per-cycle hot path); may be read-only views.

        ``t`` must be a finite float array. The default calls :meth:`evaluate`.
        """
        R, w, _ = self.evaluate(t)
        return R, w


class FixedOrientation(OrientationReference):
    """A constant orientation.

    Args:
        rotation: R_d, shape ``(3, 3)``.
    """

    duration = 0.0

    def __init__(self, rotation: ArrayLike) -> None:
        self.rotation = readonly(as_rotation("rotation", rotation))

    def __repr__(self) -> str:
        return f"FixedOrientation(rotation={np.round(self.rotation, 6).tolist()})"

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The constant rotation, zero angular velocity and acceleration."""
        shape = np.shape(np.asarray(t, dtype=float))
        zero = np.zeros((*shape, 3))
        return np.broadcast_to(self.rotation, (*shape, 3, 3)).copy(), zero, zero.copy()

    def rotation_and_rate(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The constant rotation as a read-only broadcast view, and zero angular velocity."""
        shape = np.shape(t)
        return np.broadcast_to(self.rotation, (*shape, 3, 3)), np.zeros((*shape, 3))


class SlerpOrientation(OrientationReference):
    r"""Geodesic from R_0 to R_1: :math:`R_d = R_0 \operatorname{Exp}(s(t)\,\varphi)`.

    With :math:`\varphi = \operatorname{Log}(R_0^T R_1)` (body axes of R_0) the angular velocity
    in world axes is :math:`\omega_d = R_0 \varphi\,\dot s` (a constant axis) and
    :math:`\dot\omega_d = R_0 \varphi\,\ddot s`.

    Args:
        start: R_0, shape ``(3, 3)``.
        end: R_1, shape ``(3, 3)``; the rotation R_0ᵀR_1 must be by less than π (else the
            geodesic is not unique).
        timing: Progress s(t); its duration is the duration of the reference.
    """

    def __init__(self, start: ArrayLike, end: ArrayLike, timing: TimingLaw) -> None:
        self.start = readonly(as_rotation("start", start))
        self.end = readonly(as_rotation("end", end))
        if not isinstance(timing, TimingLaw):
            raise InvalidInputError(f"timing must be a TimingLaw, got {type(timing).__name__}")
        self.timing = timing
        self.duration = timing.duration
        self.rotation_vector = readonly(so3_log(self.start.T @ self.end))
        if np.linalg.norm(self.rotation_vector) > np.pi - 1e-6:
            raise InvalidInputError(
                "start and end must differ by a rotation of less than π rad, got "
                f"{np.linalg.norm(self.rotation_vector):.6g} rad"
            )
        self._axis_world = readonly(self.start @ self.rotation_vector)

    def __repr__(self) -> str:
        return f"SlerpOrientation(rotation_vector={self.rotation_vector.tolist()}, {self.timing!r})"

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """R_d, ω_d and ω̇_d at times ``t``."""
        s, sd, sdd = self.timing(t)
        R = self.start @ so3_exp(s[..., None] * self.rotation_vector)
        return R, sd[..., None] * self._axis_world, sdd[..., None] * self._axis_world

    def rotation_and_rate(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """R_d and ω_d from the timing law's unvalidated ``progress_and_rate``."""
        s, sd = self.timing.progress_and_rate(t)
        R = self.start @ so3_exp(s[..., None] * self.rotation_vector)
        return R, sd[..., None] * self._axis_world
