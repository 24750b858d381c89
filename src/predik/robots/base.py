"""The kinematics protocol every robot model implements.

All methods are batched: ``q`` may have shape ``(n,)`` or ``(..., n)`` and the result carries the
same leading axes. The controllers call them once per cycle with the ``c`` configurations
predicted at the control instants, so an implementation should vectorise over that axis.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from ..validation import FloatArray


@runtime_checkable
class Robot(Protocol):
    """Forward kinematics f(q) of (1) and its Jacobian J(q) of (2) for a point of the arm.

    Attributes:
        n_joints: Number n of joints (the length of q).
        position_dim: Dimension of the end-effector position (2 planar, 3 spatial).
    """

    n_joints: int
    position_dim: int

    def position(self, q: FloatArray) -> FloatArray:
        """End-effector position f(q), shape ``(..., position_dim)``."""
        ...

    def position_jacobian(self, q: FloatArray) -> FloatArray:
        """J(q) = ∂f/∂q, shape ``(..., position_dim, n)``."""
        ...

    def position_and_jacobian(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """f(q) ``(..., position_dim)`` and J(q) ``(..., position_dim, n)`` in one pass.

        The predictive controller asks for both once per cycle.
        """
        ...

    def position_bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """J̇(q, q̇) q̇ of (4), shape ``(..., position_dim)``."""
        ...

    def workspace_contains(self, points: FloatArray) -> FloatArray:
        """Boolean mask ``(...,)``: False where a point ``(..., position_dim)`` is out of reach.

        A necessary condition only: True does not prove that a point is reachable.
        """
        ...
