r"""Forward kinematics and world Jacobians of many configurations at once, in NumPy.

The optimised twin of Pinocchio's ``computeJointJacobians`` for the collision bodies
(:class:`~predik.collision.urdf.UrdfBodies`), which need every joint's placement and world
Jacobian at each of a cycle's predicted configurations. Pinocchio computes one configuration
in a microsecond or so, but reading its results into NumPy costs several more per
configuration; here the configurations go through the chain together, so the cost hardly
grows with their number. Pinocchio stays the reference: the tests compare the two.

Every joint j (single-axis, as :class:`~predik.robots.pinocchio.PinocchioRobot` admits) moves
its frame relative to its parent's by the constant placement :math:`P_j` followed by its motion
about or along the unit axis a (its motion subspace in its own frame):

.. math::  {}^{0}M_j(q) = {}^{0}M_{\lambda(j)}\; P_j\; X_j(q_j), \qquad
    X_j(q) = C_j + \cos q\,A_j + \sin q\,B_j + q\,D_j,

with, for a revolute (or continuous) joint and K = [a]×, Rodrigues' :math:`R = I + \sin q\,K +
(1 - \cos q)K^2`: :math:`C = \mathrm{diag}(I + K^2, 1)`, :math:`A = \mathrm{diag}(-K^2, 0)`,
:math:`B = \mathrm{diag}(K, 0)`, D = 0; for a prismatic joint C = I, A = B = 0 and D the
translation a. The world Jacobian (Pinocchio's ``data.J``: each joint's twist at the world
origin, world axes) has the column :math:`(o_j \times \omega_j,\ \omega_j)`, ω_j = R_j a, for a
revolute joint and :math:`(R_j a,\ 0)` for a prismatic one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from .. import compiled as _compiled
from ..exceptions import RobotModelError
from ..tasks.orientation import skew
from ..validation import FloatArray


class JointChain:
    """Every joint's world placement and Jacobian, batched over configurations.

    Args:
        model: A Pinocchio model whose joints each have one velocity coordinate (mimic joints
            are refused: their motion follows another joint's, which this does not model).
        compiled: Compute :meth:`frames` by :func:`predik.compiled.chain_frames` where numba
            is installed; False: the NumPy code, the reference.

    Attributes:
        compiled: Whether :meth:`frames` runs the compiled kernel.
    """

    def __init__(self, model: Any, compiled: bool = True) -> None:
        import pinocchio as pin

        count = int(model.njoints)
        self.n_joints = int(model.nv)
        self.parents = [int(model.parents[j]) for j in range(count)]
        self.columns = np.zeros(count, dtype=int)  # joint j's column in q (its velocity index)
        basis = np.zeros((count, 4, 4, 4))  # per joint: P C, P A, P B, P D (rows of 4 × 4)
        basis[0, 0] = np.eye(4)  # the universe: the identity, whatever q
        self._revolute = np.zeros(count, dtype=bool)
        self._axes = np.zeros((count, 3))
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        for j in range(1, count):
            joint = model.joints[j]
            if int(joint.nv) != 1 or "Mimic" in joint.shortname():
                raise RobotModelError(
                    f"joint {model.names[j]!r} ({joint.shortname()}) is not a single-axis "
                    "joint of its own; its kinematics need Pinocchio"
                )
            self.columns[j] = int(joint.idx_v)
            local = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL)
            subspace = np.asarray(local, dtype=float).reshape(6, -1)[:, self.columns[j]]
            linear, angular = subspace[:3], subspace[3:]
            motion = np.zeros((4, 4, 4))  # C, A, B, D
            if np.linalg.norm(angular) > 0.5:  # revolute: a unit axis through the origin
                axis = angular / np.linalg.norm(angular)
                K = skew(axis)
                motion[0, :3, :3], motion[0, 3, 3] = np.eye(3) + K @ K, 1.0
                motion[1, :3, :3], motion[2, :3, :3] = -K @ K, K
                self._revolute[j] = True
            else:  # prismatic
                axis = linear / np.linalg.norm(linear)
                motion[0] = np.eye(4)
                motion[3, :3, 3] = axis
            self._axes[j] = axis
            basis[j] = np.asarray(model.jointPlacements[j].homogeneous) @ motion
        self._basis = basis.reshape(count, 4, 16)
        self._count = count
        self._serial = all(self.parents[j] == j - 1 for j in range(1, count))  # one branch
        self.compiled = compiled and _compiled.AVAILABLE
        self._parents = np.array(self.parents, dtype=np.intp)
        self._columns = self.columns.astype(np.intp)
        self._local_axes = np.ascontiguousarray(self._axes)
        self.revolute: npt.NDArray[np.bool_] = np.zeros(self.n_joints, dtype=bool)
        """Per column of q: whether its joint turns (else it slides)."""
        self.revolute[self.columns[1:]] = self._revolute[1:]
        if self.compiled:  # compile (or load numba's cache) now, not in a control cycle
            self.frames(np.zeros((1, self.n_joints)))

    def frames(self, q: FloatArray) -> FloatArray:
        """The joints' world placements ``(m, J, 4, 4)`` (joint 0, the universe: identity).

        Args:
            q: Configurations ``(m, n)`` in predik's coordinates (a continuous joint's angle).
        """
        if self.compiled:
            frames = np.empty((q.shape[0], self._count, 4, 4))
            _compiled.chain_frames(self._angles(q), self._parents, self._basis, frames)
            return frames
        return self.frames_plain(q)

    def frames_plain(self, q: FloatArray) -> FloatArray:
        """:meth:`frames` in NumPy (the compiled kernel's reference)."""
        m, count = q.shape[0], self._count
        angles = q[:, self.columns[1:]]  # (m, J - 1)
        weights = np.empty((m, count - 1, 1, 4))  # 1, cos q, sin q, q
        weights[..., 0, 0] = 1.0
        np.cos(angles, out=weights[..., 0, 1])
        np.sin(angles, out=weights[..., 0, 2])
        weights[..., 0, 3] = angles
        frames = np.empty((m, count, 4, 4))
        frames[:, 0] = np.eye(4)
        # P_j X_j(q_j), then the products along the chain
        frames[:, 1:] = (weights @ self._basis[1:]).reshape(m, count - 1, 4, 4)
        if self._serial:  # oM_j = X_1 … X_j: prefix products, log2(J) batched steps
            step = 1
            while step < count - 1:
                frames[:, 1 + step :] = frames[:, 1 : count - step] @ frames[:, 1 + step :]
                step *= 2
        else:
            parents = self.parents
            for j in range(2, count):
                if parents[j]:
                    frames[:, j] = frames[:, parents[j]] @ frames[:, j]
        return frames

    def capsule_motions(
        self,
        q: FloatArray,
        joints: npt.NDArray[np.int_],
        ends: FloatArray,
        start: FloatArray,
        end: FloatArray,
        axes: FloatArray,
        origins: FloatArray,
    ) -> None:
        """Axes of capsules on the joints and the joints' motions, by the compiled kernel.

        Writes ``start`` and ``end`` ``(m, B, 3)``: the world ends of segments attached to
        pinocchio joints ``joints`` ``(B,)`` at ``ends`` ``(B, 2, 3)`` in their frames, and
        :meth:`motions` into ``axes`` and ``origins``. Only with :attr:`compiled` (its NumPy
        twin is :meth:`frames_plain`, :meth:`motions` and the bodies' own axes).
        """
        if not self.compiled:
            raise RobotModelError("capsule_motions needs the compiled chain (numba, compiled=True)")
        m = q.shape[0]
        _compiled.chain_motions(
            self._angles(q),
            self._parents,
            self._basis,
            self._local_axes,
            self._columns,
            np.ascontiguousarray(joints, dtype=np.intp),
            ends,
            np.empty((m, self._count, 4, 4)),
            start,
            end,
            axes,
            origins,
        )

    def _angles(self, q: FloatArray) -> FloatArray:
        """Each joint's coordinate ``(m, J - 1)``, as the kernels take it (a float copy)."""
        return np.ascontiguousarray(q[:, self.columns[1:]], dtype=float)

    def motions(self, frames: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Per column of q, its joint's world axis ω_j = R_j a and origin o_j, ``(m, n, 3)``."""
        axes = np.empty((frames.shape[0], self.n_joints, 3))
        origins = np.empty_like(axes)
        columns = self.columns[1:]
        axes[:, columns] = (frames[:, 1:, :3, :3] @ self._axes[1:, :, None])[..., 0]
        origins[:, columns] = frames[:, 1:, :3, 3]
        return axes, origins

    def world_jacobians(self, frames: FloatArray) -> FloatArray:
        """Pinocchio's ``data.J`` of each configuration, ``(m, 6, n)``, from :meth:`frames`."""
        m = frames.shape[0]
        axes = (frames[:, 1:, :3, :3] @ self._axes[1:, :, None])[..., 0]  # (m, J - 1, 3): R_j a
        origins = frames[:, 1:, :3, 3]
        skew = (origins @ _SKEW).reshape(*origins.shape, 3)  # [o_j]×
        moment = (skew @ axes[..., None])[..., 0]  # o_j × ω_j
        jacobians = np.zeros((m, 6, self.n_joints))
        revolute, columns = self._revolute[1:], self.columns[1:]
        if revolute.all():
            jacobians[:, :3, columns] = moment.transpose(0, 2, 1)
            jacobians[:, 3:, columns] = axes.transpose(0, 2, 1)
        else:
            linear = np.where(revolute[:, None], moment, axes)
            jacobians[:, :3, columns] = linear.transpose(0, 2, 1)
            jacobians[:, 3:, columns] = (axes * revolute[:, None]).transpose(0, 2, 1)
        return jacobians


_SKEW = skew(np.eye(3)).reshape(3, 9)  # o @ _SKEW: [o]× flattened, (3, 9)
