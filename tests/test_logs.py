"""Logs lose nothing: .npz roundtrip, an interrupted run keeps its cycles, the CLI writes logs."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import paper_setup
from predik import (
    Level,
    PredictiveController,
    RunLog,
    RunResult,
    simulate,
)
from predik.cli.main import main

ARM, BOUNDS, T = paper_setup.ARM, paper_setup.BOUNDS, paper_setup.T


def controller(order: int = 2, duration: float = 3.0) -> PredictiveController:
    return paper_setup.controller(order, paper_setup.circle_task(duration))


def initial_state(order: int = 2) -> np.ndarray:
    return paper_setup.initial_state(order)


def assert_logs_equal(a: RunLog, b: RunLog) -> None:
    for f in fields(RunLog):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == np.asarray(y).dtype, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert type(x) is type(y), f.name
            assert x == y, f.name


@pytest.mark.parametrize("order", [1, 2])
def test_save_load_roundtrip_is_exact(tmp_path: Path, order: int) -> None:
    # 0.5 s circle: the log holds SCALED cycles and rates < 1 too.
    result = simulate(controller(order, 0.5), initial_state(order), 0.3)
    assert (result.log.level == Level.SCALED).any()
    path = tmp_path / "run.npz"
    result.log.save(path)
    loaded = RunLog.load(path)
    assert_logs_equal(result.log, loaded)
    assert not np.isnan(loaded.command).any()


class Interrupt:
    """A progress callback that raises KeyboardInterrupt (Ctrl-C) after ``after`` cycles."""

    def __init__(self, after: int) -> None:
        self.after = after
        self.calls: list[tuple[int, int]] = []

    def __call__(self, done: int, total: int) -> None:
        self.calls.append((done, total))
        if done == self.after and len(self.calls) == 1:
            raise KeyboardInterrupt


def interrupted_run(after: int) -> RunResult:
    return simulate(
        controller(), initial_state(), 3.0, progress=Interrupt(after), progress_every=after
    )


def test_interrupted_run_keeps_its_cycles(tmp_path: Path) -> None:
    N = 250
    result = interrupted_run(N)
    log = result.log
    assert result.interrupted
    assert result.metrics["interrupted"] is True
    assert log.cycles_done == N
    assert log.command.shape == (N, 4)
    assert log.state.shape == (N + 1, 4, 2)
    assert log.time.shape == log.task_time.shape == (N + 1,)
    for name in ("level", "cycle_time", "build_time", "solve_time", "iterations", "solves"):
        assert getattr(log, name).shape == (N,), name
    assert np.isfinite(log.state).all()
    assert np.isfinite(log.command).all()
    assert np.isfinite(log.cycle_time).all()
    np.testing.assert_allclose(log.time, np.arange(N + 1) * T, rtol=0.0, atol=1e-15)
    # The metrics cover exactly the cycles run.
    assert result.metrics["cycles"] == N
    assert result.metrics["duration_s"] == pytest.approx(N * T)
    assert sum(result.metrics["levels"].values()) == N
    # The same cycles as an uninterrupted run of N cycles (the run is deterministic).
    full = simulate(controller(), initial_state(), N * T)
    assert not full.interrupted
    np.testing.assert_array_equal(log.state, full.log.state)
    np.testing.assert_array_equal(log.command, full.log.command)
    np.testing.assert_array_equal(log.level, full.log.level)
    assert result.metrics["task_error_max"] == full.metrics["task_error_max"]
    assert result.metrics["violation"] == full.metrics["violation"]
    # And it can be saved and read back.
    path = tmp_path / "interrupted.npz"
    log.save(path)
    assert_logs_equal(log, RunLog.load(path))


def test_interrupt_before_the_first_progress_call_keeps_every_cycle_run() -> None:
    """Interrupted at cycle 1: one cycle logged, metrics still computed."""
    result = interrupted_run(1)
    assert result.interrupted
    assert result.log.cycles_done == 1
    assert result.metrics["cycles"] == 1
    assert np.isfinite(result.log.command).all()


def test_cli_writes_the_log(tmp_path: Path) -> None:
    path = tmp_path / "logs" / "paper.npz"
    runner = CliRunner()
    outcome = runner.invoke(main, ["run", "paper-planar4", "--duration", "0.2", "--log", str(path)])
    assert outcome.exit_code == 0, outcome.output
    log = RunLog.load(path)
    assert log.cycles_done == 200
    assert log.command.shape == (200, 4)
    assert log.order == 2
    assert log.sample_time == T
    assert np.isfinite(log.state).all()
    # The same as the library's run of the same scenario.
    direct = simulate(controller(), initial_state(), 0.2)
    np.testing.assert_array_equal(log.state, direct.log.state)
    np.testing.assert_array_equal(log.level, direct.log.level)
