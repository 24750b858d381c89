"""The results table: one row per run, its columns derived from the metrics schema.

A row holds the run's identity (``run_id``, ``base``, ``task``, ``task_kind``,
``task_target``), its parameters (``param.<key>``), every metric of
:data:`~predik.simulation.metrics.METRICS_SCHEMA` flattened to one column per leaf
(``violation.position``, ``cycle_time_s.median``, …; ``assumed_bounds`` as JSON text), the
success flags (:mod:`predik.sweep.summary`), the ``error`` of a failed run and its
``wall_time_s``. A metric a run does not have (``orientation_error_max`` of a position task,
every metric of a failed run) is null.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..simulation.metrics import METRICS_SCHEMA

PARAM_PREFIX = "param."
"""Prefix of the parameter columns: ``param.controller``, ``param.controller.input_weight``."""

IDENTITY_COLUMNS: tuple[str, ...] = ("run_id", "base", "task", "task_kind", "task_target")
"""The columns that say which run a row is."""

FLAG_COLUMNS: tuple[str, ...] = ("bounds_kept", "tracked", "completed", "success")
"""The success flags of each run (:func:`predik.sweep.summary.success_flags`)."""

TAIL_COLUMNS: tuple[str, ...] = ("error", "wall_time_s")
"""The last columns: the error of a failed run (null otherwise), the run's wall time [s]."""


def _leaves(schema: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Flattened column → JSON type of every leaf of an object schema."""
    leaves: dict[str, str] = {}
    for key, sub in schema["properties"].items():
        if sub.get("type") == "object" and "properties" in sub:
            leaves.update(_leaves(sub, f"{prefix}{key}."))
        else:
            leaves[f"{prefix}{key}"] = str(sub.get("type"))
    return leaves


METRIC_COLUMNS: dict[str, str] = _leaves(METRICS_SCHEMA)
"""Every metric column (flattened) → its JSON type (``number``, ``integer``, ``array``, …)."""

TIMING_COLUMNS: tuple[str, ...] = (
    *(c for c in METRIC_COLUMNS if c.split(".")[0] in ("cycle_time_s", "solve_time_s")),
    *(c for c in METRIC_COLUMNS if c.startswith("realtime.")),
    "wall_time_s",
)
"""The columns measured on the wall clock: they differ between two runs of the same study."""


def metric_columns(keep: Sequence[str] = ()) -> tuple[str, ...]:
    """The metric columns of the top-level metrics ``keep`` (empty: all)."""
    return tuple(c for c in METRIC_COLUMNS if not keep or c.split(".")[0] in keep)


def flatten_metrics(metrics: Mapping[str, Any], keep: Sequence[str] = ()) -> dict[str, Any]:
    """One entry per metric column (:data:`METRIC_COLUMNS`), null where the run has none.

    ``assumed_bounds`` (a list of records) becomes JSON text.
    """
    flat: dict[str, Any] = {}
    for column in metric_columns(keep):
        value: Any = metrics
        for part in column.split("."):
            value = value.get(part) if isinstance(value, Mapping) else None
        if METRIC_COLUMNS[column] == "array" and value is not None:
            value = json.dumps(value, sort_keys=True)
        flat[column] = value
    return flat


def _parameter_type(values: list[Any]) -> tuple[Any, bool]:
    """The Arrow type of a parameter column, and whether its values are written as JSON text.

    Booleans, integers, numbers (integers and floats mixed) and strings keep their type; any
    other column (tables, lists, mixed types) is JSON text.
    """
    import pyarrow as pa

    given = [v for v in values if v is not None]
    if given and all(isinstance(v, bool) for v in given):
        return pa.bool_(), False
    if given and all(isinstance(v, int) and not isinstance(v, bool) for v in given):
        return pa.int64(), False
    if given and all(isinstance(v, int | float) and not isinstance(v, bool) for v in given):
        return pa.float64(), False
    if all(isinstance(v, str) for v in given):
        return pa.string(), False
    return pa.string(), True


def results_table(rows: Sequence[Mapping[str, Any]], parameters: Sequence[str]) -> Any:
    """The rows as a ``pyarrow.Table`` with typed columns, in the order of this module.

    Args:
        rows: Row dicts (:func:`predik.sweep.execute.execute_run`, flags added).
        parameters: The study's parameters, in order (``param.<key>`` columns).
    """
    import pyarrow as pa

    metric_names = [c for c in METRIC_COLUMNS if any(c in row for row in rows)]
    arrow_type = {
        "number": pa.float64(),
        "integer": pa.int64(),
        "boolean": pa.bool_(),
        "string": pa.string(),
        "array": pa.string(),
    }
    fields: list[Any] = [
        pa.field("run_id", pa.string()),
        pa.field("base", pa.string()),
        pa.field("task", pa.int64()),
        pa.field("task_kind", pa.string()),
        pa.field("task_target", pa.list_(pa.float64())),
    ]
    columns: dict[str, list[Any]] = {
        name: [row.get(name) for row in rows] for name in IDENTITY_COLUMNS
    }
    for key in parameters:
        name = PARAM_PREFIX + key
        values = [row.get(name) for row in rows]
        kind, as_json = _parameter_type(values)
        if as_json:
            values = [None if v is None else json.dumps(v, sort_keys=True) for v in values]
        fields.append(pa.field(name, kind))
        columns[name] = values
    for name in metric_names:
        fields.append(pa.field(name, arrow_type[METRIC_COLUMNS[name]]))
        columns[name] = [row.get(name) for row in rows]
    for name in FLAG_COLUMNS:
        fields.append(pa.field(name, pa.bool_()))
        columns[name] = [row.get(name) for row in rows]
    fields += [pa.field("error", pa.string()), pa.field("wall_time_s", pa.float64())]
    for name in TAIL_COLUMNS:
        columns[name] = [row.get(name) for row in rows]
    schema = pa.schema(fields)
    return pa.table({f.name: pa.array(columns[f.name], type=f.type) for f in fields}, schema)


def write_parquet(table: Any, path: Path) -> Path:
    """Write the table as Parquet (atomically: a temporary file renamed); return the path."""
    import pyarrow.parquet as pq

    partial = path.with_name(path.name + ".partial")
    pq.write_table(table, partial)
    partial.replace(path)
    return path


def read_parquet(path: str | Path) -> Any:
    """The ``pyarrow.Table`` of a results file."""
    import pyarrow.parquet as pq

    return pq.read_table(path)


def is_number(value: Any) -> bool:
    """Whether ``value`` is a finite int or float (not a bool, not None, not NaN)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
