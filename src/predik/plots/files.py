"""Creating and writing figures: the one place that makes each figure and saves each PNG.

Figures are :class:`matplotlib.figure.Figure` objects with an Agg canvas, made without pyplot:
the library never selects a backend nor registers figures with pyplot, so it leaves the
caller's matplotlib state as it was.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure of ``figsize`` inches on an Agg canvas, unknown to pyplot."""
    figure = Figure(figsize=figsize)
    FigureCanvasAgg(figure)
    return figure


def save_figures(
    figures: Iterable[tuple[str, Any]], folder: str | Path, dpi: int = 120
) -> list[Path]:
    """Save ``(file name, figure)`` pairs into ``folder`` (created) and close the figures.

    Figures made with pyplot are closed there; the library's own are not known to pyplot and
    need no closing.

    Returns:
        The paths written, in order.
    """
    target = Path(folder)
    target.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures:
        path = target / name
        fig.savefig(path, dpi=dpi)
        if getattr(fig.canvas, "manager", None) is not None:
            import matplotlib.pyplot as plt

            plt.close(fig)
        paths.append(path)
    return paths
