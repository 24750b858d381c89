"""Robot kinematics behind one protocol (:class:`Robot`), and the initial-configuration search.

:class:`PinocchioRobot` (any URDF, the ``[robots]`` extra) is imported on first access, so that
``import predik.robots`` needs no Pinocchio.
"""

from __future__ import annotations

from importlib import import_module
from importlib.util import find_spec
from typing import TYPE_CHECKING, Any

from .base import Robot
from .initial import closest_configuration
from .planar import PlanarArm

if TYPE_CHECKING:
    from .pinocchio import PinocchioRobot as PinocchioRobot

# Imported on first access: name -> module (needs Pinocchio, the [robots] extra).
_LAZY = {"PinocchioRobot": ".pinocchio"}

__all__ = ["PlanarArm", "Robot", "closest_configuration"]

if find_spec("pinocchio") is not None:  # so that ``import *`` works without the extra
    __all__ += list(_LAZY)


def __getattr__(name: str) -> Any:
    """Import :data:`_LAZY` names on first access.

    Raises:
        ImportError: If Pinocchio is not installed; the message names the extra.
    """
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    try:
        value = getattr(import_module(_LAZY[name], __name__), name)
    except ModuleNotFoundError as error:
        if error.name != "pinocchio":
            raise
        raise ImportError(
            f'{name} needs Pinocchio, the [robots] extra: pip install "predik[robots]"'
        ) from error
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
