"""Success flags of each run and the summary per setting: success rate, medians, percentiles.

A *setting* is a base with one value of every parameter; its runs are its random tasks (one run
when the study draws none). A run succeeds when

- it ran (no ``error``);
- every bound was kept: each entry of ``violation`` is at most ``bound_tolerance``;
- the task was tracked: ``task_error_max`` at most ``task_error`` [m], and on pose tasks
  ``orientation_error_max`` at most ``orientation_error`` [rad];
- the task was completed: its whole path done at the end of the run (``task_progress`` = 1,
  the task clock not left behind by a slowed-down task), not interrupted.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .study import Study, Success
from .table import METRIC_COLUMNS, PARAM_PREFIX, is_number

PROGRESS_DONE = 1.0 - 1e-9
"""``task_progress`` at or above which the task counts as completed (rounding allowed)."""


def success_flags(row: Mapping[str, Any], success: Success) -> dict[str, bool]:
    """``bounds_kept``, ``tracked``, ``completed`` and ``success`` of one row.

    ``bounds_kept`` counts the collision margin as a bound where the run has obstacles
    (``clearance_min`` below ``clearance_margin``). All four are False for a failed run.
    """
    if row.get("error") is not None:
        return dict.fromkeys(("bounds_kept", "tracked", "completed", "success"), False)
    violations = [
        float(row[column])
        for column in METRIC_COLUMNS
        if column.startswith("violation.") and row.get(column) is not None
    ]
    clearance, margin = row.get("clearance_min"), row.get("clearance_margin")
    if clearance is not None and margin is not None:  # the collision margin is a bound too
        violations.append(max(float(margin) - float(clearance), 0.0))
    bounds_kept = all(v <= success.bound_tolerance for v in violations)
    orientation = row.get("orientation_error_max")
    tracked = float(row["task_error_max"]) <= success.task_error and (
        orientation is None or float(orientation) <= success.orientation_error
    )
    completed = float(row["task_progress"]) >= PROGRESS_DONE and not row.get("interrupted")
    return {
        "bounds_kept": bounds_kept,
        "tracked": tracked,
        "completed": completed,
        "success": bounds_kept and tracked and completed,
    }


def with_flags(rows: Sequence[Mapping[str, Any]], success: Success) -> list[dict[str, Any]]:
    """The rows with their success flags (new dicts)."""
    return [{**row, **success_flags(row, success)} for row in rows]


def setting_key(row: Mapping[str, Any], parameters: Sequence[str]) -> str:
    """A row's setting as text: its base and parameter values (``base · key=value · …``)."""
    parts = [str(row.get("base"))]
    for key in parameters:
        value = row.get(PARAM_PREFIX + key)
        shown = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
        parts.append(f"{key}={shown}")
    return " · ".join(parts)


@dataclass(frozen=True)
class SettingSummary:
    """The runs of one setting, summarised.

    Attributes:
        setting: :func:`setting_key` of its runs.
        values: ``{"base": …, "param.<key>": …}`` of the setting.
        runs: Runs made.
        failed: Runs that raised (``error``).
        rates: Share of the runs with each flag: ``success``, ``bounds_kept``, ``tracked``,
            ``completed`` [-], 0..1.
        statistics: Column → ``{"median": …, "p10": …, …}`` over the runs that ran (NaN when
            none has a finite value).
        errors: The distinct errors of the failed runs, each with its count.
    """

    setting: str
    values: dict[str, Any]
    runs: int
    failed: int
    rates: dict[str, float]
    statistics: dict[str, dict[str, float]]
    errors: dict[str, int]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "setting": self.setting,
            **self.values,
            "runs": self.runs,
            "failed": self.failed,
            "rates": self.rates,
            "statistics": {  # NaN (no finite value) as null: strict JSON
                column: {k: (v if np.isfinite(v) else None) for k, v in stats.items()}
                for column, stats in self.statistics.items()
            },
            "errors": self.errors,
        }


def _statistics(values: list[Any], percentiles: Sequence[float]) -> dict[str, float]:
    finite = np.array([float(v) for v in values if is_number(v)])
    names = ["median", *(f"p{p:g}" for p in percentiles)]
    if finite.size == 0:
        return dict.fromkeys(names, float("nan"))
    points = np.percentile(finite, [50.0, *percentiles])
    return {name: float(value) for name, value in zip(names, points, strict=True)}


def summarize(rows: Sequence[Mapping[str, Any]], study: Study) -> list[SettingSummary]:
    """One :class:`SettingSummary` per setting, in the order of the rows (flags needed)."""
    parameters = study.parameters
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault(setting_key(row, parameters), []).append(row)
    summaries = []
    for key, members in groups.items():
        first = members[0]
        ran = [row for row in members if row.get("error") is None]
        errors: dict[str, int] = {}
        for row in members:
            if row.get("error") is not None:
                errors[str(row["error"])] = errors.get(str(row["error"]), 0) + 1
        summaries.append(
            SettingSummary(
                setting=key,
                values={
                    "base": first.get("base"),
                    **{PARAM_PREFIX + p: first.get(PARAM_PREFIX + p) for p in parameters},
                },
                runs=len(members),
                failed=len(members) - len(ran),
                rates={
                    flag: sum(bool(row.get(flag)) for row in members) / len(members)
                    for flag in ("success", "bounds_kept", "tracked", "completed")
                },
                statistics={
                    column: _statistics([row.get(column) for row in ran], study.summary.percentiles)
                    for column in study.summary.metrics
                },
                errors=errors,
            )
        )
    return summaries


def _cell(stats: Mapping[str, float], percentiles: Sequence[float]) -> str:
    median = stats["median"]
    if not np.isfinite(median):
        return "–"
    spread = [stats[f"p{p:g}"] for p in percentiles]
    inner = " – ".join(f"{v:.3g}" for v in spread)
    return f"{median:.3g} ({inner})" if spread else f"{median:.3g}"


def summary_markdown(summaries: Sequence[SettingSummary], study: Study) -> str:
    """The summary as a Markdown table, one row per setting, and its caption."""
    percentiles = study.summary.percentiles
    varied = [p for p in study.parameters]
    bases = len({s.values["base"] for s in summaries}) > 1
    headers = [*(["base"] if bases else []), *varied, "runs", "failed", "success", "bounds kept"]
    headers += ["tracked", "completed", *study.summary.metrics]
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for s in summaries:
        cells = [str(s.values["base"])] if bases else []
        for key in varied:
            value = s.values[PARAM_PREFIX + key]
            cells.append(value if isinstance(value, str) else json.dumps(value))
        cells += [str(s.runs), str(s.failed)]
        cells += [
            f"{100.0 * s.rates[flag]:.0f} %"
            for flag in ("success", "bounds_kept", "tracked", "completed")
        ]
        cells += [_cell(s.statistics[column], percentiles) for column in study.summary.metrics]
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    spread = "–".join(f"p{p:g}" for p in percentiles)
    caption = (
        f"Success: no error, every bound kept (violation ≤ {study.success.bound_tolerance:g}; "
        "the collision margin too, on scenarios with obstacles), "
        f"task error max ≤ {study.success.task_error:g} m (orientation ≤ "
        f"{study.success.orientation_error:g} rad on pose tasks) and the task completed. "
        f"Metric cells: median ({spread}) over the runs that ran."
    )
    return "\n".join([*lines, "", caption])
