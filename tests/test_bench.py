"""The benchmark runner ships in the package: predik.bench, predik bench, python -m benchmarks."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from predik.bench import cycle, scaling
from predik.cli.main import main
from predik.scenarios import get_builtin

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, env=env, check=False
    )


def test_bench_modules_import_outside_the_checkout(tmp_path: Path) -> None:
    """From a folder without benchmarks/, as after a non-editable install."""
    script = (
        "import sys\n"
        "import predik.bench.runner, predik.bench.instructions, predik.bench.__main__\n"
        "assert 'benchmarks' not in sys.modules\n"
        "print(sorted(predik.bench.runner.MODES))\n"
    )
    done = run("-c", script, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "['default', 'full', 'quick']"
    done = run("-m", "predik.bench", "--help", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "--quick" in done.stdout


def test_checkout_commands_forward_to_the_package() -> None:
    done = run("-m", "benchmarks", "--help", cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: python -m benchmarks")
    done = run("-m", "benchmarks.instructions", "--help", cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert "--order" in done.stdout
    same = (
        "from benchmarks.instructions import instructions\n"
        "from predik.bench.instructions import instructions as packaged\n"
        "assert instructions is packaged\n"
    )
    done = run("-c", same, cwd=ROOT)
    assert done.returncode == 0, done.stderr


def test_cli_bench_help_names_the_modes() -> None:
    result = CliRunner().invoke(main, ["bench", "--help"])
    assert result.exit_code == 0, result.output
    assert "--quick" in result.output
    assert "--full" in result.output


def test_kept_qps_of_a_run_are_every_nth_cycle_once() -> None:
    """3000 cycles, a QP kept every 1000: cycles 999, 1999, 2999 (the final progress call of
    simulate() does not keep the last one twice)."""
    run_ = cycle.run_cycle(1, keep_every=1000)
    assert run_.problem_cycles == [999, 1999, 2999]
    assert len(run_.problems) == len(run_.problem_statuses) == 3
    assert run_.cycle_time.shape == run_.solve_time.shape == (3000,)
    assert np.all(run_.solve_time <= run_.cycle_time)
    none = cycle.run_cycle(1, keep_every=1000, controller="pinv")
    assert none.problems == []
    assert run_.tail == "zero"  # the scenario's own
    assert none.tail is None  # no grid


def test_a_cycle_run_can_replace_the_tail() -> None:
    run_ = cycle.run_cycle(2, tail="viable")
    assert run_.tail == "viable"
    assert (run_.levels == 0).all()  # all nominal: no soft-tail cycle with the viable tail


def test_a_run_with_distance_rows_records_the_cycles_that_ask_the_scene(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``asked`` flags exactly the cycles in which the scene's distances were evaluated."""
    from predik.collision import CollisionScene

    calls: list[float] = []
    original = CollisionScene.distances

    def counting(self, q, t=0.0, gradients=True):
        calls.append(float(np.min(t)))  # the first control instant: one step after the cycle
        return original(self, q, t, gradients)

    monkeypatch.setattr(CollisionScene, "distances", counting)
    run_ = cycle.run_cycle(2, scenario="planar4-obstacle")
    assert run_.asked is not None
    assert run_.asked.shape == run_.cycle_time.shape == (3000,)
    # one evaluation per asking cycle (the term asks every instant at once), in cycle order
    asking = np.flatnonzero(run_.asked)
    assert len(calls) == asking.size > 100
    np.testing.assert_array_equal(np.round(np.array(calls) / 1e-3).astype(int) - 1, asking)
    assert cycle.run_cycle(1, scenario="planar4-obstacle", controller="pinv").asked is None


KERNELS = (
    "pair_distances",
    "chain_frames",
    "chain_motions",
    "planar_motions",
    "certify",
    "distance_rows",
)


@pytest.mark.parametrize(
    "scenario",
    [
        "planar4-obstacle",
        pytest.param("panda-obstacle", marks=[pytest.mark.slow, pytest.mark.robots]),
    ],
)
def test_the_numpy_rows_run_calls_no_kernel(scenario: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """``run_cycle(compiled=False)``, the benchmark's NumPy rows: no compiled kernel in its
    cycles (the URDF bodies' frames included); only the built-in scene's own warm-up calls,
    when the scenario is built."""
    from predik import compiled

    if not compiled.AVAILABLE:
        pytest.skip("needs numba (the [fast] extra)")
    if scenario.startswith("panda"):
        pytest.importorskip("pinocchio")
    # Every kernel compiled before they are wrapped (a kernel compiled while another one it
    # calls is a Python wrapper would not compile).
    get_builtin(scenario).make_controller("predictive", 2)
    calls = {name: 0 for name in KERNELS}
    for name in KERNELS:
        kernel = getattr(compiled, name)

        def counting(*args, name=name, kernel=kernel):
            calls[name] += 1
            return kernel(*args)

        monkeypatch.setattr(compiled, name, counting)
    plain = cycle.run_cycle(2, scenario=scenario, compiled=False)
    warm_up = sum(calls.values())
    assert plain.compiled is False
    assert warm_up <= 3  # pair_distances and the bodies' motions, once, when it was built
    fast = cycle.run_cycle(2, scenario=scenario)
    assert fast.compiled is True
    assert sum(calls.values()) - warm_up > plain.cycle_time.size  # certify every cycle
    np.testing.assert_array_equal(plain.asked, fast.asked)


def test_scaling_case_and_plot(tmp_path: Path) -> None:
    row = scaling.time_case(4, 2, 5, 10, cycles=6)
    assert row["variables"] == 4 * 5
    assert 0.0 < row["solve_median_s"] <= row["cycle_median_s"]
    rows = [row, {**row, "joints": 7}, {**row, "control": 10, "prediction": 40}]
    path = tmp_path / "scaling.png"
    scaling.plot(rows, path)
    assert path.stat().st_size > 10_000


@pytest.mark.slow
def test_quick_bench_through_the_cli(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The whole quick benchmark (about a minute) writes its JSON and plot."""
    import json

    from predik.bench import runner

    monkeypatch.setitem(
        runner.MODES,
        "quick",
        {"repeats": 1, "keep_every": 500, "scaling_cycles": 5, "full_sweep": False},
    )
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(main, ["bench", "--quick", "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert data["mode"] == "quick"
    assert [c["order"] for c in data["cases"][:2]] == [1, 2]
    # paper-planar4 k = 2 with the zero tail, then with the viable tail and the ratios.
    zero, viable = data["cases"][1], data["cases"][2]
    assert (zero["tail"], viable["tail"]) == ("zero", "viable")
    assert viable["order"] == 2
    assert viable["non_nominal_cycles"] == 0  # the zero tail's 718 soft-tail cycles are gone
    for key in ("median", "p99"):
        expected = viable["cycle_time_s"][key] / zero["cycle_time_s"][key]
        assert viable["ratio_to_zero_tail"][key] == pytest.approx(expected)
    assert (tmp_path / "bench_scaling.png").stat().st_size > 10_000
    # with distance rows, then without: the ratios, the near (asking) cycles' median among them
    # and by the NumPy rows (the kernels' reference) after the run without
    first = next(c for c in data["cases"] if "ratio_to_ignoring_obstacles" in c)
    index = data["cases"].index(first)
    ignoring, plain = data["cases"][index + 1], data["cases"][index + 2]
    assert ignoring["controller"] == "predictive-ignoring-obstacles"
    assert first["compiled_kernels"] == (data["machine"]["numba"] is not None)
    assert plain["compiled_kernels"] is False  # the rows' path as the run took it
    for avoiding in (first, plain):
        near = avoiding["asking_cycles"]
        assert 0 < near["count"] < avoiding["cycles"]
        assert avoiding["ratio_to_ignoring_obstacles"]["asking_median"] == pytest.approx(
            near["median"] / ignoring["cycle_time_s"]["median"]
        )
    assert first["asking_cycles"]["count"] == plain["asking_cycles"]["count"]  # the same run
    if importlib.util.find_spec("pinocchio") is not None:  # the fallback levels on the Panda
        levels = {(row["case"], row["level"]): row for row in data["fallback_levels"]}
        assert levels["fast-circle", "scaled"]["cycles"] > 500
        assert levels["beyond-bound", "task_relaxed"]["solves_median"] == 3
