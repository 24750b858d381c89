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

    A robot may also define ``position_and_jacobian(q) -> (f(q), J(q))``, both from one
    kinematic pass (the predictive controller asks for both once per cycle); without it
    :func:`position_and_jacobian` calls the two methods.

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

    def position_bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """J̇(q, q̇) q̇ of (4), shape ``(..., position_dim)``."""
        ...

    def workspace_contains(self, points: FloatArray) -> FloatArray:
        """Boolean mask ``(...,)``: False where a point ``(..., position_dim)`` is out of reach.

        A necessary condition only: True does not prove that a point is reachable.
        """
        ...


def position_and_jacobian(robot: Robot, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """f(q) and J(q): the robot's ``position_and_jacobian`` if it has one, else two calls."""
    fused = getattr(robot, "position_and_jacobian", None)
    if fused is not None:
        result: tuple[FloatArray, FloatArray] = fused(q)
        return result
    return robot.position(q), robot.position_jacobian(q)


JOINT_UNITS: dict[str, str] = {"revolute": "rad", "continuous": "rad", "prismatic": "m"}
"""The unit of a joint's position, by joint type (derivatives: per s, s², s³)."""


def joint_names(robot: Robot) -> tuple[str, ...]:
    """The robot's ``joint_names`` (a URDF's), or ``"joint 1"`` … for robots without names."""
    names = getattr(robot, "joint_names", None)
    if names is None:
        return tuple(f"joint {i + 1}" for i in range(robot.n_joints))
    return tuple(str(name) for name in names)


def joint_types(robot: Robot) -> tuple[str, ...]:
    """The robot's ``joint_types`` (keys of :data:`JOINT_UNITS`); revolute where it has none."""
    types = getattr(robot, "joint_types", None)
    if types is None:
        return ("revolute",) * robot.n_joints
    return tuple(str(kind) for kind in types)


def joint_unit(kind: str, derivative: int = 0) -> str:
    """The unit of the derivative-th derivative of a joint of type ``kind``: ``"m/s²"``, …."""
    base = JOINT_UNITS.get(kind, "rad")
    return base + ("", "/s", "/s²", "/s³")[derivative]
