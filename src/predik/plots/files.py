"""Writing figures: one place that saves each PNG and closes its figure."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def save_figures(
    figures: Iterable[tuple[str, Any]], folder: str | Path, dpi: int = 120
) -> list[Path]:
    """Save ``(file name, figure)`` pairs into ``folder`` (created) and close the figures.

    Returns:
        The paths written, in order.
    """
    target = Path(folder)
    target.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures:
        path = target / name
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        paths.append(path)
    return paths
