r"""The n-link planar arm of the paper's Section 4, analytic and vectorised.

With absolute link angles :math:`\varphi_j = \sum_{i \le j} q_i`, the end effector is at
:math:`f(q) = \sum_j l_j [\cos\varphi_j, \sin\varphi_j]^T` and column i of the Jacobian is
:math:`\sum_{j \ge i} l_j [-\sin\varphi_j, \cos\varphi_j]^T` (a reversed cumulative sum).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidInputError
from ..validation import FloatArray, as_float_array, check_magnitude, readonly


class PlanarArm:
    """Serial planar arm with revolute joints, base at the origin.

    Args:
        link_lengths: Lengths ``l_1 … l_n`` [m], each positive.

    Attributes:
        n_joints: Number of joints n.
        position_dim: 2.
        link_lengths: Read-only copy of the lengths [m].
    """

    position_dim = 2

    def __init__(self, link_lengths: ArrayLike) -> None:
        lengths = as_float_array("link_lengths", link_lengths, (None,))
        if lengths.size == 0:
            raise InvalidInputError("link_lengths must have at least one link")
        if (lengths <= 0.0).any():
            i = int(np.argmax(lengths <= 0.0))
            raise InvalidInputError(
                f"link_lengths must be positive, got link_lengths[{i}] = {lengths[i]}"
            )
        check_magnitude("link_lengths", lengths, "m")  # 1e308 overflows the reach
        self.link_lengths = readonly(lengths)
        self.n_joints = int(lengths.size)
        # J as one product [sin φ, cos φ] W, W = [[-S, 0], [0, S]] (2n, 2n), with the suffix sums
        # (trig S)_i = Σ_{j >= i} l_j trig_j, S[j, i] = l_j [j >= i]: [∂x/∂q, ∂y/∂q].
        n = self.n_joints
        suffix = np.tril(np.ones((n, n))) * lengths[:, None]
        kinematics = np.zeros((2 * n, 2 * n))
        kinematics[:n, :n] = -suffix
        kinematics[n:, n:] = suffix
        self._kinematics = readonly(kinematics)

    def __repr__(self) -> str:
        return f"PlanarArm(link_lengths={self.link_lengths.tolist()})"

    def _angles(self, q: FloatArray) -> FloatArray:
        if q.shape[-1] != self.n_joints:
            raise InvalidInputError(
                f"q must have {self.n_joints} entries in its last axis, got shape {q.shape}"
            )
        # The ufunc method: cheaper than np.cumsum on small arrays (docs/performance.md).
        return np.add.accumulate(q, axis=-1)

    def _trig(self, q: FloatArray) -> FloatArray:
        """``[sin φ, cos φ]`` of the absolute link angles, shape ``(..., 2 n)``."""
        phi = self._angles(np.asarray(q, dtype=float))
        n = self.n_joints
        trig = np.empty((*phi.shape[:-1], 2 * n))
        np.sin(phi, out=trig[..., :n])
        np.cos(phi, out=trig[..., n:])
        return trig

    def _position(self, trig: FloatArray) -> FloatArray:
        """The position ``[sin φ; cos φ] l = [y, x]``, reversed (a view).

        A product per configuration, the same for a batch as for one configuration (the CLIK
        error of a task met exactly stays 0).
        """
        return (trig.reshape(*trig.shape[:-1], 2, self.n_joints) @ self.link_lengths)[..., ::-1]

    def _jacobian(self, trig: FloatArray) -> FloatArray:
        """J = ``[sin φ, cos φ] W`` as ``(..., 2, n)``."""
        return (trig @ self._kinematics).reshape(*trig.shape[:-1], 2, self.n_joints)

    def position(self, q: FloatArray) -> FloatArray:
        """End-effector position, shape ``(..., 2)``."""
        return self._position(self._trig(q)).copy()

    def joint_positions(self, q: FloatArray) -> FloatArray:
        """Positions of the base, every joint and the end effector, shape ``(..., n + 1, 2)``."""
        phi = self._angles(np.asarray(q, dtype=float))
        steps = self.link_lengths[..., None] * np.stack((np.cos(phi), np.sin(phi)), axis=-1)
        zeros = np.zeros((*steps.shape[:-2], 1, 2))
        return np.concatenate((zeros, np.cumsum(steps, axis=-2)), axis=-2)

    def position_jacobian(self, q: FloatArray) -> FloatArray:
        """Jacobian ∂f/∂q, shape ``(..., 2, n)``."""
        return self._jacobian(self._trig(q))

    def position_and_jacobian(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """f(q) and J(q) from one sine, one cosine and two products (the per-cycle path).

        The same operations as :meth:`position` and :meth:`position_jacobian` (so the three
        agree to the last bit); the position is a view of the product's result.
        """
        trig = self._trig(q)
        return self._position(trig), self._jacobian(trig)

    def position_bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        r"""J̇ q̇ = -Σ_j l_j \dot\varphi_j^2 [cos φ_j, sin φ_j], shape ``(..., 2)``."""
        phi = self._angles(np.asarray(q, dtype=float))
        phid = np.cumsum(np.asarray(qd, dtype=float), axis=-1)
        w = -self.link_lengths * phid**2
        return np.stack(((w * np.cos(phi)).sum(-1), (w * np.sin(phi)).sum(-1)), axis=-1)

    def reach(self) -> float:
        """Sum of the link lengths [m]."""
        return float(self.link_lengths.sum())

    def workspace_contains(self, points: FloatArray) -> FloatArray:
        """True where a point lies in the reachable annulus ``inner_reach <= r <= reach``."""
        radius = np.linalg.norm(np.asarray(points, dtype=float), axis=-1)
        tolerance = 1e-9 * self.reach()
        return (radius <= self.reach() + tolerance) & (radius >= self.inner_reach() - tolerance)

    def inner_reach(self) -> float:
        """Radius of the unreachable disc around the base [m] (0 if the arm folds onto it)."""
        lengths = self.link_lengths
        return float(max(0.0, 2.0 * lengths.max() - lengths.sum()))
