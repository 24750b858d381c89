"""Controllers: the paper's predictive one and the baselines (local QPs, pseudo-inverse, pink).

:class:`PinkController` (the ``[robots]`` extra) is imported on first access, so that
``import predik.controllers`` needs no Pinocchio.
"""

from __future__ import annotations

from importlib import import_module
from importlib.util import find_spec
from typing import TYPE_CHECKING, Any

from ..cycle.ladder import Level
from .base import Controller, StepResult, braking_command
from .local import LocalQPConfig, LocalQPController
from .pinv import PseudoInverseConfig, PseudoInverseController
from .predictive import PredictiveConfig, PredictiveController
from .tuning import Tuning

if TYPE_CHECKING:
    from .pink_ik import PinkController as PinkController

# Imported on first access: name -> module (needs Pinocchio, the [robots] extra).
_LAZY = {"PinkController": ".pink_ik"}

__all__ = [
    "Controller",
    "Level",
    "LocalQPConfig",
    "LocalQPController",
    "PredictiveConfig",
    "PredictiveController",
    "PseudoInverseConfig",
    "PseudoInverseController",
    "StepResult",
    "Tuning",
    "braking_command",
]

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
