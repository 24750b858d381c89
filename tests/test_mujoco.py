"""The MuJoCo plant, its models, the mink baseline and the video (the [mujoco] extra).

References: Pinocchio's forward kinematics, RNEA and gravity of the same URDF; predik's
planar kinematics rewritten as an explicit loop; the closed-form polynomial of a constant
acceleration; pink's differential IK (the same QP as mink's); the Panda's datasheet efforts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

import numpy as np
import pytest
from click.testing import CliRunner

mujoco = pytest.importorskip("mujoco")

from predik.cli.main import main  # noqa: E402
from predik.exceptions import InvalidInputError, ScenarioError  # noqa: E402
from predik.robots.mujoco import mujoco_model, planar_link_masses  # noqa: E402
from predik.robots.planar import PlanarArm  # noqa: E402
from predik.scenarios.builtin import get_builtin  # noqa: E402
from predik.scenarios.loader import scenario_from_dict  # noqa: E402
from predik.simulation.loop import simulate  # noqa: E402
from predik.simulation.mujoco_plant import MujocoRobot  # noqa: E402
from predik.simulation.physics import PlantOptions, make_plant  # noqa: E402
from predik.simulation.realtime import JointCommand, RobotInterface  # noqa: E402


def planar_position(lengths: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The planar arm's end effector by an explicit loop over its links."""
    x = y = angle = 0.0
    for length, qi in zip(lengths, q, strict=True):
        angle += qi
        x += length * np.cos(angle)
        y += length * np.sin(angle)
    return np.array([x, y, 0.0])


def test_planar_model_kinematics_and_masses_match_the_arm() -> None:
    lengths = np.array([1.0, 0.7, 0.5, 0.3])
    arm = PlanarArm(lengths)
    model = mujoco_model(arm)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, (20, 4)):
        position, _ = model.end_effector_pose(q)
        np.testing.assert_allclose(position, planar_position(lengths, q), atol=1e-9, rtol=0)
    np.testing.assert_allclose(model.model.body_mass[1:], lengths * 1.0, rtol=1e-12)
    np.testing.assert_allclose(planar_link_masses(arm), lengths)
    # Gravity along −y: holding the stretched horizontal arm takes Σ m_j g r_j at joint 1.
    data = mujoco.MjData(model.model)
    mujoco.mj_forward(model.model, data)
    centres = np.cumsum(lengths) - lengths / 2
    assert data.qfrc_bias[0] == pytest.approx(9.81 * float(lengths @ centres), rel=1e-12)


@pytest.mark.robots
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_urdf_model_kinematics_and_dynamics_match_pinocchio(name: str) -> None:
    pin = pytest.importorskip("pinocchio")
    from predik.robots.pinocchio import PinocchioRobot

    robot = PinocchioRobot.from_model(name)
    model = mujoco_model(robot)
    assert model.joint_names == robot.joint_names
    lo, hi = robot.bounds.of(0)
    rng = np.random.default_rng(7)
    data = mujoco.MjData(model.model)
    pin_data = robot.model.createData()
    for _ in range(10):
        q = rng.uniform(np.maximum(lo, -3.0), np.minimum(hi, 3.0))
        position, rotation = model.end_effector_pose(q)
        p_ref, R_ref = robot.frame_pose(q)
        np.testing.assert_allclose(position, p_ref, atol=1e-9, rtol=0)
        np.testing.assert_allclose(rotation, R_ref, atol=1e-9, rtol=0)
        # Inverse dynamics: MuJoCo's = Pinocchio's RNEA + the URDF's joint damping b q̇.
        v, a = rng.uniform(-1.0, 1.0, (2, robot.n_joints))
        data.qpos[model.qpos_index], data.qvel[model.dof_index] = q, v
        data.qacc[model.dof_index] = a
        mujoco.mj_inverse(model.model, data)
        tau = pin.rnea(robot.model, pin_data, robot.to_configuration(q), v, a)
        expected = tau + robot.model.damping * v
        np.testing.assert_allclose(data.qfrc_inverse[model.dof_index], expected, atol=1e-9)


@pytest.mark.robots
def test_panda_effort_limits_are_the_datasheet_torques() -> None:
    from predik.robots.pinocchio import PinocchioRobot

    model = mujoco_model(PinocchioRobot.from_model("panda"))
    np.testing.assert_array_equal(model.effort_limit, [87, 87, 87, 87, 12, 12, 12])


def planar_plant(order: int, state: np.ndarray, **options: object) -> MujocoRobot:
    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])
    return MujocoRobot(mujoco_model(arm), order, state, 1e-3, PlantOptions("mujoco", **options))


def test_plant_tracks_a_constant_acceleration_and_holds_against_gravity() -> None:
    q0 = np.array([0.3, 0.5, -0.4, 0.2])
    robot = planar_plant(2, np.column_stack([q0, np.zeros(4)]).ravel())
    assert isinstance(robot, RobotInterface)
    T, a = 1e-3, np.array([2.0, -1.0, 0.5, 3.0])
    for i in range(1, 201):  # q(t) = q0 + a t² / 2, commanded period by period
        t = i * T
        robot.write(JointCommand(a, q0 + a * t * t / 2, a * t, a))
    state = robot.read().reshape(4, 2)
    t = 200 * T
    # Within what holding τ over a 0.25 ms substep while M(q) changes leaves (~1e-7 rad).
    np.testing.assert_allclose(state[:, 0], q0 + a * t * t / 2, atol=1e-6)
    np.testing.assert_allclose(state[:, 1], a * t, atol=1e-5)
    # At rest the servo's torque is the gravity load g(q) (the plane's −y gravity), no more.
    robot = planar_plant(2, np.column_stack([q0, np.zeros(4)]).ravel())
    zero = np.zeros(4)
    robot.write(JointCommand(zero, q0, zero, zero))
    data = mujoco.MjData(robot.mujoco.model)
    data.qpos[:] = q0
    mujoco.mj_forward(robot.mujoco.model, data)
    np.testing.assert_allclose(robot.data.qfrc_applied, data.qfrc_bias, rtol=1e-6)
    np.testing.assert_allclose(robot.read().reshape(4, 2)[:, 0], q0, atol=1e-9)
    metrics = robot.plant_metrics()
    assert metrics["plant"] == "mujoco"
    expected = np.max(np.abs(data.qfrc_bias) / robot.mujoco.effort_limit)
    assert metrics["torque_peak_ratio"] == pytest.approx(expected, rel=1e-6)


def test_velocity_servo_and_measured_acceleration() -> None:
    q0 = np.array([0.3, 0.5, -0.4, 0.2])
    robot = planar_plant(1, q0)
    v = np.array([0.2, -0.1, 0.3, 0.0])
    for i in range(1, 101):
        robot.write(JointCommand(v, q0 + v * i * 1e-3, v, np.zeros(4)))
    # The servo (time constant 0.5 ms) catches each step within the period.
    np.testing.assert_allclose(robot.read(), q0 + v * 0.1, atol=1e-5)
    robot = planar_plant(3, np.column_stack([q0, np.zeros(4), np.zeros(4)]).ravel())
    jerk = np.array([50.0, -20.0, 10.0, 0.0])
    T = 1e-3
    for i in range(1, 51):
        t = i * T
        robot.write(JointCommand(jerk, q0 + jerk * t**3 / 6, jerk * t**2 / 2, jerk * t))
    np.testing.assert_allclose(robot.read().reshape(4, 3)[:, 2], jerk * 50 * T, atol=1e-3)


def test_noise_is_seeded_and_the_delay_holds_one_period() -> None:
    q0 = np.array([0.3, 0.5, -0.4, 0.2])
    xi0 = np.column_stack([q0, np.zeros(4)]).ravel()
    reads = [
        np.array([planar_plant(2, xi0, position_noise=1e-3, seed=s).read() for _ in range(2)])
        for s in (5, 5)
    ]
    np.testing.assert_array_equal(reads[0], reads[1])
    robot = planar_plant(2, xi0, position_noise=1e-3, velocity_noise=2e-2, seed=1)
    samples = np.array([robot.read() for _ in range(2000)]).reshape(-1, 4, 2)
    assert np.std(samples[:, :, 0] - q0) == pytest.approx(1e-3, rel=0.05)
    assert np.std(samples[:, :, 1]) == pytest.approx(2e-2, rel=0.05)
    np.testing.assert_array_equal(robot.executed_states()[0], xi0.reshape(4, 2))
    # With the delay the first period holds ξ0, the second executes the first command.
    robot = planar_plant(2, xi0, command_delay=True)
    a, T = np.full(4, 4.0), 1e-3
    robot.write(JointCommand(a, q0 + a * T * T / 2, a * T, a))
    np.testing.assert_allclose(robot.read().reshape(4, 2)[:, 0], q0, atol=1e-9)
    robot.write(JointCommand(a, q0 + 2 * a * T * T, 2 * a * T, a))
    np.testing.assert_allclose(robot.read().reshape(4, 2)[:, 0], q0 + a * T * T / 2, atol=1e-8)


def test_paper_planar4_closed_loop_on_mujoco_within_bounds() -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive", 2)
    xi0 = scenario.initial_state(2)
    robot = make_plant(PlantOptions("mujoco"), scenario.robot, xi0, 2, controller.sample_time)
    metrics = simulate(controller, xi0, robot=robot).metrics
    assert metrics["plant"] == "mujoco"
    assert metrics["task_error_max"] < 1e-3
    assert max(metrics["violation"].values()) < 1e-9
    assert 0.0 < metrics["torque_peak_ratio"] < 1.0
    assert metrics["command_tracking_error_max"] < 1e-6
    assert metrics["task_progress"] == pytest.approx(1.0)


@pytest.mark.robots
def test_panda_circle_closed_loop_on_mujoco_and_the_mink_peer() -> None:
    pytest.importorskip("pinocchio")
    scenario = get_builtin("panda-circle")
    controller = scenario.make_controller("predictive", 2)
    xi0 = scenario.initial_state(2)
    robot = make_plant(PlantOptions("mujoco"), scenario.robot, xi0, 2, 1e-3)
    metrics = simulate(controller, xi0, 1.0, robot=robot).metrics
    assert metrics["task_error_max"] < 1e-3
    assert max(metrics["violation"].values()) < 1e-9
    assert 0.0 < metrics["torque_peak_ratio"] < 1.0
    # mink and pink solve the same QP (frame and posture tasks, limits): the same velocity.
    pytest.importorskip("mink")
    pytest.importorskip("pink")
    mink, pink = scenario.make_controller("mink"), scenario.make_controller("pink")
    state = scenario.initial_state(1)
    mink.reset(state)
    pink.reset(state)
    for t in (0.0, 0.5e-3, 1e-3):
        np.testing.assert_allclose(
            mink.step(state, t).command, pink.step(state, t).command, atol=1e-6
        )
    with pytest.raises(InvalidInputError, match="order must be 1, got 2"):
        scenario.make_controller("mink", 2)


def test_plant_options_refuse_bad_values() -> None:
    with pytest.raises(InvalidInputError, match="plant must be one of integrator, mujoco"):
        PlantOptions("bullet")
    with pytest.raises(InvalidInputError, match="need the MuJoCo plant"):
        PlantOptions("integrator", position_noise=1e-3)
    with pytest.raises(InvalidInputError, match="velocity_noise must be a finite"):
        PlantOptions("mujoco", velocity_noise=-1.0)
    with pytest.raises(InvalidInputError, match="unknown key 'noise' in \\[plant\\]"):
        PlantOptions.from_value({"type": "mujoco", "noise": 1.0})
    assert PlantOptions.from_value({"type": "mujoco", "command_delay": True}).command_delay
    with pytest.raises(InvalidInputError, match="models URDF robots and planar arms"):
        mujoco_model(object())  # type: ignore[arg-type]


def test_scenario_file_plant() -> None:
    path = Path(__file__).parents[1] / "examples" / "scenarios" / "paper_planar4.toml"
    data = {**tomllib.loads(path.read_text()), "plant": {"type": "mujoco", "position_noise": 1e-5}}
    scenario = scenario_from_dict(data)
    assert scenario.plant == PlantOptions("mujoco", position_noise=1e-5)
    with pytest.raises(ScenarioError, match=r"\[plant\] plant must be one of"):
        scenario_from_dict({**data, "plant": "physx"})


def test_cli_run_on_mujoco_writes_metrics_and_refuses_noise_on_the_integrator(
    tmp_path: Path,
) -> None:
    runner = CliRunner()
    out = tmp_path / "m.json"
    args = ["run", "paper-planar4", "--duration", "0.2", "--plant", "mujoco"]
    result = runner.invoke(main, [*args, "--command-delay", "--json", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads(out.read_text())
    assert metrics["plant"] == "mujoco"
    assert "torque_peak_ratio" in metrics
    result = runner.invoke(main, ["run", "paper-planar4", "--position-noise", "1e-3"])
    assert result.exit_code == 1
    assert "need the MuJoCo plant" in result.output
    result = runner.invoke(main, [*args, "--video", str(tmp_path / "x.avi")])
    assert result.exit_code == 1
    assert "--video must end in .mp4 or .gif" in result.output


def test_video_is_rendered_offscreen(tmp_path: Path) -> None:
    pytest.importorskip("PIL")
    from PIL import Image

    # In a process of its own: MuJoCo picks its OpenGL backend (EGL) when it is imported.
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    path = tmp_path / "run.gif"
    command = [sys.executable, "-c", "from predik.cli.entry import main; main()"]
    command += ["run", "paper-planar4"]
    command += ["--duration", "0.4", "--plant", "mujoco", "--video", str(path)]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr + done.stdout
    with Image.open(path) as image:
        assert image.n_frames == 11  # t = 0, 0.04, …, 0.4 s: 25 frames per second
        assert image.size == (480, 360)
        colours = image.convert("RGB").getcolors(1 << 16)
        assert colours is not None
        assert len(colours) > 4  # not a blank frame
