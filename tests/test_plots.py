"""Figures: what is drawn is the logged data, the bounds are visible, nothing is shown, and
legends and tick labels cover nothing (their boxes, measured after drawing)."""

from __future__ import annotations

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import numpy as np
import pytest

from predik.bench.scaling import ScalingRow
from predik.bench.scaling import plot as scaling_plot
from predik.exceptions import InvalidInputError
from predik.plots import arm_figure, profile_comparison_figure, task_error_comparison_figure
from predik.plots.arm import path_plane
from predik.scenarios import get_builtin
from predik.simulation import RunLog

T = 1e-3


@pytest.fixture(scope="module")
def scenario():
    return get_builtin("paper-planar4")


def fake_log(scenario, order: int, seed: int, cycles: int = 200) -> RunLog:
    rng = np.random.default_rng(seed)
    log = RunLog.allocate(cycles, 4, order, T)
    t = log.time[:, None]
    log.state[:, :, 0] = scenario.q0 + 0.1 * np.sin(3 * t + rng.uniform(0, 1, 4))
    if order == 2:
        log.state[:, :, 1] = 0.3 * np.cos(3 * t + rng.uniform(0, 1, 4))
    log.command[:] = rng.uniform(-2, 2, (cycles, 4))
    log.cycles_done = cycles
    return log


def test_profile_figure_draws_the_logged_velocities_and_the_bounds(scenario):
    local, predictive = fake_log(scenario, 2, 0), fake_log(scenario, 2, 1)
    fig, axes = profile_comparison_figure(
        [("local-qp k=2", "local-qp", local), ("predictive k=2", "predictive", predictive)],
        scenario.bounds,
        1,
        "title",
    )
    assert axes.shape == (4,)
    for i, ax in enumerate(axes):
        dashed, solid = ax.get_lines()[:2]
        np.testing.assert_array_equal(dashed.get_ydata(), local.state[:, i, 1])
        np.testing.assert_array_equal(solid.get_xdata(), predictive.time)
        assert dashed.get_linestyle() == "--"
        assert mcolors.to_hex(dashed.get_color()) == "#ff00ff"  # magenta
        assert mcolors.to_hex(solid.get_color()) == mcolors.to_hex("tab:blue")
        assert solid.get_linestyle() == "-"
        horizontal = sorted(
            line.get_ydata()[0] for line in ax.get_lines()[2:] if line.get_linestyle() == "-."
        )
        assert horizontal == [-4.0, 4.0]
        bottom, top = ax.get_ylim()
        assert bottom < -4.0
        assert top > 4.0
        assert "[rad/s]" in ax.get_ylabel()
    assert axes[-1].get_xlabel() == "time [s]"
    labels = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert labels == ["local-qp k=2", "predictive k=2", "velocity bound"]
    plt.close(fig)


def test_acceleration_figure_uses_the_commands(scenario):
    log = fake_log(scenario, 2, 2)
    fig, axes = profile_comparison_figure([("x", "predictive", log)], scenario.bounds, 2)
    np.testing.assert_array_equal(axes[2].get_lines()[0].get_ydata(), log.command[:, 2])
    assert axes[2].get_ylim()[1] > 100.0
    plt.close(fig)


def test_task_error_figure_is_log_scale_with_every_run(scenario):
    runs = [("a", "predictive", fake_log(scenario, 1, 3)), ("b", "pinv", fake_log(scenario, 1, 4))]
    fig, ax = task_error_comparison_figure(runs, scenario.task)
    assert ax.get_yscale() == "log"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["a", "b"]
    log = runs[0][2]
    # Independent error: the circle x_d(t) minus the explicit forward kinematics.
    phi = np.cumsum(log.positions, axis=1)
    tip = np.stack((np.cos(phi).sum(1), np.sin(phi).sum(1)), axis=1)
    x_d = scenario.task.reference.evaluate(log.time)[0]
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), np.linalg.norm(x_d - tip, axis=1))
    assert "[m]" in ax.get_ylabel()
    plt.close(fig)


def test_arm_figure_draws_the_arm_at_its_joints(scenario):
    log = fake_log(scenario, 1, 5)
    fig, ax = arm_figure(scenario.robot, log, scenario.task, instants=4)
    arms = [line for line in ax.get_lines() if str(line.get_label()).startswith("arm at")]
    assert len(arms) == 4
    q = log.positions[0]
    phi = np.cumsum(q)
    joints = np.vstack(([0.0, 0.0], np.cumsum(np.stack((np.cos(phi), np.sin(phi)), 1), 0)))
    np.testing.assert_allclose(np.column_stack(arms[0].get_data()), joints, atol=1e-12)
    assert "(initial)" in arms[0].get_label()
    assert ax.get_xlabel() == "x [m]"
    assert ax.get_ylabel() == "y [m]"
    plt.close(fig)


def test_arm_figure_draws_planar_obstacles_where_they_are(scenario):
    """A disc as a circle of its centre and radius, a capsule as a stadium, a wall as its
    boundary line x = -2.2 (in view)."""
    from matplotlib.patches import Circle, Polygon

    from predik.collision import Capsule, HalfSpace, Sphere

    obstacles = [
        Sphere(np.array([-1.6, 0.2]), 0.1, name="disc"),
        Capsule(np.array([0.5, 0.5]), np.array([1.5, 0.5]), 0.05, name="bar"),
        HalfSpace(np.array([1.0, 0.0]), np.array([-2.2, 0.0]), name="wall"),
    ]
    log = fake_log(scenario, 1, 5)
    fig, ax = arm_figure(scenario.robot, log, scenario.task, obstacles=obstacles)
    (disc,) = [p for p in ax.patches if p.get_label() == "disc"]
    assert isinstance(disc, Circle)
    np.testing.assert_allclose(disc.center, [-1.6, 0.2])
    assert disc.radius == pytest.approx(0.1)
    (bar,) = [p for p in ax.patches if p.get_label() == "bar"]
    assert isinstance(bar, Polygon)
    np.testing.assert_allclose(np.sort(bar.get_xy()[:4, 1]), [0.45, 0.45, 0.55, 0.55])
    (wall,) = [line for line in ax.get_lines() if line.get_label() == "wall"]
    np.testing.assert_allclose(wall.get_xdata(), -2.2)
    assert ax.get_xlim()[0] <= -2.2
    plt.close(fig)


def test_errors_name_the_parameter(scenario):
    with pytest.raises(InvalidInputError, match="runs must contain at least one run"):
        profile_comparison_figure([], scenario.bounds, 1)
    with pytest.raises(InvalidInputError, match=r"derivative must be in 0..3, got 5"):
        profile_comparison_figure([("a", "pinv", fake_log(scenario, 1, 0))], scenario.bounds, 5)
    with pytest.raises(InvalidInputError, match="instants must be a positive integer, got 0"):
        arm_figure(scenario.robot, fake_log(scenario, 1, 0), scenario.task, instants=0)


_BACKEND_SCRIPT = """
import sys
import matplotlib

chosen = sys.argv[1]
if chosen != "unset":
    matplotlib.use(chosen)
before = matplotlib.rcParams._get_backend_or_none()
import predik
import predik.comparison
import predik.plots
import predik.plots.timeseries
import predik.simulation
from predik.plots import task_error_comparison_figure
from predik.plots.files import save_figures
from predik.simulation import RunLog

scenario = predik.get_builtin("paper-planar4")
log = RunLog.allocate(10, 4, 1, 1e-3)
log.state[:, :, 0] = scenario.q0
log.command[:] = 0.0
log.cycles_done = 10
fig, _ = task_error_comparison_figure([("a", "pinv", log)], scenario.task)
save_figures([("e.png", fig)], sys.argv[2])
after = matplotlib.rcParams._get_backend_or_none()
print(before, after, "pyplot" in sys.modules)
"""


@pytest.mark.parametrize("chosen", ["unset", "svg"])
def test_importing_and_drawing_leave_the_backend_alone(tmp_path, chosen):
    """No `matplotlib.use()` in the library: the backend the user chose (or none) stays."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    done = subprocess.run(
        [sys.executable, "-c", _BACKEND_SCRIPT, chosen, str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    before, after, pyplot = done.stdout.split()
    expected = "None" if chosen == "unset" else chosen
    assert (before, after) == (expected, expected)
    assert pyplot == "False"  # the library's figures never go through pyplot
    assert (tmp_path / "e.png").stat().st_size > 1000


def test_library_figures_are_not_registered_with_pyplot(scenario):
    before = plt.get_fignums()
    fig, _ = arm_figure(scenario.robot, fake_log(scenario, 1, 6), scenario.task)
    assert plt.get_fignums() == before
    assert fig.canvas.get_renderer() is not None  # an Agg canvas: draws without a backend


# --- 3-D robots: joint positions and the two views of fig1 ----------------------------------


def urdf_log(scenario, cycles: int = 300) -> RunLog:
    """A log that moves every joint of a URDF scenario's robot by up to 0.3 rad from q0."""
    n = scenario.robot.n_joints
    log = RunLog.allocate(cycles, n, 1, T)
    phases = np.linspace(0.0, 1.0, n)
    log.state[:, :, 0] = scenario.q0 + 0.3 * np.sin(4.0 * log.time[:, None] + phases)
    log.command[:] = 0.0
    log.cycles_done = cycles
    return log


def arm_lines(ax) -> list:
    return [line for line in ax.get_lines() if str(line.get_label()).startswith("arm at")]


@pytest.mark.robots
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_joint_positions_are_pinocchios_joint_placements(name):
    pin = pytest.importorskip("pinocchio")
    from predik.robots.pinocchio import PinocchioRobot

    robot = PinocchioRobot.from_model(name)
    rng = np.random.default_rng(7)
    lo = np.maximum(robot.bounds.position_min, -np.pi)
    hi = np.minimum(robot.bounds.position_max, np.pi)
    q = rng.uniform(lo, hi, (2, 3, robot.n_joints))
    points = robot.joint_positions(q)
    assert points.shape == (2, 3, robot.n_joints + 2, 3)
    model = robot.model
    data = model.createData()  # a data of its own: nothing shared with the robot's
    for index in np.ndindex(2, 3):
        pin.forwardKinematics(model, data, q[index])
        expected = [np.zeros(3)] + [data.oMi[j].translation for j in range(1, model.njoints)]
        np.testing.assert_allclose(points[index][:-1], expected, atol=1e-12)
    np.testing.assert_allclose(points[..., -1, :], robot.position(q), atol=1e-12)
    np.testing.assert_allclose(robot.joint_positions(q[0, 0]), points[0, 0], atol=0.0)
    # Rigid links: consecutive points stay as far apart as the URDF's fixed placements say.
    links = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
    n = robot.n_joints
    placements = [np.linalg.norm(model.jointPlacements[j].translation) for j in range(1, n + 1)]
    np.testing.assert_allclose(links[..., :n], np.broadcast_to(placements, (2, 3, n)), atol=1e-12)
    tcp = np.linalg.norm(model.frames[robot.frame_id].placement.translation)
    np.testing.assert_allclose(links[..., -1], tcp, atol=1e-12)


@pytest.mark.robots
@pytest.mark.parametrize(
    ("name", "labels", "side_label", "span"),
    [
        ("ur5-line", ("y [m]", "z [m]"), "x [m]", (0.3, 0.2)),  # the line's (0, 0.3, -0.2) m
        ("panda-circle", ("y [m]", "z [m]"), "x [m]", (0.3, 0.3)),  # a circle of radius 0.15 m
    ],
)
def test_arm_figure_of_a_urdf_robot_draws_the_arm_in_the_path_plane(name, labels, side_label, span):
    pytest.importorskip("pinocchio")
    scenario = get_builtin(name)
    log = urdf_log(scenario)
    fig, ax = arm_figure(scenario.robot, log, scenario.task, instants=5)
    front, side = fig.axes[:2]
    assert ax is front
    assert (ax.get_xlabel(), ax.get_ylabel()) == labels
    assert side.get_xlabel() == side_label
    path = next(line for line in ax.get_lines() if line.get_label() == "desired path")
    np.testing.assert_allclose(np.ptp(path.get_xydata(), axis=0), span, atol=1e-3)
    # The last instant is the run's end, unless the path is closed (the circle).
    closed = name == "panda-circle"
    indices = np.linspace(0, log.positions.shape[0] - 1, 5, endpoint=not closed).astype(int)
    points = scenario.robot.joint_positions(log.positions[indices])
    for view, axes in ((front, [1, 2]), (side, [0, 2])):  # y-z and x-z projections
        arms = arm_lines(view)
        assert len(arms) == 5
        for arm, expected in zip(arms, points[:, :, axes], strict=True):
            np.testing.assert_allclose(arm.get_xydata(), expected, atol=1e-12)
        data = np.vstack([arm.get_xydata() for arm in arms])
        assert (np.ptp(data, axis=0) > 0.05).all()  # a drawing, not a line on an axis
        limits = np.array([view.get_xlim(), view.get_ylim()])  # nothing drawn is clipped
        assert (limits[:, 0] < data.min(axis=0)).all()
        assert (data.max(axis=0) < limits[:, 1]).all()
        assert view.get_aspect() == 1.0
        assert view.xaxis.get_major_formatter().get_useOffset() is False
    fig.canvas.draw()
    offsets = [a.get_offset_text().get_text() for v in (front, side) for a in (v.xaxis, v.yaxis)]
    assert offsets == ["", "", "", ""]
    plt.close(fig)


def test_path_plane_of_circles_and_lines():
    angles = np.linspace(0.0, 2 * np.pi, 50)
    tilted = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, 0.8]])  # a plane tilted about x
    circle = np.column_stack((np.cos(angles), np.sin(angles))) @ tilted + [1.0, 2.0, 3.0]
    basis = path_plane(circle)
    np.testing.assert_allclose(basis @ basis.T, np.eye(3), atol=1e-12)
    normal = np.cross(*tilted)
    np.testing.assert_allclose(abs(basis[2] @ normal), 1.0, atol=1e-12)
    assert basis[1, 2] > 0.0  # the in-plane "up" is the projected vertical
    flat = np.column_stack((np.cos(angles), np.sin(angles), np.zeros(50)))
    np.testing.assert_allclose(path_plane(flat), np.eye(3), atol=1e-12)  # a top view, x right
    line = np.linspace([0.5, 0.1, 0.4], [0.5, 0.4, 0.2], 20)
    basis = path_plane(line)
    np.testing.assert_allclose(basis[2] @ [0.0, 0.3, -0.2], 0.0, atol=1e-12)  # contains it
    np.testing.assert_allclose(basis[2] @ [0.0, 0.0, 1.0], 0.0, atol=1e-12)  # and the vertical
    vertical = np.linspace([0.5, 0.2, 0.1], [0.5, 0.2, 0.6], 20)
    base = np.array([0.0, 0.0, 0.0])
    basis = path_plane(vertical, base)
    np.testing.assert_allclose(basis[2] @ ([0.5, 0.2, 0.0] - base), 0.0, atol=1e-12)


# --- legends and tick labels cover nothing ---------------------------------------------------


def _boxes(texts) -> list:
    return [t.get_window_extent() for t in texts if t.get_visible() and t.get_text()]


def test_task_error_legend_is_outside_the_axes_and_inside_the_figure(scenario):
    runs = [
        (f"run {i}", kind, fake_log(scenario, order, i))
        for i, (kind, order) in enumerate(
            [("predictive", 1), ("local-qp", 1), ("predictive", 2), ("local-qp", 2), ("pinv", 1)]
        )
    ]
    fig, ax = task_error_comparison_figure(runs, scenario.task, title="t")
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert not legend.overlaps(ax.get_window_extent())
    figure = fig.bbox
    assert figure.x0 <= legend.x0
    assert legend.x1 <= figure.x1  # not cut off
    assert figure.y0 <= legend.y0
    assert legend.y1 <= figure.y1
    plt.close(fig)


def scaling_rows() -> list[ScalingRow]:
    """Every case of the full sweep, with times growing with the size (µs, made up)."""
    rows = []
    for order in (1, 2, 3):
        cases = [(n, 10, 40) for n in (4, 7, 12, 20)]
        cases += [(4, 10, p) for p in (10, 20, 40, 80, 160)]
        cases += [(4, c, max(40, c)) for c in (5, 10, 20, 40)]
        for n, c, p in cases:
            cycle = 1e-6 * order * (20.0 + n * c + p)
            rows.append(
                {
                    "joints": n,
                    "order": order,
                    "control": c,
                    "prediction": p,
                    "cycle_median_s": cycle,
                    "solve_median_s": 0.6 * cycle,
                }
            )
    return rows


def test_bench_scaling_tick_labels_and_legend_do_not_overlap(tmp_path):
    path = tmp_path / "bench_scaling.png"
    fig = scaling_plot(scaling_rows(), path)
    assert path.stat().st_size > 1000
    fig.canvas.draw()
    axes = fig.axes
    shown = [ax.get_xticklabels(which="both") for ax in axes]
    shown.append(axes[0].get_yticklabels(which="both"))  # the other panels share it, unlabelled
    for texts in shown:
        boxes = _boxes(texts)
        assert boxes
        for i, a in enumerate(boxes):
            assert not any(a.overlaps(b) for b in boxes[i + 1 :]), [t.get_text() for t in texts]
    assert [t.get_text() for t in axes[0].get_xticklabels()] == ["4", "7", "12", "20"]
    legend = fig.legends[0].get_window_extent()
    assert not any(legend.overlaps(ax.get_window_extent()) for ax in axes)
    labels = [box for ax in axes for box in _boxes([ax.xaxis.label, ax.yaxis.label])]
    assert all(fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 for box in labels)
