"""The metrics contract: one record, one JSON Schema and one table for run, compare, metrics.md."""

from __future__ import annotations

import json
import math
import typing
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from rich.markup import escape

from predik import get_builtin, simulate
from predik.cli.common import metrics_tables
from predik.cli.main import main
from predik.comparison import COMPARISON_SCHEMA, metrics_markdown
from predik.controllers.base import Level
from predik.simulation.metrics import (
    METRICS_SCHEMA,
    TABLE_CAPTION,
    TABLE_COLUMNS,
    RunMetrics,
    metrics_schema,
    render_metrics,
)

TOML = """
name = "planar3-line"

[robot]
link_lengths = [1.0, 1.0, 1.0]

[bounds]
velocity = 3.0
acceleration = 60.0

[task]
path = "line"
start = [2.0, 0.5]
end = [1.5, 1.0]
duration = 1.0
"""

_TYPES: dict[str, tuple[type, ...]] = {
    "object": (dict,),
    "array": (list,),
    "string": (str,),
    "integer": (int,),
    "number": (int, float),
    "boolean": (bool,),
}


def violations(value: Any, schema: dict[str, Any], where: str = "$") -> list[str]:
    """Where ``value`` breaks ``schema`` (the subset of JSON Schema that METRICS_SCHEMA uses)."""
    kind = schema.get("type")
    if kind is not None:
        ok = isinstance(value, _TYPES[kind]) and (kind == "boolean" or not isinstance(value, bool))
        if not ok:
            return [f"{where}: expected {kind}, got {type(value).__name__} {value!r}"]
    errors: list[str] = []
    if kind == "object":
        properties = schema.get("properties", {})
        errors += [
            f"{where}: missing {key!r}" for key in schema.get("required", ()) if key not in value
        ]
        extra = schema.get("additionalProperties", True)
        for key, item in value.items():
            if key in properties:
                errors += violations(item, properties[key], f"{where}.{key}")
            elif extra is False:
                errors.append(f"{where}: undeclared key {key!r}")
            elif isinstance(extra, dict):
                errors += violations(item, extra, f"{where}.{key}")
    if kind == "array":
        for i, item in enumerate(value):
            errors += violations(item, schema["items"], f"{where}[{i}]")
    return errors


@pytest.fixture(scope="module")
def run_and_compare(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, list[dict]]:
    """`predik run --json` and `predik compare` of the same scenario file, 0.2 s each."""
    folder = tmp_path_factory.mktemp("schema")
    scenario = folder / "planar3.toml"
    scenario.write_text(TOML, encoding="utf-8")
    runner = CliRunner()
    ran = runner.invoke(
        main,
        [
            "run",
            str(scenario),
            "--order",
            "2",
            "--duration",
            "0.2",
            "--json",
            str(folder / "run.json"),
        ],
    )
    assert ran.exit_code == 0, ran.output
    compared = runner.invoke(
        main, ["compare", str(scenario), "--duration", "0.2", "--out", str(folder / "compare")]
    )
    assert compared.exit_code == 0, compared.output
    run = json.loads((folder / "run.json").read_text(encoding="utf-8"))
    entries = json.loads((folder / "compare" / "metrics.json").read_text(encoding="utf-8"))
    return run, entries


def test_run_json_and_compare_entry_carry_the_same_keys(run_and_compare) -> None:
    run, entries = run_and_compare
    (same,) = [m for m in entries if (m["controller"], m["order"]) == ("predictive", 2)]

    def keys(data: Any, prefix: str = "") -> set[str]:
        if not isinstance(data, dict):
            return set()
        return {prefix + k for k in data} | {
            name for k, v in data.items() for name in keys(v, f"{prefix}{k}.")
        }

    assert keys(run) == keys(same)
    assert "saturated_cycles" in run
    # The same run: the same values, timings aside.
    for key in ("task_error_max", "violation", "peak", "control_rms", "levels", "qp"):
        assert run[key] == same[key], key


def test_every_run_validates_against_the_schema(run_and_compare) -> None:
    run, entries = run_and_compare
    assert violations(run, METRICS_SCHEMA) == []
    assert violations(entries, COMPARISON_SCHEMA) == []
    assert len(entries) == 5


def test_schema_rejects_a_missing_an_undeclared_and_a_mistyped_key(run_and_compare) -> None:
    run, _ = run_and_compare
    broken = json.loads(json.dumps(run))
    del broken["peak"]["jerk"]
    broken["joint_usage"] = 0.5
    broken["cycles"] = 1.5
    broken["levels"]["nominal"] = "many"
    assert sorted(violations(broken, METRICS_SCHEMA)) == [
        "$.cycles: expected integer, got float 1.5",
        "$.levels.nominal: expected integer, got str 'many'",
        "$.peak: missing 'jerk'",
        "$: undeclared key 'joint_usage'",
    ]


def test_schema_is_generated_from_the_records() -> None:
    hints = typing.get_type_hints(RunMetrics)
    properties = METRICS_SCHEMA["properties"]
    assert list(properties) == list(hints)
    assert set(METRICS_SCHEMA["required"]) == set(hints) - {
        "orientation_error_max",
        "orientation_error_rms",
        "realtime",
        "target_error_max",
        "target_error_rms",
        "plant",
        "torque_peak_ratio",
        "command_tracking_error_max",
        "clearance_min",
        "clearance_margin",
        "clearance_pair",
        "clearance_time_s",
    }
    # The jerk's violation is there only where a jerk bound is.
    violation = properties["violation"]
    assert "jerk" in violation["properties"]
    assert "jerk" not in violation["required"]
    assert metrics_schema() == METRICS_SCHEMA
    # Units are in the descriptions of the fields.
    assert properties["task_error_max"]["description"].endswith("[m].")
    assert "[s]" in properties["cycle_time_s"]["description"]
    assert properties["cycle_time_s"]["properties"]["p99"]["type"] == "number"
    assert properties["peak"]["properties"]["acceleration"]["description"] == "Peak |q̈| [rad/s²]."
    assert properties["interrupted"]["type"] == "boolean"
    # Every level of the controllers is a required key of `levels`.
    levels = properties["levels"]
    assert levels["required"] == [level.name.lower() for level in Level]
    assert levels["additionalProperties"] is False

    # Every description is a sentence.
    def descriptions(schema: dict[str, Any]) -> list[str]:
        found = [schema["description"]] if "description" in schema else []
        for child in schema.get("properties", {}).values():
            found += descriptions(child)
        return found

    texts = descriptions(METRICS_SCHEMA)
    assert len(texts) > 30
    assert all(text.endswith((".", ").")) for text in texts), texts


def test_schema_is_valid_json_schema_and_agrees_with_jsonschema(run_and_compare) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    run, entries = run_and_compare
    jsonschema.Draft202012Validator.check_schema(METRICS_SCHEMA)
    jsonschema.Draft202012Validator.check_schema(COMPARISON_SCHEMA)
    jsonschema.validate(run, METRICS_SCHEMA)
    jsonschema.validate(entries, COMPARISON_SCHEMA)
    bad = {**run, "extra": 1}
    with pytest.raises(jsonschema.ValidationError, match="extra"):
        jsonschema.validate(bad, METRICS_SCHEMA)


def test_library_metrics_validate_json_round_trip_included() -> None:
    scenario = get_builtin("paper-planar4")
    for kind, order in (("predictive", 1), ("pinv", 1)):
        controller = scenario.make_controller(kind, order)
        metrics = simulate(controller, scenario.initial_state(order), 0.05).metrics
        assert violations(metrics, METRICS_SCHEMA) == []
        assert violations(json.loads(json.dumps(metrics)), METRICS_SCHEMA) == []
        assert metrics["interrupted"] is False
        assert isinstance(metrics["saturated_cycles"], int)


@pytest.mark.robots
@pytest.mark.slow
def test_pose_task_metrics_carry_the_orientation_keys() -> None:
    pytest.importorskip("pinocchio")
    scenario = get_builtin("panda-circle")
    controller = scenario.make_controller("predictive", 2)
    metrics = simulate(controller, scenario.initial_state(2), 0.05).metrics
    assert violations(metrics, METRICS_SCHEMA) == []
    assert math.isfinite(metrics["orientation_error_max"])
    assert list(metrics)[-6:] == [
        "orientation_error_max",
        "orientation_error_rms",
        "interrupted",
        "saturated_cycles",
        "assumed_bounds",
        "plant",
    ]
    assert metrics["plant"] == "integrator"


def sample_metrics() -> list[RunMetrics]:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("local-qp", 2)
    metrics = simulate(controller, scenario.initial_state(2), 0.05, scenario=scenario.name).metrics
    return [metrics, {**metrics, "controller": "other"}]


def test_one_renderer_gives_the_cli_table_and_the_markdown() -> None:
    metrics = sample_metrics()
    cells = render_metrics(metrics)
    plant = ("peak |τ|", "command tracking")  # physics plants only
    shown = [
        c.label
        for c in TABLE_COLUMNS
        if not c.label.startswith(("orientation", "target", "clearance", *plant))
    ]
    assert list(cells.headers) == shown  # a position task, no stream: no orientation, no target
    assert len(cells.rows) == 2
    assert all(len(row) == len(cells.headers) for row in cells.rows)
    # Markdown: the same headers and cells, "|" escaped.
    markdown = cells.to_markdown().splitlines()
    assert markdown[0].startswith("| controller | k | task error max [m] |")
    assert "peak \\|q̈\\| [rad/s²]" in markdown[0]
    assert markdown[1] == "|" + "---|" * len(cells.headers)
    assert markdown[2].startswith(f"| local-qp | 2 | {metrics[0]['task_error_max']:.3g} |")
    assert markdown[2].count(" | ") == len(cells.headers) - 1
    document = metrics_markdown(metrics, title="t")
    assert cells.to_markdown() in document
    assert TABLE_CAPTION in document
    # The rich tables: the same headers and cells, split over parts that start with the keys.
    tables = metrics_tables(metrics, title="t", width=80)
    assert len(tables) > 1
    headers = [escape(h) for h in cells.headers]
    seen = []
    for table in tables:
        assert [c.header for c in table.columns[:2]] == headers[:2]
        for column in table.columns[2:]:
            i = headers.index(column.header)
            assert list(column.cells) == [escape(row[i]) for row in cells.rows]
            seen.append(column.header)
    assert seen == headers[2:]


def test_tables_show_tiny_values_as_zero_and_the_levels_and_progress() -> None:
    metrics = sample_metrics()[0]
    tiny = {
        **metrics,
        "violation": {**metrics["violation"], "position": 2.2e-16},
        "levels": {**metrics["levels"], "soft_tail": 718, "scaled": 3},
        "task_progress": 0.62,
        "time_scaling": {"min": 0.0, "final_delay_s": 0.31},
    }
    row = dict(zip(render_metrics([tiny]).headers, render_metrics([tiny]).rows[0], strict=True))
    assert row["violation q [rad]"] == "0"
    assert row["fallback cycles by level"] == "soft_tail 718, scaled 3"
    assert row["task done"] == "62 %, 0.31 s late"
    assert "below 1e-9 are shown as 0" in TABLE_CAPTION


@pytest.mark.parametrize("width", [80, 100, 160])
def test_cli_table_fits_the_terminal_without_cutting_a_value(width: int) -> None:
    import io

    from rich.cells import cell_len
    from rich.console import Console

    metrics = sample_metrics()
    console = Console(width=width, file=io.StringIO())
    for table in metrics_tables(metrics, "t", width):
        console.print(table)
    lines = console.file.getvalue().splitlines()
    assert max(cell_len(line) for line in lines) <= width
    assert not any("…" in line for line in lines)
    for cell in render_metrics(metrics).rows[0]:
        assert any(cell in line for line in lines), cell  # no value wrapped or cut


def test_cli_run_prints_the_table_of_the_renderer(tmp_path: Path) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(TOML, encoding="utf-8")
    result = CliRunner().invoke(main, ["run", str(scenario), "--duration", "0.05"])
    assert result.exit_code == 0, result.output
    for column in TABLE_COLUMNS:
        if not column.label.startswith(("orientation", "target", "clearance")):  # not here
            assert column.label.split(" ")[0] in result.output
