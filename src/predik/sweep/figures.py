"""The study's figures: tracking vs smoothness vs cycle time, and a heat map over two parameters.

Figures are :class:`matplotlib.figure.Figure` objects on an Agg canvas
(:func:`predik.plots.files.new_figure`); nothing here selects a backend or calls ``show``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import InvalidInputError
from ..plots.files import new_figure
from .study import Study
from .summary import setting_key
from .table import PARAM_PREFIX, is_number

TRACKING = "task_error_max"
SMOOTHNESS = "peak.jerk"
CYCLE_TIME = "cycle_time_s.median"
MAX_LABELLED = 12
"""Settings drawn each in its own colour with a legend entry; more share one grey."""


def tradeoff_figure(rows: Sequence[Mapping[str, Any]], study: Study) -> tuple[Any, Any]:
    """Tracking (``task_error_max``) against smoothness (peak |q⃛|) and cycle time, per run.

    One point per run that ran, coloured by setting; filled where the run succeeded, hollow
    where it did not. Log axes.

    Returns:
        ``(figure, (left axes, right axes))``.
    """
    figure = new_figure((11.0, 4.6))
    left, right = figure.subplots(1, 2)
    ran = [row for row in rows if row.get("error") is None]
    keys = list(dict.fromkeys(setting_key(row, study.parameters) for row in ran))
    for index, key in enumerate(keys):
        members = [row for row in ran if setting_key(row, study.parameters) == key]
        colour = f"C{index % 10}" if index < MAX_LABELLED else "0.6"
        label = _short(key, study) if index < MAX_LABELLED else None
        for axes, y_column, scale in ((left, SMOOTHNESS, 1.0), (right, CYCLE_TIME, 1e6)):
            points = [
                (float(r[TRACKING]), scale * float(r[y_column]), bool(r.get("success")))
                for r in members
                if is_number(r.get(TRACKING)) and is_number(r.get(y_column))
            ]
            for ok in (True, False):
                chosen = np.array([(x, y) for x, y, s in points if s is ok]).reshape(-1, 2)
                if not chosen.size:
                    continue
                axes.scatter(
                    np.maximum(chosen[:, 0], 1e-12),  # log axes: an exact 0 drawn at 1e-12
                    np.maximum(chosen[:, 1], 1e-12),
                    s=22,
                    facecolors=colour if ok else "none",
                    edgecolors=colour,
                    label=label if axes is left else None,
                )
                if axes is left:
                    label = None  # one legend entry per setting
    for axes, ylabel in ((left, "peak |q⃛| [rad/s³]"), (right, "cycle time, median [µs]")):
        axes.set_xscale("log")
        axes.set_yscale("log")
        axes.set_xlabel("task error max [m]")
        axes.set_ylabel(ylabel)
        axes.grid(True, which="major", alpha=0.3)
    left.set_title("tracking vs smoothness")
    right.set_title("tracking vs cycle time")
    if keys:
        left.legend(fontsize=7, loc="best")
    figure.suptitle(f"{study.name}: one point per run (hollow: not a success)", fontsize=10)
    figure.tight_layout()
    return figure, (left, right)


def _short(key: str, study: Study) -> str:
    """A setting's legend label: the varied values only (the base when there are several)."""
    parts = key.split(" · ")
    return " · ".join(parts if len(study.bases) > 1 else parts[1:]) or parts[0]


HEATMAP_COLUMNS: tuple[str, ...] = ("base", "task_kind")
"""Besides the parameters, the heat map's axes may be the base and the random task's kind."""


def axis_column(key: str) -> str:
    """The table column of a heat map axis: ``base``, ``task_kind``, else ``param.<key>``."""
    return key if key in HEATMAP_COLUMNS else PARAM_PREFIX + key


def heatmap_parameters(rows: Sequence[Mapping[str, Any]], study: Study) -> tuple[str, str] | None:
    """The heat map's two axes (None when fewer than two vary).

    ``[summary] heatmap``, else the first two of the parameters, ``base`` and ``task_kind``
    that take more than one value.
    """
    if study.summary.heatmap:
        first, second = study.summary.heatmap
        return first, second
    varied = [
        key
        for key in (*study.parameters, *HEATMAP_COLUMNS)
        if len({_text(r.get(axis_column(key))) for r in rows}) > 1
    ]
    return (varied[0], varied[1]) if len(varied) >= 2 else None


def _text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


def _ordered(values: list[Any]) -> list[Any]:
    distinct = list({_text(v): v for v in values}.values())
    if all(is_number(v) for v in distinct):
        return sorted(distinct)
    return distinct


def heatmap_figure(
    rows: Sequence[Mapping[str, Any]], study: Study, parameters: tuple[str, str]
) -> tuple[Any, Any]:
    """A heat map of the success rate (or of a metric's median) over two parameters.

    The runs of every other parameter and task are pooled in each cell. The value is
    ``[summary] heatmap_metric``: ``"success"``, the share of the cell's runs that succeeded
    [%], or a metric column, its median over the runs that ran. A cell whose every run raised
    (a setting the loader refuses) is blank and says ``error``.

    Returns:
        ``(figure, axes)``.

    Raises:
        InvalidInputError: If a parameter is not one of the study's.
    """
    for key in parameters:
        if key not in (*study.parameters, *HEATMAP_COLUMNS):
            raise InvalidInputError(
                f"heat map axis {key!r} is neither a parameter of the study "
                f"({', '.join(study.parameters) or 'none'}) nor one of {HEATMAP_COLUMNS}"
            )
    x_key, y_key = parameters
    x_column, y_column = axis_column(x_key), axis_column(y_key)
    xs = _ordered([r.get(x_column) for r in rows])
    ys = _ordered([r.get(y_column) for r in rows])
    metric = study.summary.heatmap_metric
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros((len(ys), len(xs)), dtype=bool)  # every run of the cell raised
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            cell = [
                r
                for r in rows
                if _text(r.get(x_column)) == _text(x) and _text(r.get(y_column)) == _text(y)
            ]
            failed[i, j] = bool(cell) and all(r.get("error") is not None for r in cell)
            if failed[i, j]:
                continue
            if metric == "success":
                if cell:
                    grid[i, j] = 100.0 * sum(bool(r.get("success")) for r in cell) / len(cell)
            else:
                values = [float(r[metric]) for r in cell if is_number(r.get(metric))]
                if values:
                    grid[i, j] = float(np.median(values))
    figure = new_figure((1.2 + 1.1 * len(xs) + 1.5, 1.4 + 0.55 * len(ys) + 0.8))
    axes = figure.subplots()
    image = axes.imshow(
        grid,
        origin="lower",
        aspect="auto",
        cmap="viridis",
        vmin=0.0 if metric == "success" else None,
        vmax=100.0 if metric == "success" else None,
    )
    for i in range(len(ys)):
        for j in range(len(xs)):
            if failed[i, j]:
                axes.text(j, i, "error", ha="center", va="center", fontsize=8, color="0.3")
            elif np.isfinite(grid[i, j]):
                shown = f"{grid[i, j]:.0f} %" if metric == "success" else f"{grid[i, j]:.3g}"
                dark = metric == "success" and grid[i, j] > 60.0
                axes.text(
                    j,
                    i,
                    shown,
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="black" if dark else "white",
                )
    axes.set_xticks(range(len(xs)), [_text(x) for x in xs], fontsize=8)
    axes.set_yticks(range(len(ys)), [_text(y) for y in ys], fontsize=8)
    axes.set_xlabel(x_key)
    axes.set_ylabel(y_key)
    label = "success rate [%]" if metric == "success" else f"{metric}, median"
    figure.colorbar(image, ax=axes, label=label)
    axes.set_title(f"{study.name}: {label}", fontsize=10)
    figure.tight_layout()
    return figure, axes
