"""The page's plots: q, q̇, q̈ of every joint with their bounds, as one inline SVG (matplotlib).

One column per joint, one row per derivative; every run of the page in its colour. Curves of
more than :data:`MAX_POINTS` samples are drawn through their min/max envelope over that many
buckets (every peak kept, the file small); the page carries every sample in its data block.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..limits.bounds import UNITS, JointBounds
from ..simulation.log import RunLog
from ..simulation.metrics import joint_profiles
from ..validation import FloatArray

MAX_POINTS = 1500  # buckets of a curve's min/max envelope
SYMBOLS = ("q", "q̇", "q̈")


@dataclass(frozen=True)
class PlotFigure:
    """The SVG and where its panels are, for the page's time cursor.

    Attributes:
        svg: The ``<svg>`` element.
        columns: Per joint column, ``[x0, x1, y0, y1]`` in figure fractions (x from the left,
            y from the bottom) of the column's panels, top to bottom together.
        time_range: ``[t0, t1]`` [s] of the x axes.
    """

    svg: str
    columns: list[list[float]]
    time_range: list[float]


def envelope(t: FloatArray, y: FloatArray, buckets: int = MAX_POINTS) -> tuple[FloatArray, ...]:
    """``(t, y)`` reduced to the min and max of ``y`` in each of ``buckets`` time buckets.

    Curves of at most ``2 buckets`` samples are returned unchanged. Each bucket gives two points
    in the order they occur, so the polyline passes through every extreme value.
    """
    count = t.size
    if count <= 2 * buckets:
        return t, y
    size = -(-count // buckets)  # samples per bucket
    rows = -(-count // size)
    padded = np.concatenate((y, np.full(rows * size - count, y[-1])))  # the last value repeated
    table = padded.reshape(rows, size)
    start = np.arange(rows) * size
    pair = np.stack((start + table.argmin(axis=1), start + table.argmax(axis=1)), axis=1)
    index = np.minimum(np.sort(pair, axis=1).ravel(), count - 1)
    return t[index], y[index]


def profiles_svg(
    logs: Sequence[RunLog], labels: Sequence[str], colors: Sequence[str], bounds: JointBounds
) -> PlotFigure:
    """The q, q̇, q̈ figure of the runs as SVG (text as text, fonts of the browser)."""
    import matplotlib as mpl
    from matplotlib.figure import Figure

    n = bounds.n_joints
    width = max(7.0, 2.2 * n)
    with mpl.rc_context({"svg.fonttype": "none", "font.size": 8}):
        fig = Figure(figsize=(width, 5.4))
        axes = fig.subplots(3, n, sharex=True, squeeze=False)
        for log, label, color in zip(logs, labels, colors, strict=True):
            profiles = joint_profiles(log)
            for d in range(3):
                values = profiles[d]
                times = log.time[: values.shape[0]]
                for j in range(n):
                    t, y = envelope(times, values[:, j])
                    axes[d, j].plot(t, y, color=color, lw=1.0, label=label if j == 0 else None)
        for d in range(3):
            lo, hi = bounds.of(d)
            for j in range(n):
                ax = axes[d, j]
                for bound in (lo[j], hi[j]):
                    if np.isfinite(bound):
                        ax.axhline(bound, color="0.35", ls="-.", lw=0.8)
                ax.grid(alpha=0.3)
                if d == 0:
                    ax.set_title(f"joint {j + 1}")
                if j == 0:
                    ax.set_ylabel(f"{SYMBOLS[d]} [{UNITS[d]}]")
                if d == 2:
                    ax.set_xlabel("time [s]")
        if len(logs) > 1:
            axes[0, 0].legend(loc="best", fontsize=7)
        fig.suptitle("joint positions, velocities, accelerations (dash-dotted: bounds)")
        fig.tight_layout()
        t0, t1 = axes[0, 0].get_xlim()
        columns = []
        for j in range(n):
            top, bottom = axes[0, j].get_position(), axes[2, j].get_position()
            columns.append([top.x0, top.x1, bottom.y0, top.y1])
        buffer = io.StringIO()
        # No RDF metadata block: it names its vocabularies by address, and dates the page.
        none = dict.fromkeys(("Date", "Creator", "Format", "Type"))
        fig.savefig(buffer, format="svg", metadata=none)
    text = buffer.getvalue()
    return PlotFigure(_svg_element(text), columns, [float(t0), float(t1)])


def _svg_element(document: str) -> str:
    """The ``<svg>`` element of an SVG document, sized to its container's width."""
    start = document.index("<svg")
    element = document[start:]
    # matplotlib writes width/height in pt: let the page scale it, keeping its viewBox.
    head_end = element.index(">")
    head = element[:head_end]
    for attribute in ("width", "height"):
        head = _drop_attribute(head, attribute)
    return head + ' width="100%"' + element[head_end:]


def _drop_attribute(tag: str, name: str) -> str:
    key = f' {name}="'
    if key not in tag:
        return tag
    start = tag.index(key)
    end = tag.index('"', start + len(key))
    return tag[:start] + tag[end + 1 :]
