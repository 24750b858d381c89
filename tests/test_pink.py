"""The pink baseline through the Controller interface, and predictive vs pink on panda-circle."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from predik.controllers import pink_ik
from predik.exceptions import InvalidInputError
from predik.scenarios import get_builtin
from predik.simulation import simulate

pytestmark = pytest.mark.robots


def test_pink_missing_gives_a_clear_message(monkeypatch):
    scenario = get_builtin("ur5-line")
    monkeypatch.setattr(pink_ik, "PINK_AVAILABLE", False)
    with pytest.raises(InvalidInputError, match=r"needs the pin-pink package.*predik\[robots\]"):
        scenario.make_controller("pink")


def test_pink_needs_a_urdf_robot_and_a_full_task():
    pytest.importorskip("pink")
    with pytest.raises(InvalidInputError, match="the pink baseline needs a URDF robot"):
        get_builtin("paper-planar4").make_controller("pink")
    scenario = get_builtin("ur5-line")
    from predik.tasks.task import PositionTask

    partial = PositionTask(scenario.robot, scenario.task.reference, axes="xy")
    with pytest.raises(InvalidInputError, match="tracks a 6-row PoseTask or a 3-row PositionTask"):
        pink_ik.PinkController(scenario.robot, partial, scenario.bounds, 1e-3)


def test_pink_tracks_ur5_line_at_velocity_level():
    pytest.importorskip("pink")
    scenario = get_builtin("ur5-line")
    controller = scenario.make_controller("pink")
    assert controller.order == 1  # pink always commands velocities
    with pytest.raises(InvalidInputError, match="pink is a velocity-level method"):
        scenario.make_controller("pink", order=2)
    result = simulate(controller, scenario.initial_state(1), 0.5)
    log, bounds = result.log, scenario.bounds
    q, qd = log.state[:, :, 0], log.command
    assert np.all(q >= bounds.position_min)
    assert np.all(q <= bounds.position_max)
    assert np.all(np.abs(qd) <= bounds.velocity_max + 1e-9)
    # pink's own tolerance: a linearised step each cycle, errors of a few micrometres.
    assert result.metrics["task_error_max"] < 1e-5
    assert result.metrics["qp"]["variables"] == 6
    assert result.metrics["levels"]["fault"] == 0


@pytest.mark.slow
def test_predictive_vs_pink_on_panda_circle(capsys):
    pytest.importorskip("pink")
    scenario = get_builtin("panda-circle")
    rows = {}
    for kind in ("predictive", "pink"):
        controller = scenario.make_controller(kind)
        result = simulate(controller, scenario.initial_state(controller.order))
        rows[kind] = result.metrics
    predictive, pink = rows["predictive"], rows["pink"]
    for metrics in rows.values():
        assert metrics["cycles"] == 4000
        assert metrics["violation"]["position"] == 0.0
        assert metrics["violation"]["velocity"] == 0.0
    # The predictive controller enforces the datasheet's acceleration bounds; pink has none.
    assert predictive["violation"]["acceleration"] == 0.0
    assert predictive["task_error_max"] < 1e-4
    assert predictive["orientation_error_max"] < 1e-3
    assert pink["task_error_max"] < 1e-4
    assert pink["orientation_error_max"] < 1e-3
    with capsys.disabled():
        print("\ncontroller  err[m]    err[rad]  peak acc  peak jerk  cycle median [ms]")
        for kind, m in rows.items():
            print(
                f"{kind:10s}  {m['task_error_max']:.2e}  {m['orientation_error_max']:.2e}  "
                f"{m['peak']['acceleration']:8.3f}  {m['peak']['jerk']:9.1f}  "
                f"{1e3 * m['cycle_time_s']['median']:.3f}"
            )
