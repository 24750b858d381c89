"""predik sweep: study files, run ids, random tasks, Dask against sequential, resuming, errors.

The random tasks are checked against forward kinematics computed here (the planar arm's by an
explicit loop, the Panda's by Pinocchio directly), and the Dask table against the sequential one.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from click.testing import CliRunner

from predik.cli.main import main
from predik.exceptions import PredikError, ScenarioError
from predik.sweep import (
    TIMING_COLUMNS,
    expand_runs,
    heatmap_figure,
    load_study,
    read_parquet,
    results_table,
    run_study,
    study_from_dict,
    summarize,
    tradeoff_figure,
)
from predik.sweep.bases import BASES_PACKAGE, BUILTIN_FILES, load_base, set_key
from predik.sweep.runner import RESULTS
from predik.sweep.study import builtin_studies, parameter_range
from predik.sweep.summary import success_flags
from predik.sweep.tasks import draw_tasks

ROOT = Path(__file__).parents[1]

# Six short runs on the paper's arm: 2 controllers × 3 random tasks of 0.2 s (200 cycles each).
SMALL = {
    "name": "small",
    "base": "paper-planar4",
    "cases": [
        {"controller": "predictive", "order": 2},
        {"controller": "local-qp", "order": 2},
    ],
    "tasks": {
        "count": 3,
        "seed": 7,
        "kinds": ["line", "circle"],
        "min_distance": 0.1,
        "max_distance": 0.3,
        "duration": 0.2,
    },
}


def _table(folder: Path) -> list[dict]:
    return read_parquet(folder / RESULTS).to_pylist()


def _without_timing(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows]


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def planar_fk(lengths: list[float], q: np.ndarray) -> np.ndarray:
    """End point of a planar arm: sum of l_i (cos, sin) of the cumulated angles."""
    x = y = angle = 0.0
    for length, qi in zip(lengths, q, strict=True):
        angle += qi
        x += length * math.cos(angle)
        y += length * math.sin(angle)
    return np.array([x, y])


# --- Dask against sequential -----------------------------------------------------------------


def test_local_cluster_of_two_workers_gives_the_sequential_table(tmp_path: Path) -> None:
    study = study_from_dict(SMALL)
    sequential = run_study(study, tmp_path / "seq", use_dask=False, figures=False)
    dask = run_study(study, tmp_path / "dask", workers=2, figures=False)
    assert sequential.made == dask.made == 6
    a, b = _table(tmp_path / "seq"), _table(tmp_path / "dask")
    assert [row["run_id"] for row in a] == [row["run_id"] for row in b]
    assert all(row["error"] is None for row in a)
    assert all(row["cycles"] == 200 for row in a)
    timing_a = [row["cycle_time_s.median"] for row in a]
    assert all(t > 0.0 for t in timing_a)  # measured, so left out of the comparison
    for row_a, row_b in zip(_without_timing(a), _without_timing(b), strict=True):
        assert row_a.keys() == row_b.keys()
        different = [k for k in row_a if not _same(row_a[k], row_b[k])]
        assert not different, f"{row_a['run_id']}: {different}"


def test_an_existing_cluster_is_used_by_its_address(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    study = study_from_dict({**SMALL, "cases": [{"controller": "predictive", "order": 2}]})
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",  # the loopback only
    ) as cluster:
        result = run_study(study, tmp_path, scheduler=cluster.scheduler_address, figures=False)
    assert result.made == 3
    assert all(row["error"] is None for row in result.rows)


# --- failed runs, resuming --------------------------------------------------------------------


def test_a_bad_value_is_an_error_row_and_the_study_completes(tmp_path: Path) -> None:
    study = study_from_dict(
        {
            "name": "bad",
            "base": "paper-planar4",
            "vary": {"task.duration": [0.2], "task.acceleration_time": [0.05, -1.0]},
        }
    )
    result = run_study(study, tmp_path, use_dask=False, figures=False)
    rows = _table(tmp_path)
    assert [row["param.task.acceleration_time"] for row in rows] == [0.05, -1.0]
    assert rows[0]["error"] is None
    assert rows[0]["cycles"] == 200  # ran (a 1 m circle in 0.2 s: no success, but a run)
    assert rows[1]["error"].startswith("ScenarioError: ")
    assert "[task] acceleration_time" in rows[1]["error"]
    assert rows[1]["task_error_max"] is None
    assert rows[1]["success"] is False
    assert len(result.failed) == 1
    assert [s.failed for s in result.summaries] == [0, 1]


def test_a_restarted_study_skips_the_runs_done(tmp_path: Path) -> None:
    study = study_from_dict(SMALL)
    runs = expand_runs(study)
    first = run_study(study, tmp_path, use_dask=False, figures=False)
    assert (first.made, first.skipped) == (6, 0)
    files = sorted((tmp_path / "runs").glob("*.json"))
    assert [f.stem for f in files] == sorted(run.run_id for run in runs)
    stamps = {f: f.stat().st_mtime_ns for f in files}
    before = _without_timing(_table(tmp_path))
    # an interrupted study: two runs missing
    files[0].unlink()
    files[3].unlink()
    second = run_study(study, tmp_path, use_dask=False, figures=False)
    assert (second.made, second.skipped) == (2, 4)
    for f in files[1:3] + files[4:]:
        assert f.stat().st_mtime_ns == stamps[f]  # not written again
    assert files[0].exists()
    assert files[3].exists()
    assert _without_timing(_table(tmp_path)) == before  # the runs made again: the same rows
    third = run_study(study, tmp_path, use_dask=True, figures=False)  # nothing left: no cluster
    assert (third.made, third.skipped) == (0, 6)


def test_an_unreadable_run_file_is_made_again(tmp_path: Path) -> None:
    study = study_from_dict({**SMALL, "cases": [{"controller": "predictive", "order": 2}]})
    run_study(study, tmp_path, use_dask=False, figures=False)
    broken = sorted((tmp_path / "runs").glob("*.json"))[1]
    broken.write_text("{not json", encoding="utf-8")
    again = run_study(study, tmp_path, use_dask=False, figures=False)
    assert again.made == 1
    assert again.unreadable == [broken]
    assert json.loads(broken.read_text(encoding="utf-8"))["run_id"] == broken.stem


# --- run ids ------------------------------------------------------------------------------


def test_run_ids_are_stable_and_depend_on_every_parameter() -> None:
    a = expand_runs(study_from_dict(SMALL))
    b = expand_runs(study_from_dict(SMALL))
    assert [r.run_id for r in a] == [r.run_id for r in b]
    assert len({r.run_id for r in a}) == 6
    seeded = expand_runs(study_from_dict({**SMALL, "tasks": {**SMALL["tasks"], "seed": 8}}))
    assert not {r.run_id for r in seeded} & {r.run_id for r in a}
    # a study extended by one setting keeps the ids of the runs it shares
    wider = {**SMALL, "cases": [*SMALL["cases"], {"controller": "pinv", "order": 1}]}
    assert {r.run_id for r in a} < {r.run_id for r in expand_runs(study_from_dict(wider))}


def test_vary_is_a_cartesian_product_in_file_order() -> None:
    study = study_from_dict(
        {
            "base": "paper-planar4",
            "vary": {
                "controller.input_weight": [1e-3, 1e-2],
                "controller": ["predictive", "local-qp", "pinv"],
            },
        }
    )
    runs = expand_runs(study)
    assert [(r.parameters["controller.input_weight"], r.controller) for r in runs] == [
        (w, c) for w in (1e-3, 1e-2) for c in ("predictive", "local-qp", "pinv")
    ]
    assert runs[0].data["controller"]["input_weight"] == 1e-3
    assert "controller" not in runs[0].data["controller"]  # a run key, not a scenario key


# --- random tasks -------------------------------------------------------------------------


def test_random_planar_tasks_reach_the_fk_of_their_configuration_and_are_seeded() -> None:
    study = study_from_dict(SMALL)
    base = load_base("paper-planar4")
    scenario = base.scenario()
    lengths = base.data["robot"]["link_lengths"]
    tasks = draw_tasks("paper-planar4", scenario, study.tasks)
    again = draw_tasks("paper-planar4", scenario, study.tasks)
    other = draw_tasks(
        "paper-planar4",
        scenario,
        study_from_dict({**SMALL, "tasks": {**SMALL["tasks"], "seed": 8}}).tasks,
    )
    assert [t.q_target.tolist() for t in tasks] == [t.q_target.tolist() for t in again]
    assert not np.allclose(tasks[0].q_target, other[0].q_target)
    p0 = planar_fk(lengths, scenario.q0)
    lo, hi = scenario.bounds.position_min, scenario.bounds.position_max
    for task in tasks:
        target = planar_fk(lengths, task.q_target)
        np.testing.assert_allclose(task.target, target, atol=1e-12)
        assert np.all(task.q_target >= lo)
        assert np.all(task.q_target <= hi)
        assert 0.1 <= np.linalg.norm(target - p0) <= 0.3
        built = base.scenario({**base.data, **task.tables})
        reference = built.task.reference
        T = reference.duration
        np.testing.assert_allclose(reference.evaluate(0.0)[0], p0, atol=1e-12)
        at = T if task.kind == "line" else T / 2  # the circle passes the target halfway
        np.testing.assert_allclose(reference.evaluate(at)[0], target, atol=1e-9)
        np.testing.assert_array_equal(built.q0, scenario.q0)
    assert [t.kind for t in tasks] == ["line", "circle", "line"]


@pytest.mark.robots
def test_random_pose_tasks_end_at_the_pose_of_their_configuration() -> None:
    pin = pytest.importorskip("pinocchio")
    base = load_base("panda-circle")
    scenario = base.scenario()
    sampling = study_from_dict(
        {"base": "panda-circle", "tasks": {"count": 2, "kinds": ["pose"], "seed": 1}}
    ).tasks
    tasks = draw_tasks("panda-circle", scenario, sampling)
    robot = scenario.robot
    for task in tasks:
        # FK by Pinocchio itself, on the robot's own model and frame
        q_pin = robot._to_pin(task.q_target[None, :])[0]
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, q_pin)
        placement = pin.updateFramePlacement(robot.model, data, robot.frame_id)
        np.testing.assert_allclose(task.target, placement.translation, atol=1e-12)
        built = base.scenario({**base.data, **task.tables})
        T = built.task.duration
        error = built.task.error(task.q_target, T)
        assert np.linalg.norm(error) < 1e-9  # position and orientation of q* at the end


# --- study files --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"vary": {}}, r"needs the key 'base'"),
        ({"base": "paper-planar4", "varry": {}}, r"unknown key 'varry' in the study file"),
        (
            {"base": "paper-planar4", "vary": {"controler.input_weight": [1]}},
            r"\[vary\] 'controler.input_weight' is no parameter",
        ),
        ({"base": "paper-planar4", "vary": {"task.duration": []}}, r"task.duration has no values"),
        (
            {"base": "paper-planar4", "vary": {"task.duration": 2.0}},
            r"must be a list of values or a range table",
        ),
        (
            {"base": "paper-planar4", "vary": {"order": {"start": 1, "stop": 3}}},
            r"needs exactly one of 'num' and 'step'",
        ),
        (
            {"base": "paper-planar4", "vary": {"order": {"start": 1, "stop": 3, "step": -1}}},
            r"step = -1.0 never goes from 1.0 to 3.0",
        ),
        (
            {"base": "paper-planar4", "tasks": {"seed": 1}},
            r"\[tasks\] needs the key 'count'",
        ),
        (
            {"base": "paper-planar4", "tasks": {"count": 2, "kinds": ["spiral"]}},
            r"\[tasks\] kinds must be a non-empty list of line, circle, pose",
        ),
        (
            {
                "base": "paper-planar4",
                "tasks": {"count": 2, "min_distance": 0.5, "max_distance": 0.2},
            },
            r"max_distance = 0.2 is below min_distance = 0.5",
        ),
        ({"base": "paper-planar4", "metrics": ["speed"]}, r"metrics: unknown metric 'speed'"),
        (
            {"base": "paper-planar4", "summary": {"heatmap": ["order", "controller"]}},
            r"heatmap: 'order' is neither a parameter",
        ),
        (
            {"base": "paper-planar4", "success": {"task_error": 0}},
            r"\[success\] task_error must be positive",
        ),
        (
            {"base": "paper-planar4", "cases": [{"order": 1}], "vary": {"order": [1, 2]}},
            r"'order' is set in both \[\[cases\]\] and \[vary\]",
        ),
    ],
)
def test_study_file_errors_name_the_key(data: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        study_from_dict(data)


def test_study_errors_found_when_the_runs_are_listed() -> None:
    with pytest.raises(ScenarioError, match=r"lists the run .* twice"):
        expand_runs(study_from_dict({"base": "paper-planar4", "vary": {"order": [1, 1]}}))
    with pytest.raises(ScenarioError, match=r"base 'nowhere.toml' is neither a built-in"):
        expand_runs(study_from_dict({"base": "nowhere.toml"}))
    with pytest.raises(ScenarioError, match=r"'panda-teleop': this built-in has no file form"):
        load_base("panda-teleop")
    with pytest.raises(ScenarioError, match=r"sets controller.grid = 'table1', which is no table"):
        expand_runs(
            study_from_dict(
                {"base": "paper-planar4", "vary": {"controller.grid.n_control": [2, 3]}}
            )
        )
    with pytest.raises(ScenarioError, match=r"'pose' needs a robot with an orientation"):
        expand_runs(
            study_from_dict({"base": "paper-planar4", "tasks": {"count": 1, "kinds": ["pose"]}})
        )


def test_ranges_include_both_ends() -> None:
    assert parameter_range({"start": 1, "stop": 4, "step": 1}, "r") == (1, 2, 3, 4)
    assert parameter_range({"start": 1, "stop": 7, "num": 3}, "r") == (1, 4, 7)
    assert parameter_range({"start": 0.0, "stop": 1.0, "num": 3}, "r") == (0.0, 0.5, 1.0)
    logs = parameter_range({"start": 1e-3, "stop": 1e-1, "num": 3, "scale": "log"}, "r")
    np.testing.assert_allclose(logs, [1e-3, 1e-2, 1e-1], rtol=1e-12)


def test_set_key_creates_tables_and_copies_the_value() -> None:
    data: dict = {"controller": {"grid": {"n_control": 4, "factor": 8.0}}}
    value = [1.0, 2.0]
    set_key(data, "controller.grid.n_control", 3)
    set_key(data, "bounds.velocity", value)
    value.append(3.0)
    assert data == {
        "controller": {"grid": {"n_control": 3, "factor": 8.0}},
        "bounds": {"velocity": [1.0, 2.0]},
    }


def test_success_flags_read_every_criterion() -> None:
    study = study_from_dict({"base": "paper-planar4"})
    good = {
        "error": None,
        "violation.position": 0.0,
        "violation.velocity": 1e-9,
        "violation.acceleration": 0.0,
        "task_error_max": 5e-4,
        "task_progress": 1.0,
        "interrupted": False,
    }
    assert success_flags(good, study.success)["success"]
    assert not success_flags({**good, "violation.acceleration": 1e-3}, study.success)["success"]
    assert not success_flags({**good, "task_error_max": 2e-3}, study.success)["tracked"]
    assert not success_flags({**good, "orientation_error_max": 0.1}, study.success)["tracked"]
    assert not success_flags({**good, "task_progress": 0.97}, study.success)["completed"]
    assert not success_flags({**good, "error": "x"}, study.success)["success"]


# --- the built-in study and its base files ------------------------------------------------


@pytest.mark.parametrize(("name", "file"), sorted(BUILTIN_FILES.items()))
def test_the_base_files_are_the_examples_of_the_builtins(name: str, file: str) -> None:
    from importlib import resources

    shipped = resources.files(BASES_PACKAGE).joinpath(file).read_text("utf-8")
    assert shipped == (ROOT / "examples" / "scenarios" / file).read_text(encoding="utf-8")


def test_the_builtin_studies_load() -> None:
    assert set(builtin_studies()) == {"panda-control-instants", "random-targets"}
    grid = load_study("panda-control-instants")
    assert grid.vary == {
        "controller.grid.n_control": (1, 2, 3, 4, 5),
        "controller.grid.factor": (2.0, 4.0, 8.0),
    }
    study = load_study("random-targets")
    assert study.bases == ("panda-circle", "ur5-line")
    assert study.tasks is not None
    assert study.tasks.count == 40
    assert [case["controller"] for case in study.cases] == ["predictive", "local-qp", "pink"]


# --- the command line ---------------------------------------------------------------------


def test_cli_sweep_writes_the_table_summary_and_figures(tmp_path: Path) -> None:
    study = tmp_path / "study.toml"
    study.write_text(
        'base = "paper-planar4"\n'
        "[vary]\n"
        '"task.duration" = [0.2]\n'
        '"task.acceleration_time" = [0.05]\n'
        '"controller.input_weight" = [1e-3, 1e-2]\n'
        '"controller" = ["predictive", "local-qp"]\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["sweep", str(study), "--out", str(out), "--sequential"])
    assert result.exit_code == 0, result.output
    assert "4 runs, 4 made now" in result.output
    assert "0 already done, 0 failed" in result.output
    for name in ("results.parquet", "summary.md", "summary.json", "tradeoff.png", "heatmap.png"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert [s["runs"] for s in summary] == [1, 1, 1, 1]
    assert "| controller.input_weight |" in (out / "summary.md").read_text(encoding="utf-8")


def test_cli_sweep_refuses_a_bad_study_with_its_message(tmp_path: Path) -> None:
    study = tmp_path / "study.toml"
    study.write_text('base = "paper-planar4"\n[vary]\nspeed = [1]\n', encoding="utf-8")
    result = CliRunner().invoke(main, ["sweep", str(study), "--out", str(tmp_path / "o")])
    assert result.exit_code == 1
    assert "[vary] 'speed' is no parameter" in result.output
    result = CliRunner().invoke(main, ["sweep", "no-such-study", "--out", str(tmp_path / "o")])
    assert (
        "unknown study 'no-such-study'; built-in studies: panda-control-instants, "
        "random-targets" in result.output
    )


def test_without_distributed_the_message_names_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    study = study_from_dict({"base": "paper-planar4", "vary": {"task.duration": [0.2]}})
    with pytest.raises(PredikError, match=r'the \[sweep\] extra: pip install "predik\[sweep\]"'):
        run_study(study, tmp_path, figures=False)
    assert os.listdir(tmp_path / "runs") == []


# --- table, summary and heat map on rows written by hand ----------------------------------


def _row(run: str, weight: float, kind: str, success: bool, error: str | None = None) -> dict:
    return {
        "run_id": run,
        "base": "paper-planar4",
        "task": 0,
        "task_kind": kind,
        "task_target": [1.0, 2.0],
        "param.controller.input_weight": weight,
        "param.controller.grid": "table1" if weight < 0.01 else {"n_control": 4, "factor": 8.0},
        "task_error_max": None if error else 1e-4 * (1 + len(run)),
        "peak.jerk": None if error else 10.0,
        "cycle_time_s.median": None if error else 2e-4,
        "error": error,
        "success": success,
        "wall_time_s": 0.1,
    }


def test_results_table_types_its_columns() -> None:
    rows = [_row("a", 1e-3, "line", True), _row("bb", 1e-1, "circle", False, "ScenarioError: x")]
    table = results_table(rows, ["controller.input_weight", "controller.grid"])
    types = {field.name: str(field.type) for field in table.schema}
    assert types["param.controller.input_weight"] == "double"
    assert types["param.controller.grid"] == "string"  # a string and a table: JSON text
    assert types["task_target"] == "list<item: double>"
    assert types["task_error_max"] == "double"
    grid = table.column("param.controller.grid").to_pylist()
    assert [json.loads(value) for value in grid] == ["table1", {"factor": 8.0, "n_control": 4}]
    assert table.column("task_error_max").to_pylist() == [2e-4, None]


def test_summary_groups_by_setting_with_numpy_percentiles() -> None:
    study = study_from_dict(
        {
            "base": "paper-planar4",
            "vary": {"controller.input_weight": [1e-3, 1e-1]},
            "summary": {"metrics": ["task_error_max"], "percentiles": [25]},
        }
    )
    rows = [
        {**_row(f"r{i}", w, "line", i % 2 == 0), "task_error_max": e}
        for i, (w, e) in enumerate([(1e-3, 1.0), (1e-3, 2.0), (1e-3, 4.0), (1e-1, 3.0)])
    ]
    rows.append(_row("r9", 1e-1, "line", False, "SolverError: y"))
    first, second = summarize(rows, study)
    assert (first.runs, first.failed, second.runs, second.failed) == (3, 0, 2, 1)
    assert first.rates["success"] == pytest.approx(2 / 3)
    assert first.statistics["task_error_max"] == {
        "median": np.median([1.0, 2.0, 4.0]),
        "p25": np.percentile([1.0, 2.0, 4.0], 25),
    }
    assert second.statistics["task_error_max"]["median"] == 3.0  # the failed run left out
    assert second.errors == {"SolverError: y": 1}


def test_heatmap_cells_are_the_success_rates_and_failed_cells_say_so() -> None:
    study = study_from_dict(
        {"base": "paper-planar4", "vary": {"controller.input_weight": [1e-3, 1e-1]}}
    )
    rows = [
        _row("a", 1e-3, "line", True),
        _row("b", 1e-3, "line", False),
        _row("c", 1e-3, "circle", True),
        _row("d", 1e-1, "line", True),
        _row("e", 1e-1, "circle", False, "ScenarioError: z"),
    ]
    _, axes = heatmap_figure(rows, study, ("controller.input_weight", "task_kind"))
    cells = np.ma.filled(axes.images[0].get_array(), np.nan)
    # rows: task kinds in order of appearance (line, circle); columns: weights ascending
    np.testing.assert_array_equal(cells[0], [50.0, 100.0])
    assert cells[1, 0] == 100.0
    assert np.isnan(cells[1, 1])
    assert "error" in [text.get_text() for text in axes.texts]
    _, (left, right) = tradeoff_figure(rows, study)
    assert left.get_xscale() == right.get_yscale() == "log"
    assert len(left.collections) == 3  # the successful and failed points of each setting that ran


def test_ctrl_c_keeps_the_runs_finished_and_the_same_command_resumes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import predik.sweep.execute as execute

    study = tmp_path / "study.toml"
    study.write_text(
        'base = "paper-planar4"\n[vary]\n"task.duration" = [0.2]\n'
        '"task.acceleration_time" = [0.03, 0.04, 0.05]\n',
        encoding="utf-8",
    )
    made: list[str] = []
    original = execute.execute_run

    def interrupted_at_the_third(run):  # type: ignore[no-untyped-def]
        if len(made) == 2:
            raise KeyboardInterrupt
        made.append(run.run_id)
        return original(run)

    monkeypatch.setattr(execute, "execute_run", interrupted_at_the_third)
    command = ["sweep", str(study), "--out", str(tmp_path / "out"), "--sequential"]
    result = CliRunner().invoke(main, command)
    assert result.exit_code == 130
    assert "the same command resumes the study" in " ".join(result.output.split())
    assert sorted(p.stem for p in (tmp_path / "out" / "runs").glob("*.json")) == sorted(made)
    monkeypatch.setattr(execute, "execute_run", original)
    result = CliRunner().invoke(main, command)
    assert result.exit_code == 0, result.output
    assert "3 runs, 1 made now" in result.output
    assert "2 already done" in result.output


# --- regressions found by hand ------------------------------------------------------------


def test_a_run_lasts_the_files_duration_and_measures_the_clearance(tmp_path: Path) -> None:
    """The sweep ignored the base's top-level ``duration`` (ran the task's 3 s) and left the
    ``clearance_*`` columns empty on a scenario with obstacles; ``duration`` could not be
    varied. The clearance is checked against the closed form at the start (the arm at q0,
    link 1 nearest the disc)."""
    base = tmp_path / "base.toml"
    example = ROOT / "examples" / "scenarios" / "planar4_obstacles.toml"
    base.write_text("duration = 0.05\n" + example.read_text(encoding="utf-8"), encoding="utf-8")
    study = study_from_dict(
        {"name": "obstacles", "base": "base.toml", "vary": {"duration": [0.02, 0.03]}},
        folder=tmp_path,
    )
    run_study(study, tmp_path / "out", use_dask=False, figures=False)
    rows = _table(tmp_path / "out")
    assert [row["cycles"] for row in rows] == [20, 30]
    q0 = np.array(
        [2.166806981688222, -0.38441805347719876, -1.2016846280642566, -0.9424336488571063]
    )
    joints = np.vstack([np.zeros(2), planar_fk_points(q0)])
    centre, distance = np.array([-1.6, 0.2]), np.inf
    for a, b in itertools.pairwise(joints):
        s = np.clip((centre - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        distance = min(distance, float(np.linalg.norm(centre - a - s * (b - a))) - 0.15)
    for row in rows:
        assert row["error"] is None
        assert row["clearance_min"] == pytest.approx(distance, abs=1e-9)
        assert row["clearance_margin"] == 0.02
    assert expand_runs(study)[0].data["duration"] == 0.02  # the parameter sets the top level


def planar_fk_points(q: np.ndarray) -> np.ndarray:
    """The joint positions after each link of the paper's arm (unit links), ``(n, 2)``."""
    angles = np.cumsum(q)
    return np.cumsum(np.column_stack((np.cos(angles), np.sin(angles))), axis=0)


def test_an_edited_base_file_gives_new_run_ids(tmp_path: Path) -> None:
    """Resuming reused the stored runs of a base file edited since (the ids hashed its name)."""
    base = tmp_path / "base.toml"
    example = ROOT / "examples" / "scenarios" / "planar4_obstacles.toml"
    base.write_text(example.read_text(encoding="utf-8"), encoding="utf-8")
    study = {"name": "s", "base": "base.toml", "vary": {"duration": [0.02]}}
    before = expand_runs(study_from_dict(study, folder=tmp_path))[0].run_id
    assert expand_runs(study_from_dict(study, folder=tmp_path))[0].run_id == before
    base.write_text(example.read_text(encoding="utf-8").replace("0.1 ", "0.2 "), "utf-8")
    assert expand_runs(study_from_dict(study, folder=tmp_path))[0].run_id != before


@pytest.mark.parametrize("address", ["not a url", "tcp://", "xyz://127.0.0.1:5"])
def test_a_malformed_scheduler_address_is_a_clean_error(tmp_path: Path, address: str) -> None:
    """An address without a port or with an unknown scheme was a raw ValueError traceback."""
    pytest.importorskip("distributed")
    study = tmp_path / "s.toml"
    study.write_text('base = "paper-planar4"\n[vary]\n"duration" = [0.01]\n', encoding="utf-8")
    # In a fresh process: a Client built in a process that ran a cluster before fails otherwise.
    command = "from predik.cli.main import main; main()"
    out = tmp_path / "out"
    arguments = ["sweep", str(study), "--out", str(out), "--scheduler", address]
    result = subprocess.run(
        [sys.executable, "-c", command, *arguments], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 1
    assert "cannot reach the Dask scheduler" in result.stderr
    assert "Traceback" not in result.stderr
