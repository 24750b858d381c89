"""Robot kinematics behind one protocol (:class:`Robot`), and the initial-configuration search.

:class:`PinocchioRobot` (any URDF, the ``[robots]`` extra) is imported on first access, so that
``import predik.robots`` needs no Pinocchio.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..extras import lazy_module, robots_installed
from .base import Robot
from .initial import closest_configuration
from .planar import PlanarArm

if TYPE_CHECKING:
    from .pinocchio import PinocchioRobot as PinocchioRobot

# Imported on first access: name -> module (needs Pinocchio, the [robots] extra).
_LAZY = {"PinocchioRobot": ".pinocchio"}

__all__ = ["PlanarArm", "Robot", "closest_configuration"]

if robots_installed():  # so that ``import *`` works without the extra
    __all__ += list(_LAZY)


__getattr__, __dir__ = lazy_module(__name__, _LAZY, globals())
