"""The HTML viewer: the page holds the whole run, loads nothing, and Chromium draws the robot."""

from __future__ import annotations

import base64
import dataclasses
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

pytest.importorskip("meshcat", reason="the viewer needs the [viewer] extra (meshcat)")

import umsgpack

from predik import get_builtin, load_scenario
from predik.cli.main import main
from predik.scenarios.builtin import paper_planar4
from predik.simulation.log import RunLog
from predik.simulation.loop import simulate
from predik.viewer import Obstacle, RunView, build_page
from predik.viewer.plots import envelope
from predik.viewer.shapes import _quaternions_xyzw

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium is not installed (apt-get install chromium)"
)


def _block(page: str, element_id: str) -> object:
    match = re.search(rf'<script type="application/json" id="{element_id}">(.*?)</script>', page)
    assert match is not None, element_id
    return json.loads(match.group(1))


def _array(text: str, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype=dtype).reshape(shape)


@pytest.fixture(scope="module")
def planar_run() -> tuple[object, RunLog]:
    spec = paper_planar4()
    controller = spec.make_controller("predictive")
    result = simulate(
        controller, spec.initial_state(2), 0.3, scenario=spec.name, record_prediction=True
    )
    return spec, result.log


@pytest.fixture(scope="module")
def planar_page(planar_run: tuple[object, RunLog]) -> str:
    spec, log = planar_run
    return build_page(spec, [RunView("predictive k=2", log)])  # type: ignore[arg-type]


def test_page_holds_every_sample_configuration(planar_run, planar_page):
    _, log = planar_run
    data = _block(planar_page, "predik-data")
    run = data["runs"][0]
    samples, n = log.positions.shape
    assert run["samples"] == samples == 301
    q = _array(run["q"], "<f8", (samples, n))
    np.testing.assert_array_equal(q, log.positions)  # bit for bit: every sample, every joint
    np.testing.assert_array_equal(_array(run["time"], "<f8", (samples,)), log.time)
    # Keyframes every 20 samples (50 per second at 1 kHz) and the last sample.
    assert run["frames"] == [*range(0, 301, 20)]


def test_animation_poses_are_the_logged_configurations(planar_run, planar_page):
    """The keyframes' link poses are the forward kinematics of the logged q at those samples."""
    _, log = planar_run
    scene = _block(planar_page, "predik-scene")
    commands = [umsgpack.unpackb(base64.b64decode(text)) for text in scene]
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    clips = {entry["path"]: entry["clip"] for entry in animation["animations"]}
    # The end-effector sphere of the stick drawing sits at the planar arm's f(q), closed form.
    clip = clips["/predik/runs/0/robot/end_effector"]
    (track,) = [t for t in clip["tracks"] if t["name"] == ".position"]
    frames = [int(key["time"]) for key in track["keys"]]
    assert frames == [*range(0, 301, 20)]
    q = log.positions[frames]
    phi = np.cumsum(q, axis=1)
    expected = np.stack((np.cos(phi).sum(axis=1), np.sin(phi).sum(axis=1)), axis=1)  # l = 1
    positions = np.array([key["value"] for key in track["keys"]])
    np.testing.assert_allclose(positions[:, :2], expected, atol=1e-12)
    np.testing.assert_allclose(positions[:, 2], 0.0, atol=0.0)


def test_ghost_path_is_the_logged_prediction(planar_run, planar_page):
    _, log = planar_run
    run = _block(planar_page, "predik-data")["runs"][0]
    p = log.prediction.shape[1]
    assert run["prediction_points"] == p + 1
    ghost = _array(run["prediction"], "<f4", (len(run["frames"]), p + 1, 3))
    frame = 5  # sample 100: cycle 100's prediction of q at 100 T + τ_i
    q_hat = log.prediction[run["frames"][frame]]
    phi = np.cumsum(q_hat, axis=1)
    expected = np.stack((np.cos(phi).sum(axis=1), np.sin(phi).sum(axis=1)), axis=1)
    np.testing.assert_allclose(ghost[frame, 1:, :2], expected, atol=1e-6)  # float32


def test_logged_prediction_is_what_the_plant_then_does(planar_run):
    """τ_1 = T: the plan's first prediction is the next sample of the exact plant (k = 2)."""
    _, log = planar_run
    assert log.prediction_times[0] == pytest.approx(1e-3)
    assert log.prediction.shape == (300, 40, 4)
    np.testing.assert_allclose(log.prediction[:, 0], log.positions[1:], atol=1e-12)


def test_run_and_compare_write_their_pages(tmp_path):
    runner = CliRunner()
    page = tmp_path / "run.html"
    result = runner.invoke(
        main, ["run", "paper-planar4", "--duration", "0.02", "--html", str(page)]
    )
    assert result.exit_code == 0, result.output
    assert "page written to" in result.output
    run = _block(page.read_text(), "predik-data")["runs"][0]
    assert (run["label"], run["samples"]) == ("predictive k=2", 21)
    assert run["prediction"] is not None
    # A path that cannot be a page is refused before the run, naming the option.
    result = runner.invoke(main, ["run", "paper-planar4", "--html", str(tmp_path)])
    assert result.exit_code == 2
    assert "--html" in result.output
    assert "is a directory" in result.output
    out = tmp_path / "compare"
    result = runner.invoke(
        main, ["compare", "paper-planar4", "--out", str(out), "--duration", "0.02"]
    )
    assert result.exit_code == 0, result.output
    data = _block((out / "compare.html").read_text(), "predik-data")
    labels = [run["label"] for run in data["runs"]]
    assert labels == [
        "predictive k=1",
        "local-qp k=1",
        "predictive k=2",
        "local-qp k=2",
        "pinv k=1",
    ]
    q0 = paper_planar4().q0
    for run in data["runs"]:
        q = _array(run["q"], "<f8", (21, 4))
        np.testing.assert_array_equal(q[0], q0)
        assert (run["prediction"] is not None) == run["label"].startswith("predictive")


def test_page_references_no_network_and_no_other_file(planar_page):
    # No element loads anything: no src/href attribute, no CSS import or url().
    assert (
        re.search(r"<(script|img|link|iframe|source|video|audio)\b[^>]*\b(src|href)=", planar_page)
        is None
    )
    assert "@import" not in planar_page
    assert re.search(r"url\(\s*['\"]?(https?:)?//", planar_page) is None
    # The page's own markup (everything but MeshCat's inlined bundle) names no address.
    # XML namespaces (the SVG's xmlns) are names, not addresses: nothing is fetched.
    markup = re.sub(r"<script>.*?</script>", "", planar_page, flags=re.S)
    markup = re.sub(r'xmlns(:\w+)?="[^"]*"', "", markup)
    assert re.search(r"https?://", markup) is None


def test_quaternions_match_scipy():
    from scipy.spatial.transform import Rotation

    rotations = Rotation.random(200, random_state=3)
    q = _quaternions_xyzw(rotations.as_matrix())
    reference = rotations.as_quat()  # [x, y, z, w]
    sign = np.sign(np.sum(q * reference, axis=1, keepdims=True))
    np.testing.assert_allclose(q * sign, reference, atol=1e-12)


def test_envelope_keeps_every_extreme():
    rng = np.random.default_rng(4)
    t = np.arange(10_001) * 1e-3
    y = rng.normal(size=t.size)
    y[7777] = 50.0
    tt, yy = envelope(t, y, buckets=500)
    assert tt.size <= 1000
    assert yy.max() == 50.0
    assert yy.min() == y.min()
    assert np.all(np.diff(tt) >= 0.0)


def test_bad_inputs_have_clear_errors(planar_run):
    spec, log = planar_run
    from predik.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError, match="at least one run"):
        build_page(spec, [])
    with pytest.raises(InvalidInputError, match="frame_rate must be a positive number"):
        build_page(spec, [RunView("r", log)], frame_rate=0.0)
    wrong = RunLog.allocate(3, 3, 2, 1e-3)
    wrong.cycles_done = 3
    with pytest.raises(InvalidInputError, match="has 3 joints, the scenario 'paper-planar4' 4"):
        build_page(spec, [RunView("r", wrong.trimmed())])
    with pytest.raises(InvalidInputError, match="a box has 3 size values, got 1"):
        build_page(spec, [RunView("r", log)], obstacles=[Obstacle("o", "box", (1.0,), np.eye(4))])


def test_runs_of_different_lengths_share_a_page(planar_run):
    """An interrupted comparison: a run cut short keeps its own keyframes."""
    spec, log = planar_run
    short = dataclasses.replace(log, cycles_done=100).trimmed()
    page = build_page(spec, [RunView("whole", log), RunView("cut", short)])
    data = _block(page, "predik-data")
    assert [run["samples"] for run in data["runs"]] == [301, 101]
    assert data["runs"][1]["frames"] == [*range(0, 101, 20)]
    q = _array(data["runs"][1]["q"], "<f8", (101, 4))
    np.testing.assert_array_equal(q, log.positions[:101])


def test_obstacles_are_drawn(planar_run):
    spec, log = planar_run
    pose = np.eye(4)
    pose[:3, 3] = [0.5, 1.0, 0.0]
    page = build_page(
        spec, [RunView("r", log)], obstacles=[Obstacle("wall", "box", (0.1, 1.0, 0.2), pose)]
    )
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in _block(page, "predik-scene")]
    paths = [c["path"] for c in commands if c["type"] in ("set_object", "set_transform")]
    assert "/predik/obstacles/wall" in paths


def test_view_command_round_trip_and_errors(tmp_path):
    runner = CliRunner()
    log_file, page = tmp_path / "run.npz", tmp_path / "run.html"
    result = runner.invoke(
        main, ["run", "paper-planar4", "--duration", "0.05", "--log", str(log_file)]
    )
    assert result.exit_code == 0, result.output
    saved = RunLog.load(log_file)
    assert (saved.scenario, saved.controller) == ("paper-planar4", "predictive")
    assert saved.prediction is not None
    assert saved.prediction.shape == (50, 40, 4)
    result = runner.invoke(main, ["view", str(log_file), "--html", str(page)])
    assert result.exit_code == 0, result.output
    q = _array(_block(page.read_text(), "predik-data")["runs"][0]["q"], "<f8", (51, 4))
    np.testing.assert_array_equal(q, saved.positions)
    # A log that does not name its scenario (an older predik's).
    saved.scenario = ""
    anonymous = tmp_path / "anonymous.npz"
    saved.save(anonymous)
    result = runner.invoke(main, ["view", str(anonymous), "--html", str(page)])
    assert result.exit_code == 1
    assert "does not name its scenario" in result.output
    assert "--scenario NAME_OR_TOML" in result.output
    result = runner.invoke(
        main, ["view", str(anonymous), "--html", str(page), "--scenario", "paper-planar4"]
    )
    assert result.exit_code == 0, result.output
    not_a_log = tmp_path / "x.npz"
    not_a_log.write_text("hello")
    result = runner.invoke(main, ["view", str(not_a_log), "--html", str(page)])
    assert result.exit_code == 1
    assert "not a log of predik run --log" in result.output


def _screenshot(page: Path, fragment: str, out: Path) -> np.ndarray:
    import matplotlib.image

    # --host-resolver-rules: any network name fails, so the page renders from the file alone.
    command = [
        str(CHROMIUM),
        "--headless=new",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--host-resolver-rules=MAP * ~NOTFOUND",
        f"--screenshot={out}",
        "--window-size=800,700",
        "--virtual-time-budget=4000",
        f"{page.as_uri()}#{fragment}",
    ]
    subprocess.run(command, check=True, capture_output=True, timeout=120)
    return matplotlib.image.imread(out)[..., :3]


def _robot_pixels(page: Path, tmp_path: Path, t: float) -> tuple[np.ndarray, np.ndarray]:
    shown = _screenshot(page, f"t={t}", tmp_path / "robot.png")
    empty = _screenshot(page, f"t={t}&hide=robot", tmp_path / "empty.png")
    # The 3-D pane: below the header, left of MeshCat's control panel.
    pane = (slice(40, 420), slice(0, 500))
    return shown[pane], empty[pane]


@needs_chromium
@pytest.mark.slow
def test_chromium_draws_the_planar_arm(planar_page, tmp_path):
    page = tmp_path / "planar.html"
    page.write_text(planar_page, encoding="utf-8")
    shown, empty = _robot_pixels(page, tmp_path, 0.2)

    # The links are orange (0xE07B00, shaded): red well above blue; the background is blue.
    def orange(image: np.ndarray) -> int:
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        return int(((r > b + 0.3) & (r > 0.45) & (g > 0.2)).sum())

    assert orange(shown) > 400, orange(shown)
    assert orange(empty) < orange(shown) / 10  # the red x axis of MeshCat's triad
    assert np.abs(shown - empty).max(axis=-1).__gt__(0.1).sum() > 400


@needs_chromium
@pytest.mark.slow
@pytest.mark.robots
def test_chromium_draws_the_panda_meshes(tmp_path):
    pytest.importorskip("pinocchio")
    from predik.scenarios.builtin import panda_circle

    spec = panda_circle()
    controller = spec.make_controller("predictive")
    log = simulate(controller, spec.initial_state(2), 0.1, scenario=spec.name).log
    page = tmp_path / "panda.html"
    page.write_text(build_page(spec, [RunView("predictive k=2", log)]), encoding="utf-8")
    shown, empty = _robot_pixels(page, tmp_path, 0.05)
    # The Panda's white and grey links against the blue background: many changed pixels.
    changed = np.abs(shown - empty).max(axis=-1) > 0.1
    assert changed.sum() > 5000, changed.sum()
    bright = (shown.min(axis=-1) > 0.75) & ~(empty.min(axis=-1) > 0.75)
    assert bright.sum() > 1000, bright.sum()


def test_the_scenario_s_obstacles_are_drawn_and_a_moving_one_follows_its_trajectory():
    """planar4-crossing: the disc is drawn, and its animation's keyframes put its centre where
    its waypoints say at those times (on the path until 1.2 s, then moving out)."""
    pytest.importorskip("coal")
    spec = get_builtin("planar4-crossing")
    log = simulate(spec.make_controller("predictive", 2), spec.initial_state(2), 1.6).log
    page = build_page(spec, [RunView("r", log)])
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in _block(page, "predik-scene")]
    assert any(
        c["type"] == "set_object" and c["path"] == "/predik/obstacles/disc" for c in commands
    )
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    clips = {entry["path"]: entry["clip"] for entry in animation["animations"]}
    (track,) = [t for t in clips["/predik/obstacles/disc"]["tracks"] if t["name"] == ".position"]
    frames = np.array([int(key["time"]) for key in track["keys"]])
    positions = np.array([key["value"] for key in track["keys"]])
    disc = spec.collision.scene.obstacles[0]
    expected = np.array([disc.motion.at(t) for t in frames * spec.sample_time])
    np.testing.assert_allclose(positions, expected, atol=1e-12)
    assert np.ptp(positions[:, 0]) > 0.3  # it moved (0.43 m outward by 1.5 s)


def test_every_obstacle_type_of_a_file_is_drawn():
    """The example file's disc, wall (a thin square) and ball; a capsule as a cylinder and two
    spheres."""
    pytest.importorskip("coal")
    from predik.collision import Capsule
    from predik.viewer import scenario_obstacles

    spec = load_scenario(Path(__file__).parents[1] / "examples/scenarios/planar4_obstacles.toml")
    drawn = {shape.name: shape for shape in scenario_obstacles(spec)}
    assert set(drawn) == {"disc", "wall", "ball"}
    assert drawn["wall"].kind == "box"
    np.testing.assert_allclose(drawn["wall"].pose[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)  # normal
    scene = dataclasses.replace(
        spec.collision.scene, obstacles=[Capsule([0.0, 1.0], [1.0, 1.0], 0.05, name="bar")]
    )
    capsule = dataclasses.replace(spec, collision=dataclasses.replace(spec.collision, scene=scene))
    parts = {shape.name: shape for shape in scenario_obstacles(capsule)}
    assert set(parts) == {"bar/axis", "bar/start", "bar/end"}
    np.testing.assert_allclose(parts["bar/start"].pose[:3, 3], [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(parts["bar/end"].pose[:3, 3], [1.0, 1.0, 0.0], atol=1e-12)
    # MeshCat's cylinder runs along its frame's y axis: that axis is the capsule's, along x
    np.testing.assert_allclose(np.abs(parts["bar/axis"].pose[:3, 1]), [1.0, 0.0, 0.0], atol=1e-12)
    log = simulate(capsule.make_controller("predictive", 2), capsule.initial_state(2), 0.02).log
    page = build_page(capsule, [RunView("r", log)])
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in _block(page, "predik-scene")]
    drawn_paths = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {"/predik/obstacles/bar/axis", "/predik/obstacles/bar/start"} <= drawn_paths
