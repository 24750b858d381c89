"""Outputs that never mislead: range usage, task progress, claims where they apply, the k = 1
rate limit of URDF robots."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from predik import get_builtin, simulate
from predik.cli.main import main
from predik.comparison import metrics_markdown
from predik.controllers.base import Level
from predik.limits.bounds import JointBounds
from predik.qp.problem import QuadraticProgram
from predik.qp.solvers import DaqpSolver, QPSolution, SolverWorkspace, register_solver
from predik.simulation.metrics import range_usage, render_metrics

EXAMPLE = Path(__file__).parent.parent / "examples" / "scenarios" / "planar4_fast_circle.toml"


def example_file(tmp_path: Path, top: str = "", controller: str = "") -> Path:
    """The example scenario with ``top`` first and ``controller`` lines in [controller]."""
    text = EXAMPLE.read_text(encoding="utf-8").replace(
        "[controller]\n", f"[controller]\n{controller}\n"
    )
    path = tmp_path / f"example{len(list(tmp_path.iterdir()))}.toml"
    path.write_text(f"{top}\n{text}", encoding="utf-8")
    return path


def test_range_usage_is_the_distance_from_q_bar_over_the_half_range() -> None:
    bounds = JointBounds.symmetric(
        [0.0, -1.0, -np.inf], [2.0, 1.0, np.inf], velocity=1.0, acceleration=1.0
    )
    q = np.array([[1.0, 0.0, 5.0], [2.0, -0.5, -7.0]])  # the unbounded joint is left out
    usage = range_usage(q, bounds, bounds.mid_range)
    by_hand = np.array([[0.0, 0.0], [1.0, 0.5]])  # (|q - 1| / 1, |q - 0| / 1)
    assert usage["max"] == pytest.approx(1.0)
    assert usage["rms"] == pytest.approx(np.sqrt(np.mean(by_hand**2)))
    # Against another q̄: the distance from it.
    usage = range_usage(q, bounds, np.array([2.0, 1.0, 0.0]))
    assert usage["max"] == pytest.approx(1.5)
    unbounded = JointBounds.symmetric([-np.inf], [np.inf], velocity=1.0, acceleration=1.0)
    assert np.isnan(range_usage(q[:, :1], unbounded, np.zeros(1))["rms"])


def test_range_usage_of_a_run_is_measured_from_the_scenario_q_bar() -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive", 2)
    result = simulate(controller, scenario.initial_state(2), 0.2, range_reference=scenario.q0)
    lo, hi = scenario.bounds.of(0)
    usage = np.abs(result.log.positions - scenario.q0) / (0.5 * (hi - lo))
    assert result.metrics["range_usage"]["max"] == pytest.approx(usage.max(), rel=1e-12)
    assert result.metrics["range_usage"]["rms"] == pytest.approx(
        np.sqrt(np.mean(usage**2)), rel=1e-12
    )


def test_task_progress_is_the_path_fraction_at_the_end() -> None:
    scenario = get_builtin("paper-planar4")
    controller = scenario.make_controller("predictive", 1)
    short = simulate(controller, scenario.initial_state(1), 0.4).metrics
    # The trapezoidal law of the paper's circle (3 s, 0.5 s ramps), by hand at t = 0.4 s:
    # s = a t² / 2 with a = v / 0.5 and v = 1 / (3 - 0.5).
    assert short["task_progress"] == pytest.approx(0.5 * (1 / 2.5 / 0.5) * 0.4**2, rel=1e-9)


class _AlwaysFails(DaqpSolver):
    """A solver that never returns a solution: every cycle is a fault."""

    name = "test-always-fails"

    def workspace(self) -> SolverWorkspace:
        return _Failing()


class _Failing(SolverWorkspace):
    def solve(self, problem: QuadraticProgram, changed_rows: int | None = None) -> QPSolution:
        return QPSolution(None, "failed", 0, 0.0, float("nan"), {})

    def reset(self) -> None:
        pass


register_solver(_AlwaysFails.name, _AlwaysFails)


def test_a_run_that_never_moves_says_that_the_task_did_not_progress() -> None:
    """Every cycle a fault: the arm stays at rest, the task clock stops, the error stays tiny:
    the table must not read as a success."""
    scenario = get_builtin("paper-planar4")
    config = replace(scenario.predictive, solver=_AlwaysFails.name)
    stuck = replace(
        scenario, predictive=config, tuning=replace(scenario.tuning, solver=config.solver)
    )
    result = simulate(stuck.make_controller("predictive", 2), stuck.initial_state(2), 0.5)
    m = result.metrics
    assert (result.log.level == Level.FAULT).all()
    assert m["task_error_max"] < 1e-9  # the reference waited for the arm
    assert m["task_progress"] == 0.0
    row = dict(zip(*[render_metrics([m]).headers, render_metrics([m]).rows[0]], strict=True))
    assert row["task done"] == "0 %, 0.5 s late"
    assert row["fallback cycles by level"] == "fault 500"


def test_claims_belong_to_the_paper_scenario_and_to_files_that_ask(tmp_path: Path) -> None:
    metrics = [
        {"controller": kind, "order": k, "peak": {"acceleration": a}, "control_rms": 1.0}
        for kind, k, a in (("predictive", 1, 2.0), ("local-qp", 1, 8.0))
    ]
    full = simulate(
        get_builtin("paper-planar4").make_controller("pinv", 1),
        get_builtin("paper-planar4").initial_state(1),
        0.01,
    ).metrics
    runs = [{**full, **m, "peak": {**full["peak"], **m["peak"]}} for m in metrics]
    assert "Paper's claims" not in metrics_markdown(runs)  # type: ignore[arg-type]
    assert "4.0 × the predictive one's" in metrics_markdown(runs, claims=True)  # type: ignore[arg-type]
    for claims, shown in (("", False), ("paper_claims = true", True)):
        path = example_file(tmp_path, top=claims)
        out = tmp_path / f"out{shown}"
        result = CliRunner().invoke(
            main, ["compare", str(path), "--out", str(out), "--duration", "0.05"]
        )
        assert result.exit_code == 0, result.output
        assert ("Paper's claims" in (out / "metrics.md").read_text(encoding="utf-8")) is shown
        assert ("k1_peak_acceleration_ratio" in result.output) is shown
    assert get_builtin("paper-planar4").paper_claims


@pytest.mark.robots
@pytest.mark.parametrize("name", ["panda-circle", "ur5-line"])
def test_velocity_control_of_urdf_robots_keeps_the_acceleration_bounds(name: str) -> None:
    """k = 1 on a URDF robot bounds the command's rate by default: the start transient no longer
    asks for 122 rad/s² (panda-circle before); the paper's planar arm keeps (3) unchanged."""
    pytest.importorskip("pinocchio")
    scenario = get_builtin(name)
    assert scenario.velocity_rate_limit
    for kind in ("predictive", "local-qp"):
        controller = scenario.make_controller(kind, 1)
        assert controller.config.rate_limit
        m = simulate(controller, scenario.initial_state(1), 0.3).metrics
        assert m["violation"]["acceleration"] < 1e-9, kind
        assert m["task_error_max"] < 1e-4, kind
    paper = get_builtin("paper-planar4")
    assert not paper.velocity_rate_limit
    assert not paper.make_controller("predictive", 1).config.rate_limit
    assert not paper.make_controller("local-qp", 1).config.rate_limit


def test_scenario_files_set_the_velocity_rate_limit(tmp_path: Path) -> None:
    from predik.scenarios.loader import load_scenario

    scenario = load_scenario(example_file(tmp_path, controller="velocity_rate_limit = true"))
    assert scenario.velocity_rate_limit
    assert scenario.make_controller("predictive", 1).config.rate_limit
    assert not scenario.make_controller("predictive", 2).config.rate_limit  # k = 1 only
    assert scenario.paper_claims is False


@pytest.mark.slow
def test_tables_show_rounding_as_zero_and_the_json_keeps_it(tmp_path: Path) -> None:
    """Predictive k = 1 on the paper's circle grazes a position bound by 2.2e-16 rad."""
    out = tmp_path / "m.json"
    result = CliRunner().invoke(main, ["run", "paper-planar4", "--order", "1", "--json", str(out)])
    assert result.exit_code == 0, result.output
    raw = json.loads(out.read_text(encoding="utf-8"))["violation"]["position"]
    assert 0.0 < raw < 1e-15
    assert f"{raw:.3g}" not in result.output
    assert "Values below 1e-9 are shown as 0" in result.output
