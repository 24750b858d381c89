"""Hostile input on the command line: every output checked before the run and written on its
own, no traceback for any value, Ctrl-C everywhere, progress without a terminal."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from predik.cli import common, run
from predik.cli.main import main
from predik.simulation.log import RunLog

SHORT = ["--duration", "0.02"]


def invoke(*args: str) -> object:
    return CliRunner().invoke(main, list(args))


def unwritable(tmp_path: Path) -> list[str]:
    """Paths no process can write, root included: under /proc, and below a plain file."""
    blocker = tmp_path / "a-file"
    blocker.write_text("x", encoding="utf-8")
    return ["/proc/predik/out.json", str(blocker / "out.json")]


@pytest.mark.parametrize(
    ("command", "option"),
    [
        ("run", "--json"),
        ("run", "--log"),
        ("run", "--plots"),
        ("compare", "--out"),
        ("bench", "--json"),
    ],
)
def test_an_unwritable_output_is_refused_before_the_run(
    tmp_path: Path, command: str, option: str
) -> None:
    for path in unwritable(tmp_path):
        extra = SHORT if command != "bench" else ["--quick"]
        args = [command, "paper-planar4"] if command != "bench" else [command]
        result = invoke(*args, *extra, option, path)
        assert result.exit_code == 2, result.output
        assert f"{option} {path}: cannot write in" in result.output
        assert "Traceback" not in result.output
        assert "cycles" not in result.output  # nothing was simulated
        assert result.exception is None or isinstance(result.exception, SystemExit)


def test_an_output_that_is_the_scenario_or_another_output_is_refused(tmp_path: Path) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text((Path("examples/scenarios/planar4_fast_circle.toml")).read_text())
    result = invoke("run", str(scenario), *SHORT, "--json", str(scenario))
    assert result.exit_code == 2
    assert "is the scenario file itself" in result.output
    assert scenario.read_text().startswith(
        Path("examples/scenarios/planar4_fast_circle.toml").read_text()[:20]
    )
    same = str(tmp_path / "x.out")
    result = invoke("run", "paper-planar4", *SHORT, "--json", same, "--log", same)
    assert result.exit_code == 2
    assert "--log and --json both write" in result.output
    plots = tmp_path / "plots"
    result = invoke(
        "run",
        "paper-planar4",
        *SHORT,
        "--plots",
        str(plots),
        "--json",
        str(plots / "velocities.png"),
    )
    assert result.exit_code == 2
    assert "both write" in result.output
    result = invoke("run", "paper-planar4", *SHORT, "--json", str(tmp_path))
    assert result.exit_code == 2
    assert "is a directory" in result.output  # click's own check of --json


def test_log_is_written_at_the_path_given_and_said_so(tmp_path: Path) -> None:
    target = tmp_path / "x.txt"
    result = invoke("run", "paper-planar4", *SHORT, "--log", str(target))
    assert result.exit_code == 0, result.output
    assert f"log written to {target}" in result.output
    assert not (tmp_path / "x.txt.npz").exists()
    log = RunLog.load(target)
    assert log.cycles_done == 20


def test_one_failing_output_loses_nothing_else(tmp_path: Path, monkeypatch) -> None:
    def broken(path, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(run, "write_json", broken)
    result = invoke(
        "run", "paper-planar4", *SHORT,
        "--json", str(tmp_path / "m.json"),
        "--log", str(tmp_path / "run.npz"),
        "--plots", str(tmp_path / "plots"),
    )  # fmt: skip
    assert result.exit_code == 1
    assert "could not write the metrics" in result.output
    assert "No space left on device" in result.output
    assert (tmp_path / "run.npz").is_file()
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(
        ["positions.png", "velocities.png", "accelerations.png", "task_error.png", "arm.png"]
    )


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0", "-1", "abc", ""])
def test_a_duration_that_is_not_positive_and_finite_is_refused(value: str) -> None:
    result = invoke("run", "paper-planar4", "--duration", value)
    assert result.exit_code == 2, result.output
    assert "Invalid value for '--duration'" in result.output


@pytest.mark.parametrize("duration", ["1e9", "36000"])
def test_a_run_too_long_for_memory_is_refused_before_its_first_cycle(duration: str) -> None:
    start = time.monotonic()
    result = invoke("run", "paper-planar4", "--duration", duration)
    assert result.exit_code == 1
    assert "GiB for its log and metrics" in result.output
    assert "shorten the duration" in result.output
    assert time.monotonic() - start < 30  # refused, not run for hours


def test_the_memory_estimate_is_the_log_that_is_allocated() -> None:
    log = RunLog.allocate(1000, 7, 2, 1e-3)
    arrays = sum(np.asarray(getattr(log, name)).nbytes for name in log.__dataclass_fields__)
    assert abs(RunLog.nbytes_for(1000, 7, 2) - arrays) <= 64


def test_bench_refuses_a_core_that_does_not_exist() -> None:
    result = invoke("bench", "--quick", "--cpu", "4096")
    assert result.exit_code == 2
    assert "--cpu 4096: no such core" in result.output


def test_progress_without_a_terminal_prints_lines(capsys) -> None:
    lines = common.ProgressLines(interval=0.0)
    lines("run", 10, 100)
    lines("run", 10, 100)  # the same again: not repeated
    lines("run", 100, 100)
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("run: 10/100 cycles (10 %)")
    assert err[1].startswith("run: 100/100 cycles (100 %)")
    assert len(err) == 2
    result = CliRunner().invoke(main, ["run", "paper-planar4", *SHORT])
    assert "paper-planar4 · predictive k=2: 20/20 cycles (100 %)" in result.output


# Ctrl-C, in a real process: SIGINT as a terminal sends it ----------------------------------


def interrupt(args: list[str], after: float, cwd: Path) -> tuple[int, str, float]:
    """Run ``predik args``, send SIGINT after ``after`` seconds; (exit code, stderr, seconds
    from the signal to the exit)."""
    process = subprocess.Popen(
        [sys.executable, "-c", "from predik.cli.entry import main; main()", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        # A shell's background job ignores SIGINT, and children inherit that: restore it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(after)
    sent = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    return process.returncode, err, time.monotonic() - sent


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery")
def test_ctrl_c_during_a_run_writes_what_it_has_and_exits_130(tmp_path: Path) -> None:
    out = tmp_path / "m.json"
    code, err, _ = interrupt(
        ["run", "paper-planar4", "--duration", "60", "--json", str(out)], 4.0, tmp_path
    )
    assert code == 130, err
    assert "Traceback" not in err
    metrics = json.loads(out.read_text(encoding="utf-8"))
    assert metrics["interrupted"] is True
    assert 0 < metrics["cycles"] < 60_000


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery")
def test_ctrl_c_during_compare_stops_and_marks_what_is_incomplete(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    code, err, _ = interrupt(
        ["compare", "paper-planar4", "--duration", "60", "--out", str(out)], 4.0, tmp_path
    )
    assert code == 130, err
    assert "Traceback" not in err
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics[-1]["interrupted"] is True
    assert len(metrics) < 5  # the runs after the interrupted one were not made
    document = (out / "metrics.md").read_text(encoding="utf-8")
    assert document.startswith("Interrupted (Ctrl-C):")
    assert "not run:" in document


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery")
@pytest.mark.parametrize("after", [0.3, 0.8])
def test_ctrl_c_during_start_up_gives_no_traceback(tmp_path: Path, after: float) -> None:
    code, err, seconds = interrupt(["compare", "panda-circle", "--out", "x"], after, tmp_path)
    assert "Traceback" not in err
    assert code == 130, err
    # At 0.8 s a fast machine may already simulate: the figures of what is complete are drawn
    # before the exit (about 2 s for the Panda's), so the bound is loose.
    assert seconds < 10.0
