"""Robot kinematics behind one protocol (:class:`Robot`)."""

from .base import Robot
from .planar import PlanarArm

__all__ = ["PlanarArm", "Robot"]
