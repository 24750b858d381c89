"""Figures: what is drawn is the logged data, the bounds are visible, nothing is shown."""

from __future__ import annotations

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import numpy as np
import pytest

from predik.exceptions import InvalidInputError
from predik.plots import arm_figure, profile_comparison_figure, task_error_comparison_figure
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
