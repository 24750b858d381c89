"""The TOML loader, its errors, and the command line (run, scenarios)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from predik.cli.main import main
from predik.exceptions import ScenarioError
from predik.scenarios import load_scenario

EXAMPLE = Path(__file__).parents[1] / "examples" / "scenarios" / "planar4_fast_circle.toml"

MINIMAL = """
[robot]
link_lengths = [1.0, 1.0, 1.0]
[task]
path = "line"
start = [2.0, 0.5]
end = [1.5, 1.0]
duration = 1.0
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_example_file_loads_with_every_key() -> None:
    scenario = load_scenario(EXAMPLE)
    assert scenario.name == "planar4-fast-circle"
    assert scenario.order == 2
    assert scenario.bounds.velocity_max.tolist() == [4.0] * 4
    assert scenario.predictive.grid.n_prediction == 40
    # The default initial configuration lies on the start point (0.5, 2.0).
    start = scenario.robot.position(scenario.q0)
    np.testing.assert_allclose(start, [0.5, 2.0], atol=1e-10)


def test_minimal_file_defaults(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, MINIMAL))
    assert scenario.name == "s"
    assert np.isinf(scenario.bounds.velocity_max).all()
    assert scenario.task.duration == 1.0
    np.testing.assert_allclose(scenario.robot.position(scenario.q0), [2.0, 0.5], atol=1e-10)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("bogus = 1\n", r"unknown key 'bogus' in the scenario file"),
        ("[controller]\nordr = 2\n", r"unknown key 'ordr' in \[controller\]"),
        ("[bounds]\nvelocty = 2\n", r"unknown key 'velocty' in \[bounds\]"),
        ("[initial]\nq0 = [0, 0, 0]\n", r"unknown key 'q0' in \[initial\]"),
    ],
)
def test_unknown_keys_are_named(tmp_path: Path, extra: str, message: str) -> None:
    text = extra + MINIMAL if not extra.startswith("[") else MINIMAL + extra
    with pytest.raises(ScenarioError, match=message):
        load_scenario(write(tmp_path, text))


def test_unknown_task_key_is_named(tmp_path: Path) -> None:
    text = MINIMAL.replace('path = "line"', 'path = "line"\nradius = 2.0')
    with pytest.raises(ScenarioError, match=r"unknown key 'radius' in \[task\]"):
        load_scenario(write(tmp_path, text))


def test_missing_sections_and_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"needs a \[robot\] table"):
        load_scenario(write(tmp_path, '[task]\npath = "line"\n'))
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "absent.toml")
    with pytest.raises(ScenarioError, match="unknown scenario 'no-such'"):
        load_scenario("no-such")
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario(write(tmp_path, "[robot\n"))


def test_inconsistent_values_are_reported(tmp_path: Path) -> None:
    bad_bounds = MINIMAL + "[bounds]\nposition_min = [1, 0, 0]\nposition_max = [0, 1, 1]\n"
    with pytest.raises(ScenarioError, match=r"joint 1: position_min = 1.0 exceeds"):
        load_scenario(write(tmp_path, bad_bounds))
    far = MINIMAL.replace("end = [1.5, 1.0]", "end = [5.0, 1.0]")
    with pytest.raises(ScenarioError, match="leaves the workspace"):
        load_scenario(write(tmp_path, far))


def test_cli_scenarios_lists_builtin() -> None:
    result = CliRunner().invoke(main, ["scenarios"])
    assert result.exit_code == 0
    assert "paper-planar4" in result.output


def test_cli_unknown_scenario_fails_cleanly() -> None:
    result = CliRunner().invoke(main, ["run", "no-such-scenario"])
    assert result.exit_code == 1
    assert "unknown scenario 'no-such-scenario'" in result.output


def test_cli_run_writes_json_plots_and_log(tmp_path: Path) -> None:
    scenario = write(tmp_path, MINIMAL + "[controller]\norder = 1\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(
        main,
        [
            "run",
            str(scenario),
            "--duration",
            "0.2",
            "--json",
            str(out / "m.json"),
            "--plots",
            str(out / "plots"),
            "--log",
            str(out / "log.npz"),
        ],
    )
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "m.json").read_text())
    assert metrics["cycles"] == 200
    assert metrics["order"] == 1
    for key in (
        "task_error_max",
        "violation",
        "peak",
        "control_rms",
        "fallback_cycles",
        "cycle_time_s",
        "qp",
    ):
        assert key in metrics
    assert metrics["qp"] == {"variables": 30, "equalities": 20, "inequalities": 0}
    for name in ("positions", "velocities", "accelerations", "task_error"):
        assert (out / "plots" / f"{name}.png").stat().st_size > 10_000
    with np.load(out / "log.npz") as log:
        assert log["command"].shape == (200, 3)
        assert np.isfinite(log["command"]).all()


def test_growing_grid_presets() -> None:
    from predik import InvalidInputError, TimeGrid

    grid = TimeGrid.doubling(2e-3)
    np.testing.assert_allclose(grid.control_ends, 2e-3 * 2.0 ** np.arange(10))
    np.testing.assert_allclose(grid.prediction_times, TimeGrid.table1(2e-3).prediction_times)
    np.testing.assert_allclose(grid.control_durations[1:], grid.control_ends[:-1])
    sparse = TimeGrid.growing(1e-3, n_control=4, factor=8.0)
    np.testing.assert_allclose(sparse.control_ends, [1e-3, 8e-3, 64e-3, 512e-3])
    with pytest.raises(InvalidInputError, match=r"factor must be > 1, got 1\.0"):
        TimeGrid.growing(1e-3, 4, 1.0)
    with pytest.raises(InvalidInputError, match="n_control must be an integer >= 1, got 0"):
        TimeGrid.growing(1e-3, 0)


def test_growing_grid_from_toml(tmp_path: Path) -> None:
    text = MINIMAL + "[controller]\ngrid = { n_control = 4, factor = 8.0 }\n"
    scenario = load_scenario(write(tmp_path, text))
    np.testing.assert_allclose(scenario.predictive.grid.control_ends, [1e-3, 8e-3, 64e-3, 0.512])


def test_docs_show_the_example_file() -> None:
    page = (EXAMPLE.parents[2] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    block = page.split("```toml\n", 1)[1].split("```", 1)[0]
    lines = [line for line in EXAMPLE.read_text(encoding="utf-8").splitlines() if line]
    assert [line for line in block.splitlines() if line] == lines[1:]  # minus the file's comment


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            "[bounds]\nvelocity = [1, 2]\n",
            r"\[bounds\] velocity must have shape \(3,\), got \(2,\)",
        ),
        ("[bounds]\nvelocity = true\n", r"\[bounds\] velocity must be a number or a list of 3"),
        ('[controller]\nsample_time = "fast"\n', r"\[controller\] sample_time must be a number"),
        ("[controller]\norder = 2.9\n", r"\[controller\] order must be an integer, got 2\.9"),
        ("[controller]\norder = true\n", r"\[controller\] order must be an integer, got True"),
        ("[controller]\nrelinearize = true\n", r"\[controller\] relinearize must be an integer"),
        ("[controller]\nrate_limit = 1\n", r"\[controller\] rate_limit must be true or false"),
        (
            '[controller]\nsolver_settings = "x"\n',
            r"\[controller\] solver_settings must be a table",
        ),
        (
            '[controller]\ncost = "minimum-effort"\ninput_weight = 0.5\n',
            r"\[controller\] input_weight applies to cost = 'joint-range' only",
        ),
        (
            "[controller]\ngrid = { n_control = 2.5, factor = 2.0 }\n",
            r"\[controller.grid\] n_control must be an integer, got 2\.5",
        ),
        ("[initial]\nq = [0.1, 0.2]\n", r"\[initial\] q must have shape \(3,\), got \(2,\)"),
    ],
)
def test_values_of_the_wrong_type_are_named(tmp_path: Path, extra: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        load_scenario(write(tmp_path, MINIMAL + extra))


def test_duration_of_the_wrong_type_is_named(tmp_path: Path) -> None:
    text = MINIMAL.replace("duration = 1.0", "duration = [1]")
    with pytest.raises(ScenarioError, match=r"\[task\] duration must be a number, got \[1\]"):
        load_scenario(write(tmp_path, text))


def test_a_builtin_of_a_missing_extra_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    from predik.scenarios import builtin

    monkeypatch.setattr(builtin, "_BUILTINS", {"paper-planar4": builtin._BUILTINS["paper-planar4"]})
    with pytest.raises(ScenarioError, match=r"needs the \[robots\] extra: pip install"):
        load_scenario("panda-circle")
