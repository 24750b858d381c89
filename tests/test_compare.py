"""`compare` on paper-planar4 and on a TOML file: the paper's claims as numbers, the files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from predik.cli.main import main
from predik.comparison import FIGURES, compare, paper_claims, run_comparison
from predik.exceptions import ScenarioError

TOML = """
name = "planar3-small-circle"
description = "3-link planar arm, circle r = 0.3 m in 1 s"

[robot]
type = "planar"
link_lengths = [1.0, 1.0, 1.0]

[bounds]
position_min = [-3.0, -2.0, -2.0]
position_max = [3.0, 2.0, 2.0]
velocity = 3.0
acceleration = 60.0

[task]
path = "circle"
center = [1.5, 1.0]
radius = 0.3
duration = 1.0
acceleration_time = 0.25
"""


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    return out, compare("paper-planar4", out)


def _find(metrics, kind, order):
    (match,) = [m for m in metrics if m["controller"] == kind and m["order"] == order]
    return match


@pytest.mark.slow
def test_writes_every_file(paper):
    out, metrics = paper
    for name in ("metrics.json", "metrics.md", *FIGURES):
        assert (out / name).stat().st_size > 1000 or name.endswith((".json", ".md"))
    saved = json.loads((out / "metrics.json").read_text())
    assert [(m["controller"], m["order"]) for m in saved] == [
        ("predictive", 1),
        ("local-qp", 1),
        ("predictive", 2),
        ("local-qp", 2),
        ("pinv", 1),
    ]
    assert saved == json.loads(json.dumps(metrics))
    for m in saved:  # the keys of docs/design.md, "Metrics"
        for key in (
            "task_error_max",
            "task_error_rms",
            "violation",
            "peak",
            "control_rms",
            "fallback_cycles",
            "cycle_time_s",
            "qp",
            "cycles",
        ):
            assert key in m
        assert m["cycles"] == 3000
    table = (out / "metrics.md").read_text()
    assert table.count("\n| ") == 6  # header + five runs
    assert "× the predictive one's" in table


@pytest.mark.slow
def test_k1_local_qp_accelerations_far_above_predictive(paper):
    """Fig. 2: the local QP switches velocities abruptly when a bound activates."""
    _, metrics = paper
    claims = paper_claims(metrics)
    local, predictive = _find(metrics, "local-qp", 1), _find(metrics, "predictive", 1)
    ratio = local["peak"]["acceleration"] / predictive["peak"]["acceleration"]
    assert claims["k1_peak_acceleration_ratio"] == pytest.approx(ratio)
    assert ratio > 10.0  # measured 18.1 (649 vs 35.9 rad/s²)
    # Both track the circle and respect the bounds they enforce at k = 1 (q, q̇).
    for m in (local, predictive):
        assert m["task_error_max"] < 1e-4
        assert m["violation"]["position"] <= 1e-12
        assert m["violation"]["velocity"] == 0.0


@pytest.mark.slow
def test_k2_local_qp_saturates_predictive_stays_inside(paper):
    """Figs. 3-4: the local QP hits ±100 rad/s², the predictive one stays well inside."""
    _, metrics = paper
    local, predictive = _find(metrics, "local-qp", 2), _find(metrics, "predictive", 2)
    bound = 100.0
    assert local["peak"]["acceleration"] == pytest.approx(bound, abs=1e-9)
    assert local["saturated_cycles"] > 10  # measured 45
    assert predictive["peak"]["acceleration"] < 0.5 * bound  # measured 29.0
    assert predictive["saturated_cycles"] == 0
    assert predictive["violation"] == {"position": 0.0, "velocity": 0.0, "acceleration": 0.0}
    ratio = local["control_rms"] / predictive["control_rms"]
    assert ratio > 2.0  # measured 2.65 (8.82 vs 3.33 rad/s²)
    assert paper_claims(metrics)["k2_control_rms_ratio"] == pytest.approx(ratio)


@pytest.mark.slow
def test_compare_on_a_toml_file_through_the_cli(tmp_path):
    path = tmp_path / "planar3.toml"
    path.write_text(TOML)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["compare", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    saved = json.loads((out / "metrics.json").read_text())
    assert len(saved) == 5
    assert {m["scenario"] for m in saved} == {"planar3-small-circle"}
    for m in saved:
        assert m["cycles"] == 1000
        assert m["violation"]["velocity"] == 0.0
        if m["controller"] != "pinv":
            assert m["task_error_max"] < 1e-3
    for name in FIGURES:
        assert (out / name).is_file()


def test_unknown_scenario_fails_with_message(tmp_path):
    result = CliRunner().invoke(main, ["compare", "no-such-scenario", "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "unknown scenario 'no-such-scenario'" in result.output
    with pytest.raises(ScenarioError, match="unknown scenario 'no-such-scenario'"):
        run_comparison("no-such-scenario")
    missing = tmp_path / "missing.toml"
    result = CliRunner().invoke(main, ["compare", str(missing), "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "does not exist" in result.output


def test_paper_claims_from_numbers():
    def m(kind, order, acc, rms):
        return {
            "controller": kind,
            "order": order,
            "peak": {"acceleration": acc},
            "control_rms": rms,
        }

    claims = paper_claims(
        [
            m("predictive", 1, 10.0, 1.0),
            m("local-qp", 1, 80.0, 1.0),
            m("predictive", 2, 20.0, 2.0),
            m("local-qp", 2, 100.0, 5.0),
        ]
    )
    assert claims["k1_peak_acceleration_ratio"] == 8.0
    assert claims["k2_control_rms_ratio"] == 2.5
    assert np.isclose(claims["k2_local_peak_acceleration"], 100.0)
    assert paper_claims([m("pinv", 1, 1.0, 1.0)]) == {}
