"""Bounds nobody invented: the acceleration and jerk bounds a URDF cannot hold are said to be
assumed (a warning, a metrics field with units per joint type), and files set them per joint.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from click.testing import CliRunner

from mini_arm import MINI_JOINTS, MINI_Q0, mini_urdf
from predik.cli.main import main
from predik.exceptions import ScenarioError
from predik.robots.models import GENERIC_ACCELERATION, GENERIC_JERK
from predik.scenarios import get_builtin, scenario_from_dict
from predik.scenarios.scenario import assumed_bounds_note
from predik.simulation import simulate
from predik.simulation.metrics import METRICS_SCHEMA

pytestmark = pytest.mark.robots


def mini(folder, bounds=None, **robot) -> dict:
    return {
        "robot": {"type": "urdf", "urdf": str(mini_urdf(folder)), "end_effector": "tool"} | robot,
        "initial": {"q": MINI_Q0},
        "task": {"relative_to": "start", "path": "line", "end": [0.02, 0.01, -0.01]}
        | {"duration": 0.05},
        "bounds": bounds or {},
    }


def test_every_assumed_bound_is_listed_with_the_unit_of_its_joint(tmp_path) -> None:
    scenario = scenario_from_dict(mini(tmp_path))
    units = {"slider": ("m/s²", "m/s³"), "turn": ("rad/s²", "rad/s³")}
    expected = []
    for derivative, value, index in (
        ("acceleration", GENERIC_ACCELERATION, 0),
        ("jerk", GENERIC_JERK, 1),
    ):
        for joint in MINI_JOINTS:
            unit = units.get(joint, ("rad/s²", "rad/s³"))[index]
            expected.append(
                {"joint": joint, "derivative": derivative, "value": value, "unit": unit}
            )
    assert list(scenario.assumed_bounds) == expected
    assert GENERIC_ACCELERATION == 10.0
    assert GENERIC_JERK == 5000.0
    note = assumed_bounds_note(scenario.assumed_bounds)
    assert "acceleration ±10 m/s² (slider); acceleration ±10 rad/s² (turn, elbow, wrist)" in note


def test_a_file_sets_bounds_per_joint_by_name(tmp_path) -> None:
    bounds = {"acceleration": {"slider": 2.0, "wrist": 30.0}, "jerk_max": {"elbow": 900.0}}
    scenario = scenario_from_dict(mini(tmp_path, bounds))
    np.testing.assert_array_equal(scenario.bounds.acceleration_max, [2.0, 10.0, 10.0, 30.0])
    np.testing.assert_array_equal(scenario.bounds.acceleration_min, [-2.0, -10.0, -10.0, -30.0])
    np.testing.assert_array_equal(scenario.bounds.jerk_max, [5000.0, 5000.0, 900.0, 5000.0])
    np.testing.assert_array_equal(scenario.bounds.jerk_min, [-5000.0] * 4)
    assumed = {(b["derivative"], b["joint"]) for b in scenario.assumed_bounds}
    assert assumed == {
        ("acceleration", "turn"),
        ("acceleration", "elbow"),
        ("jerk", "slider"),
        ("jerk", "turn"),
        ("jerk", "wrist"),
    }
    # The URDF's own bounds stay where the file names no joint.
    np.testing.assert_array_equal(scenario.bounds.velocity_max, [0.5, 2.0, 2.0, 3.0])


def test_given_bounds_are_not_assumed(tmp_path) -> None:
    scenario = scenario_from_dict(
        mini(tmp_path, {"jerk": [100.0, 200.0, 300.0, 400.0]}, acceleration=12.0)
    )
    assert scenario.assumed_bounds == ()
    assert get_builtin("panda-circle").assumed_bounds == ()  # the datasheet's
    ur5 = get_builtin("ur5-line").assumed_bounds  # Universal Robots publish none
    assert len(ur5) == 12
    assert {b["value"] for b in ur5} == {15.0, 5000.0}


@pytest.mark.parametrize(
    ("bounds", "message"),
    [
        (
            {"acceleration": {"shoulder": 2.0}},
            r"\[bounds\] acceleration names the joint 'shoulder', which the robot does not "
            r"have; its joints: slider, turn, elbow, wrist",
        ),
        ({"velocity": {"elbow": -1.0}}, r"\[bounds\] velocity.elbow must not be negative"),
        ({"jerk_min": {"elbow": "fast"}}, r"\[bounds\] jerk_min.elbow must be a number"),
    ],
)
def test_per_joint_mistakes_are_named(tmp_path, bounds, message) -> None:
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(mini(tmp_path, bounds))


def test_the_metrics_carry_the_assumed_bounds(tmp_path) -> None:
    from test_metrics_schema import violations

    scenario = scenario_from_dict(mini(tmp_path, {"acceleration": {"slider": 2.0}}))
    result = simulate(
        scenario.make_controller(),
        scenario.initial_state(),
        0.01,
        assumed_bounds=scenario.assumed_bounds,
    )
    assert result.metrics["assumed_bounds"] == list(scenario.assumed_bounds)
    assert violations(result.metrics, METRICS_SCHEMA) == []
    assert (
        simulate(scenario.make_controller(), scenario.initial_state(), 0.01).metrics[
            "assumed_bounds"
        ]
        == []
    )


def test_the_command_line_warns_and_writes_them(tmp_path) -> None:
    toml = tmp_path / "mini.toml"
    toml.write_text(
        f"""
[robot]
type = "urdf"
urdf = "{mini_urdf(tmp_path)}"
end_effector = "tool"

[initial]
q = {MINI_Q0}

[bounds]
acceleration = {{ slider = 2.0, turn = 4.0, elbow = 4.0, wrist = 4.0 }}

[task]
relative_to = "start"
path = "line"
end = [0.02, 0.01, -0.01]
duration = 0.02
""",
        encoding="utf-8",
    )
    out = tmp_path / "m.json"
    result = CliRunner().invoke(main, ["run", str(toml), "--json", str(out)])
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())  # rich wraps long lines
    assert "warning: assumed bounds" in text
    assert "jerk ±5000 m/s³ (slider); jerk ±5000 rad/s³ (turn, elbow, wrist)" in text
    assert "acceleration ±" not in text  # the file gives every joint's
    entries = json.loads(out.read_text(encoding="utf-8"))["assumed_bounds"]
    assert [(e["joint"], e["unit"]) for e in entries][:2] == [
        ("slider", "m/s³"),
        ("turn", "rad/s³"),
    ]
