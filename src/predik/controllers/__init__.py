"""Controllers: the paper's predictive one and the baselines (local QPs, pseudo-inverse, pink).

:class:`PinkController` (the ``[robots]`` extra) is imported on first access, so that
``import predik.controllers`` needs no Pinocchio.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..cycle.ladder import Level
from ..extras import lazy_module, robots_installed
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

if robots_installed():  # so that ``import *`` works without the extra
    __all__ += list(_LAZY)


__getattr__, __dir__ = lazy_module(__name__, _LAZY, globals())
