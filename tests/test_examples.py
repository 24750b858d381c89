"""The examples run and print what they promise (each in a temporary working folder).

The scenario files examples/scenarios/{paper_planar4,panda_circle,ur5_line}.toml reproduce the
built-ins of the same names: same robot, bounds, task, q0 and tuning.
"""

from __future__ import annotations

import dataclasses
import json
import re
import runpy
import sys
from importlib.util import find_spec
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from predik.cli.main import main
from predik.controllers.tuning import Tuning
from predik.scenarios import get_builtin, load_scenario

EXAMPLES = Path(__file__).parents[1] / "examples"
# Extra arguments that shorten an example's runs (its numbers are then not the task's).
SHORT_RUNS = {
    "viable_tail.py": ("--duration", "0.2"),
    "teleop.py": ("--duration", "0.2"),
    "obstacles.py": ("--duration", "0.05", "--only", "planar4-obstacle", "planar4-crossing"),
}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "writes"),
    [
        ("quickstart.py", None),
        ("custom_task.py", None),
        ("clik_drift.py", None),
        ("fast_circle.py", "out/time_scaling.png"),
        ("compare_paper.py", "out/metrics.md"),
        ("viable_tail.py", "out/joint_limit.png"),
        pytest.param(
            "obstacles.py",
            "out/planar4-crossing/clearance.png",
            marks=pytest.mark.skipif(find_spec("coal") is None, reason="needs coal"),
        ),
        pytest.param(
            "teleop.py",
            "out/teleop.png",
            marks=pytest.mark.skipif(
                find_spec("pinocchio") is None or find_spec("ruckig") is None,
                reason="needs the [robots] and [servo] extras",
            ),
        ),
    ],
)
def test_example_runs(
    name: str,
    writes: str | None,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [name, "out", *SHORT_RUNS.get(name, ())])
    runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    assert capsys.readouterr().out.strip()
    if writes is not None:
        assert (tmp_path / writes).stat().st_size > 1000


@pytest.mark.slow
def test_readme_python_blocks_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    readme = (EXAMPLES.parent / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.DOTALL)
    assert blocks, "README.md has no Python example"
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {"__name__": "__readme__"})
    assert (tmp_path / "cycle.npz").stat().st_size > 1000


# The built-ins as files: examples/scenarios/<name>.toml reproduces each built-in --------------

HAS_PINOCCHIO = find_spec("pinocchio") is not None
BUILTIN_FILES = [
    pytest.param("paper-planar4", "paper_planar4.toml", id="paper-planar4"),
    pytest.param(
        "panda-circle",
        "panda_circle.toml",
        id="panda-circle",
        marks=[
            pytest.mark.robots,
            pytest.mark.skipif(not HAS_PINOCCHIO, reason="needs the [robots] extra"),
        ],
    ),
    pytest.param(
        "ur5-line",
        "ur5_line.toml",
        id="ur5-line",
        marks=[
            pytest.mark.robots,
            pytest.mark.skipif(not HAS_PINOCCHIO, reason="needs the [robots] extra"),
        ],
    ),
]


def _reference(task: Any) -> Any:
    """The Cartesian position reference of a position task (``reference``) or pose task."""
    return getattr(task, "reference", None) or task.position


@pytest.mark.parametrize(("name", "file"), BUILTIN_FILES)
def test_the_builtin_scenario_file_reproduces_the_builtin(name: str, file: str) -> None:
    builtin = get_builtin(name)
    loaded = load_scenario(EXAMPLES / "scenarios" / file)
    assert (loaded.name, loaded.description) == (builtin.name, builtin.description)
    assert repr(loaded.robot) == repr(builtin.robot)
    assert loaded.robot.n_joints == builtin.robot.n_joints
    for d in range(4):
        np.testing.assert_allclose(loaded.bounds.of(d), builtin.bounds.of(d), rtol=0, atol=1e-15)
    np.testing.assert_allclose(loaded.q0, builtin.q0, rtol=0, atol=1e-9)
    assert isinstance(loaded.task, type(builtin.task))
    assert loaded.task.position_rows == builtin.task.position_rows
    assert loaded.task.orientation_rows == builtin.task.orientation_rows
    assert loaded.task.duration == builtin.task.duration
    times = np.linspace(0.0, builtin.task.duration, 7)
    for got, want in zip(
        _reference(loaded.task).evaluate(times),
        _reference(builtin.task).evaluate(times),
        strict=True,
    ):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    if builtin.task.orientation_rows:
        np.testing.assert_allclose(
            loaded.task.orientation.evaluate(times)[0],
            builtin.task.orientation.evaluate(times)[0],
            rtol=0,
            atol=1e-12,
        )
    # The error each task measures at q0: the same task, not only the same reference.
    np.testing.assert_allclose(
        loaded.task.error_norms(builtin.q0[None], np.zeros(1))[0],
        builtin.task.error_norms(builtin.q0[None], np.zeros(1))[0],
        atol=1e-12,
    )
    for field in dataclasses.fields(Tuning):
        got, want = getattr(loaded.tuning, field.name), getattr(builtin.tuning, field.name)
        if isinstance(want, np.ndarray) or isinstance(got, np.ndarray):
            np.testing.assert_allclose(np.asarray(got, float), np.asarray(want, float), atol=1e-15)
        else:
            assert got == want, field.name
    got_config, want_config = loaded.predictive, builtin.predictive
    assert got_config.order == want_config.order
    assert got_config.grid.tail == want_config.grid.tail
    np.testing.assert_allclose(got_config.grid.control_ends, want_config.grid.control_ends)
    np.testing.assert_allclose(got_config.grid.prediction_times, want_config.grid.prediction_times)
    assert type(got_config.cost) is type(want_config.cost)
    for key in ("clik_gain", "relinearize", "rate_limit", "soft_beyond_control_horizon", "solver"):
        assert getattr(got_config, key) == getattr(want_config, key), key
    assert loaded.velocity_rate_limit == builtin.velocity_rate_limit
    assert loaded.paper_claims == builtin.paper_claims
    assert loaded.options == builtin.options


@pytest.mark.parametrize(("name", "file"), BUILTIN_FILES)
def test_the_builtin_scenario_file_runs(name: str, file: str, tmp_path: Path) -> None:
    path = tmp_path / "metrics.json"
    result = CliRunner().invoke(
        main, ["run", str(EXAMPLES / "scenarios" / file), "--duration", "0.01", "--json", str(path)]
    )
    assert result.exit_code == 0, result.output
    metrics = json.loads(path.read_text(encoding="utf-8"))
    assert metrics["scenario"] == name
    assert metrics["cycles"] == 10
