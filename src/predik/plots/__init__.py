"""Figures: one run's profiles, the paper's comparison (Figures 1-4), task errors.

Every function returns ``(fig, axes)`` and never shows anything; figures are drawn with the
Agg backend, so they work without a display.
"""

from .arm import arm_figure
from .comparison import RUN_STYLES, profile_comparison_figure, task_error_comparison_figure

__all__ = [
    "RUN_STYLES",
    "arm_figure",
    "profile_comparison_figure",
    "task_error_comparison_figure",
]
