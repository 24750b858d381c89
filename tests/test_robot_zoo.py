"""Robots nobody on the project wrote: example-robot-data arms by ``model = NAME`` and small
handmade URDFs (prismatic, continuous, revolute and mimic joints).

For each: predik's kinematics against Pinocchio's own model of the full configuration (built by
hand here: every joint of the URDF, locked joints at their neutral position, continuous joints
as (cos θ, sin θ), mimic joints by their law read from the XML), and a short closed-loop run of
the predictive controller (k = 2, 1 kHz) on a 2 cm line that exceeds no bound and tracks within
1e-6 m.

Each also runs the local QP, the pseudoinverse and pink on the same file, and the default
posture (q̄ = q0) moves the joints at most 1.5 times as fast as pink's. The line is written
relative to the start pose (``relative_to = "start"``): no coordinates computed by hand.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

pin = pytest.importorskip("pinocchio")

from predik.cli.main import main  # noqa: E402
from predik.exceptions import ScenarioError  # noqa: E402
from predik.robots.models import robots_directory  # noqa: E402
from predik.robots.pinocchio import PinocchioRobot  # noqa: E402
from predik.scenarios import scenario_from_dict  # noqa: E402
from predik.scenarios.robots import urdf_robot  # noqa: E402
from predik.simulation import simulate  # noqa: E402

pytestmark = pytest.mark.robots
DATA = Path(__file__).parent / "data"
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
LINE = np.array([0.012, -0.01, 0.013])  # [m]: the task's displacement, 2 cm
DURATION = 0.4  # [s]

# name: the [robot] table (model = NAME or a handmade URDF) and the direction of each joint's
# start offset from mid-range (away from the straight, singular configurations).
ROBOTS: dict[str, dict[str, object]] = {
    "ur3": {"model": "ur3"},
    "ur10": {"model": "ur10"},
    "z1": {"model": "z1"},  # its end-effector name is a link's and a joint's
    "xarm7": {"model": "xarm7"},
    "kinova": {"model": "kinova"},  # three continuous joints
    "so101": {"model": "so101"},
    "talos_arm": {"model": "talos_arm"},
    "baxter": {"model": "baxter"},  # the right arm, by active_joints
    "tiago": {"model": "tiago_no_hand"},  # a prismatic torso and the arm
    "panda": {"model": "panda"},  # a mimic finger, locked with its master
    "prc_arm": {"urdf": str(DATA / "prc_arm.urdf"), "end_effector": "tool"},
    "mimic_arm": {"urdf": str(DATA / "mimic_arm.urdf"), "end_effector": "tool"},
}


# Start configurations where the default one is close to singular.
STARTS = {"mimic_arm": [0.5, -0.5, -0.9, 0.4, 0.025]}


def line_task() -> dict[str, object]:
    """A position task along LINE from the end effector's start position (no coordinates)."""
    return {"type": "position", "relative_to": "start", "path": "line", "end": LINE.tolist()} | {
        "duration": DURATION
    }


def robot_table(name: str) -> dict[str, object]:
    return {"type": "urdf", **ROBOTS[name]}


def start_configuration(robot: PinocchioRobot) -> np.ndarray:
    """Mid-range plus a quarter of each half-range, with alternating signs (0.6 rad unbounded)."""
    lo, hi = robot.bounds.position_min, robot.bounds.position_max
    finite = np.isfinite(lo) & np.isfinite(hi)
    signs = np.where(np.arange(robot.n_joints) % 2 == 0, 1.0, -1.0)
    lo, hi = np.where(finite, lo, 0.0), np.where(finite, hi, 0.0)
    offset = 0.25 * signs * np.minimum(0.5 * (hi - lo), 2.0)
    return np.where(finite, 0.5 * (lo + hi) + offset, 0.6 * signs)


def urdf_mimics(path: Path) -> dict[str, tuple[str, float, float]]:
    laws = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        tag = joint.find("mimic")
        if tag is not None:
            laws[joint.get("name")] = (
                tag.get("joint"),
                float(tag.get("multiplier", 1.0)),
                float(tag.get("offset", 0.0)),
            )
    return laws


def reference_kinematics(robot: PinocchioRobot, q: np.ndarray):
    """Frame pose and Jacobian of q from Pinocchio's model of the whole URDF, built by hand."""
    raw = pin.buildModelFromUrdf(str(robot.urdf))  # every joint independent, mimic ones too
    laws = urdf_mimics(robot.urdf)
    values = dict(zip(robot.joint_names, q, strict=True))
    configuration = np.zeros(raw.nq)
    for j in range(1, raw.njoints):
        name, start, width = raw.names[j], raw.idx_qs[j], raw.nqs[j]
        if name in laws and name not in values:
            master, multiplier, offset = laws[name]
            neutral = np.clip(0.0, *raw_limits(raw, master))
            value = multiplier * values.get(master, neutral) + offset
        else:
            value = values.get(name, np.clip(0.0, *raw_limits(raw, name)))
        if width == 2:  # continuous
            configuration[start : start + 2] = np.cos(value), np.sin(value)
        else:
            configuration[start] = value
    data = raw.createData()
    matches = [i for i, f in enumerate(raw.frames) if f.name == robot.end_effector]
    if len(matches) > 1:  # the name is ambiguous: predik's alias frame says which type
        kind = robot.frame_name.rsplit("@", 1)[1].upper()
        matches = [i for i in matches if raw.frames[i].type == getattr(pin.FrameType, kind)]
    J = pin.computeFrameJacobian(raw, data, configuration, matches[0], LWA)
    columns = {raw.names[j]: raw.idx_vs[j] for j in range(1, raw.njoints)}
    expected = J[:, [columns[name] for name in robot.joint_names]]
    for name, (master, multiplier, _) in laws.items():
        if master in values and name in columns:  # the chain rule of a free mimic joint
            expected[:, robot.joint_names.index(master)] += multiplier * J[:, columns[name]]
    placement = data.oMf[matches[0]]
    return placement.translation.copy(), placement.rotation.copy(), expected


def raw_limits(raw, name: str) -> tuple[float, float]:
    joint = raw.getJointId(name)
    start = raw.idx_qs[joint]
    if raw.nqs[joint] == 2:
        return -np.inf, np.inf
    return float(raw.lowerPositionLimit[start]), float(raw.upperPositionLimit[start])


@pytest.fixture(scope="module", params=list(ROBOTS))
def case(request):
    """(robot, scenario): a 2 cm line from the start pose, k = 2, the file defaults."""
    name = request.param
    robot, _ = urdf_robot(dict(ROBOTS[name]))
    q0 = np.array(STARTS[name]) if name in STARTS else start_configuration(robot)
    data = {
        "name": f"zoo-{name}",
        "robot": robot_table(name),
        "task": line_task() | {"timing": "trapezoidal", "acceleration_time": 0.1},
        "initial": {"q": q0.tolist()},
        "controller": {"order": 2, "sample_time": 1e-3},  # the defaults of a file
    }
    return robot, scenario_from_dict(data)


def test_kinematics_equal_pinocchios_of_the_whole_urdf(case):
    robot, scenario = case
    rng = np.random.default_rng(7)
    q0 = scenario.q0
    lo, hi = robot.bounds.position_min, robot.bounds.position_max
    for q in [q0, *np.clip(q0 + rng.uniform(-0.5, 0.5, (3, robot.n_joints)), lo, hi)]:
        p, R, J = reference_kinematics(robot, q)
        p_robot, R_robot = robot.frame_pose(q)
        np.testing.assert_allclose(p_robot, p, atol=1e-13)
        np.testing.assert_allclose(R_robot, R, atol=1e-13)
        np.testing.assert_allclose(robot.frame_jacobian(q), J, atol=1e-13)


def test_predictive_k2_tracks_a_line_within_every_bound(case):
    robot, scenario = case
    result = simulate(scenario.make_controller(), scenario.initial_state())
    metrics = result.metrics
    assert metrics["task_error_max"] < 1e-6
    for derivative in ("position", "velocity", "acceleration"):
        assert metrics["violation"][derivative] == 0.0, derivative
    q, qd = result.log.state[:, :, 0], result.log.state[:, :, 1]
    bounds = scenario.bounds
    assert np.all((q >= bounds.position_min) & (q <= bounds.position_max))
    assert np.all((qd >= bounds.velocity_min) & (qd <= bounds.velocity_max))
    # The end of the run: the frame at p0 + d, both from Pinocchio's model of the URDF.
    p_start, _, _ = reference_kinematics(robot, scenario.q0)
    p_end, _, _ = reference_kinematics(robot, q[-1])
    np.testing.assert_allclose(p_end, p_start + LINE, atol=1e-6)


def test_a_continuous_joint_turns_through_pi():
    # The turn starts 0.01 rad short of π and the line runs along its tangent: q holds the
    # angle itself, so it passes π without a jump (Pinocchio sees (cos θ, sin θ)).
    robot, _ = urdf_robot(dict(ROBOTS["prc_arm"]))
    q0 = np.array([0.05, np.pi - 0.01, 0.4, -0.7])
    p0 = robot.position(q0)
    tangent = robot.position_jacobian(q0)[:, 1]
    end = p0 + 0.03 * tangent / np.linalg.norm(tangent)
    scenario = scenario_from_dict(
        {
            "robot": robot_table("prc_arm"),
            "task": {"type": "position", "path": "line", "start": p0.tolist(), "end": end.tolist()}
            | {"timing": "trapezoidal", "duration": DURATION, "acceleration_time": 0.1},
            "initial": {"q": q0.tolist()},
            "controller": {"order": 2, "sample_time": 1e-3, "range_reference": q0.tolist()},
        }
    )
    result = simulate(scenario.make_controller(), scenario.initial_state())
    turn = result.log.state[:, 1, 0]
    assert result.metrics["task_error_max"] < 1e-6
    assert turn[-1] > np.pi + 0.02  # through π, not wrapped to -π
    assert np.max(np.abs(np.diff(turn))) < 1e-3  # [rad per 1 ms cycle]: no jump
    np.testing.assert_allclose(
        reference_kinematics(robot, result.log.state[-1, :, 0])[0], end, atol=1e-6
    )


@pytest.mark.parametrize("name", ["kinova", "z1", "mimic_arm"])
def test_pink_runs_on_continuous_mimic_and_ambiguous_frames(name):
    # pink gets Pinocchio's configuration (cos θ, sin θ) and a unique frame name.
    robot, _ = urdf_robot(dict(ROBOTS[name]))
    q0 = np.array(STARTS[name]) if name in STARTS else start_configuration(robot)
    scenario = scenario_from_dict(
        {
            "robot": robot_table(name),
            "task": line_task(),
            "initial": {"q": q0.tolist()},
            "controller": {"sample_time": 1e-3},
        }
    )
    result = simulate(scenario.make_controller("pink"), scenario.initial_state(1))
    # pink corrects the error of one sample ahead: a small lag, no divergence.
    assert result.metrics["task_error_max"] < 1e-3
    assert result.metrics["violation"]["velocity"] == 0.0


# --- the [robot] table's keys ---------------------------------------------------------------


def test_toml_tool_offset_frame_type_and_active_joints():
    table = {"type": "urdf", "model": "z1", "end_effector": "gripperStator"}
    with pytest.raises(ScenarioError, match=r"'gripperStator' is ambiguous .*frame_type = 'body'"):
        scenario_from_dict({"robot": table, "task": {"type": "position"}})
    table |= {"frame_type": "body", "tool_offset": [0.05, 0.0, 0.0], "tool_rpy": [0.0, 0.0, 0.3]}
    table |= {"active_joints": ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]}
    robot, _ = urdf_robot({key: value for key, value in table.items() if key != "type"})
    q0 = np.array([0.2, 0.5, -0.8, 0.3, 0.4, -0.6])
    scenario = scenario_from_dict(
        {"robot": table, "task": line_task(), "initial": {"q": q0.tolist()}}
    )
    # The TCP is 5 cm along the stator body's x axis (Pinocchio's own model, by hand).
    raw = pin.buildModelFromUrdf(str(robot.urdf))
    body = next(
        i for i, f in enumerate(raw.frames) if f.name == "gripperStator" and f.type == pin.BODY
    )
    data = raw.createData()
    pin.framesForwardKinematics(raw, data, np.append(q0, 0.0))  # the gripper at 0 (neutral)
    tcp = data.oMf[body].translation + data.oMf[body].rotation @ [0.05, 0.0, 0.0]
    np.testing.assert_allclose(scenario.robot.position(q0), tcp, atol=1e-14)
    assert scenario.robot.joint_names == tuple(table["active_joints"])


def test_toml_robot_key_errors():
    base = {"type": "urdf", "urdf": str(DATA / "prc_arm.urdf"), "end_effector": "tool"}
    task = {"type": "position"}
    with pytest.raises(ScenarioError, match="gives both 'locked_joints' and 'active_joints'"):
        scenario_from_dict(
            {"robot": base | {"locked_joints": ["lift"], "active_joints": ["turn"]}, "task": task}
        )
    with pytest.raises(ScenarioError, match="active_joints must be a list of joint names"):
        scenario_from_dict({"robot": base | {"active_joints": "turn"}, "task": task})
    with pytest.raises(ScenarioError, match=r"active joints \['wrist'\] are not in the model"):
        scenario_from_dict({"robot": base | {"active_joints": ["wrist"]}, "task": task})
    with pytest.raises(ScenarioError, match=r"tool_offset must have shape \(3,\)"):
        scenario_from_dict({"robot": base | {"tool_offset": [0.1]}, "task": task})
    with pytest.raises(ScenarioError, match=r"unknown robot model 'ur11'; known models: .*ur10"):
        scenario_from_dict({"robot": {"type": "urdf", "model": "ur11"}, "task": task})


# --- predik robot -----------------------------------------------------------------------------


def test_cli_robot_prints_joints_frames_and_the_pose():
    q = [0.2, 0.5, -0.8, 0.3, 0.4, -0.6]
    result = CliRunner().invoke(main, ["robot", "z1", "--q", ",".join(map(str, q))])
    assert result.exit_code == 0, result.output
    out = result.output
    assert "│ joint1       │ revolute │ active │      ±2.618 rad │ ±3.142 rad/s │" in out
    assert "jointGripper │ revolute │ locked" in out
    assert "gripperStator (fixed_joint) *, gripperStator (body) *" in out
    assert "acceleration: assumed; jerk: assumed" in out
    raw = pin.buildModelFromUrdf(str(robots_directory() / "z1_description/urdf/z1.urdf"))
    body = next(
        i for i, f in enumerate(raw.frames) if f.name == "gripperStator" and f.type == pin.BODY
    )
    data = raw.createData()
    pin.framesForwardKinematics(raw, data, np.append(q, 0.0))
    expected = ", ".join(f"{value:.6g}" for value in data.oMf[body].translation)
    assert re.search(rf"position \[m\] │ +\[{re.escape(expected)}\] │", out)


def test_cli_robot_units_of_prismatic_and_mimic_joints():
    result = CliRunner().invoke(main, ["robot", str(DATA / "mimic_arm.urdf"), "--frame", "tool"])
    assert result.exit_code == 0, result.output
    assert "│ finger_a_joint │ prismatic │ active " in result.output
    assert "[0, 0.04] m │   ±0.1 m/s │     ±10 m/s² │   ±5000 m/s³" in result.output
    assert "mimic = 0.5 · elbow + 0.1" in result.output
    assert "[-1.2, 1] rad" in result.output  # the elbow, narrowed by its mimic's limits


def test_cli_robot_errors():
    runner = CliRunner()
    result = runner.invoke(main, ["robot", "ur11"])
    assert result.exit_code == 1
    assert "unknown robot model 'ur11'; known models: a1," in result.output
    result = runner.invoke(main, ["robot", "ur5", "--q", "1,2"])
    assert result.exit_code == 1
    assert "q must have shape (6,), got (2,)" in result.output
    result = runner.invoke(main, ["robot", "ur5", "--q", "1,x"])
    assert result.exit_code == 2
    assert "give numbers separated by commas" in result.output
    result = runner.invoke(main, ["robot", "z1", "--frame", "gripperStator"])
    assert result.exit_code == 1
    assert "choose one with frame_type = 'body' or 'fixed_joint'" in result.output


@pytest.mark.parametrize("tail", ["zero", "viable"])
def test_unbounded_joints_with_the_default_posture_and_either_tail(tail):
    # The Kinova's three continuous joints have no position bound: the horizon's state rows
    # (zero tail) and the braking rows (viable tail) drop them, and the posture cost's
    # mid-range q̄ and range weight stay finite for them.
    robot, _ = urdf_robot(dict(ROBOTS["kinova"]))
    q0 = start_configuration(robot)
    scenario = scenario_from_dict(
        {
            "robot": robot_table("kinova"),
            "task": line_task() | {"timing": "trapezoidal", "acceleration_time": 0.1},
            "initial": {"q": q0.tolist()},
            "controller": {"order": 2, "sample_time": 1e-3, "tail": tail},
        }
    )
    result = simulate(scenario.make_controller(), scenario.initial_state())
    assert np.isfinite(result.log.state).all()
    assert result.metrics["task_error_max"] < 1e-6
    assert result.metrics["violation"]["velocity"] == 0.0


def test_every_controller_runs_and_the_default_posture_moves_like_pinks(case):
    _, scenario = case
    peaks = {}
    for kind in ("predictive", "local-qp", "pinv", "pink"):
        order = 1 if kind in ("pinv", "pink") else None
        result = simulate(scenario.make_controller(kind, order), scenario.initial_state(order))
        assert np.isfinite(result.log.state).all(), kind
        assert result.metrics["task_error_max"] < 1e-3, kind
        peaks[kind] = result.metrics["peak"]["velocity"]
    # The default posture keeps the arm where it starts, as pink's PostureTask does: no
    # self-motion of its own (measured: 0.92 to 1.27 times pink's peak joint speed).
    assert peaks["predictive"] <= 1.5 * peaks["pink"]
