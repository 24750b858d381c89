"""Figures: one run's profiles, the paper's comparison (Figures 1-4), task errors.

Every function returns ``(fig, axes)`` and never shows anything. The figures are
:class:`matplotlib.figure.Figure` objects on an Agg canvas, made without pyplot: they work
without a display, and importing or calling this package never changes matplotlib's backend
(``predik`` on the command line selects Agg for itself).
"""

from .arm import arm_figure
from .comparison import RUN_STYLES, profile_comparison_figure, task_error_comparison_figure

__all__ = [
    "RUN_STYLES",
    "arm_figure",
    "profile_comparison_figure",
    "task_error_comparison_figure",
]
