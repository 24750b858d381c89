"""Peers configured like predik: every controller of a comparison gets the scenario's bounds,
tolerances and start; one that cannot run is reported and the others' results are written.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("pink")

from click.testing import CliRunner

from predik.cli.main import main
from predik.comparison import (
    COMPARISON_SCHEMA,
    DEFAULT_RUNS,
    run_comparison,
    write_comparison,
)
from predik.controllers.pink_ik import PinkController
from predik.exceptions import WorkspaceError
from predik.robots.pinocchio import PinocchioRobot
from predik.scenarios import scenario_from_dict
from predik.scenarios.robots import robot_home
from predik.simulation import simulate

pytestmark = pytest.mark.robots
UR5_LINE = {"relative_to": "start", "path": "line", "end": [0.0, 0.3, -0.2], "duration": 3.0}


def ur5(**sections) -> dict:
    return {
        "robot": {"type": "urdf", "model": "ur5"},
        "initial": {"q": robot_home("ur5").tolist()},
        "task": UR5_LINE,
    } | sections


@pytest.mark.slow
def test_pink_keeps_the_files_velocity_bound() -> None:
    scenario = scenario_from_dict(ur5(bounds={"velocity": 0.2}))
    result = simulate(scenario.make_controller("pink"), scenario.initial_state(1))
    assert result.metrics["peak"]["velocity"] <= 0.2 + 1e-9
    assert result.metrics["violation"]["velocity"] <= 1e-9
    # Its acceleration too (pink's AccelerationLimit, as predik's k = 1 rate limit).
    assert result.metrics["violation"]["acceleration"] <= 1e-6
    # With the URDF's limits (3.15 rad/s) the same task makes pink exceed 0.2 rad/s.
    urdf = PinkController(
        scenario.robot, scenario.task, scenario.robot.bounds, scenario.sample_time
    )
    free = simulate(urdf, scenario.initial_state(1))
    assert free.metrics["peak"]["velocity"] > 0.22


def test_pink_reads_the_start_tolerance() -> None:
    # The start configuration misses the line's start by about 4 mm: beyond pink's default
    # tolerance (1 mm), within the file's 1 cm.
    home = robot_home("ur5")
    p0 = PinocchioRobot.from_model("ur5").position(home)
    task = {"path": "line", "start": p0.tolist(), "end": (p0 + np.array([0.0, 0.01, 0.0])).tolist()}
    data = ur5(
        initial={"q": (home + np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])).tolist()},
        task=task | {"duration": 0.05},
        controller={"start_tolerance": 0.01},
    )
    loose = scenario_from_dict(data)
    error = np.linalg.norm(loose.task.error(loose.q0, 0.0))
    assert 1e-3 < error < 1e-2
    result = simulate(loose.make_controller("pink"), loose.initial_state(1))
    assert result.metrics["cycles"] == 50
    strict = PinkController(loose.robot, loose.task, loose.bounds, loose.sample_time)
    with pytest.raises(WorkspaceError, match="tolerance"):
        strict.reset(loose.initial_state(1))


def partial_task() -> dict:
    # A position task on two axes: pink tracks full 3-D tasks only, so it cannot be built.
    return ur5(task={**UR5_LINE, "axes": "xy", "duration": 0.05})


def test_a_controller_that_cannot_run_is_reported_and_the_others_written(tmp_path) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    scenario = scenario_from_dict(partial_task(), "partial")
    comparison = run_comparison(scenario, [("predictive", 2), ("pink", 1), ("local-qp", 2)])
    assert [run.label for run in comparison.runs] == ["predictive k=2", "local-qp k=2"]
    [failure] = comparison.failed
    assert failure["controller"] == "pink"
    assert failure["order"] == 1
    assert "tracks a 6-row PoseTask or a 3-row PositionTask" in failure["error"]
    written = {path.name for path in write_comparison(comparison, tmp_path)}
    assert {"metrics.json", "metrics.md", "task_error.png"} <= written
    entries = json.loads((tmp_path / "metrics.json").read_text(encoding="utf-8"))
    jsonschema.validate(entries, COMPARISON_SCHEMA)
    assert [e["controller"] for e in entries] == ["predictive", "local-qp", "pink"]
    assert entries[-1] == failure
    markdown = (tmp_path / "metrics.md").read_text(encoding="utf-8")
    assert "- pink k=1 could not run: the pink baseline tracks a 6-row PoseTask" in markdown


PARTIAL_TOML = """
[robot]
type = "urdf"
model = "ur5"

[initial]
q = [0.0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0.0]

[task]
relative_to = "start"
path = "line"
end = [0.0, 0.3, -0.2]
axes = "xy"
duration = 0.05
"""


@pytest.mark.slow
def test_predik_compare_writes_the_others_when_pink_cannot_run(tmp_path) -> None:
    path = tmp_path / "partial.toml"
    path.write_text(PARTIAL_TOML, encoding="utf-8")
    result = CliRunner().invoke(main, ["compare", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert "pink k=1 could not run" in result.output
    entries = json.loads((tmp_path / "out" / "metrics.json").read_text(encoding="utf-8"))
    failed = [e["controller"] for e in entries if "error" in e]
    ran = [(e["controller"], e["order"]) for e in entries if "error" not in e]
    assert "pink" in failed  # (another peer tracking full tasks only may fail alike)
    assert set(DEFAULT_RUNS) <= set(ran)  # the five runs of predik's controllers are written
    assert entries[-len(failed) :] == [e for e in entries if "error" in e]  # failures last
    assert (tmp_path / "out" / "fig3_velocities_k2.png").is_file()
