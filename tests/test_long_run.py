"""60 s of simulated time at 1 kHz (60,000 cycles): flat memory and a complete log.

The task repeats the paper's circle 20 times in 60 s (trapezoidal law, 0.5 s acceleration
phase, cruise 2.11 m/s, a little slower than the paper's 2.51 m/s), k = 2. ``tracemalloc``
traces every Python allocation; simulate's progress callback samples it every 5 s of simulated
time. The log is preallocated before the first cycle, so after the first 5 s nothing should be
allocated for good: the traced memory may grow by at most ``GROWTH_BOUND`` from 5 s to 60 s
(0.4 bytes per cycle; a leak of one small array per cycle would add > 5 MB). About 80 s of
wall time on a loaded 2-core machine (1.3 ms per cycle with tracemalloc on).
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import paper_setup
from predik import (
    Level,
    simulate,
)

DURATION = 60.0  # [s]
T = 1e-3  # [s]
CYCLES = 60_000
EVERY = 5_000  # cycles between memory samples (5 s)
GROWTH_BOUND = 25_000  # [bytes], traced memory from 5 s to 60 s
TASK_TOLERANCE = 1e-4  # [m]; measured 5e-8 over the first 10 s
STATE_TOLERANCE = 1e-6  # DAQP primal tolerance on the hard rows


@pytest.mark.slow
def test_sixty_seconds_flat_memory_complete_log() -> None:
    task = paper_setup.circle_task(DURATION, turns=20, acceleration_time=0.5)
    controller = paper_setup.controller(2, task)
    xi0 = paper_setup.initial_state(2)
    samples: dict[int, tuple[int, int]] = {}

    def sample_memory(done: int, total: int) -> None:
        if done % EVERY == 0:
            samples[done] = tracemalloc.get_traced_memory()  # (current, peak since last reset)
            tracemalloc.reset_peak()

    tracemalloc.start()
    try:
        result = simulate(controller, xi0, DURATION, progress=sample_memory, progress_every=EVERY)
    finally:
        tracemalloc.stop()

    # Memory: flat after the first 5 s.
    assert sorted(samples) == list(range(EVERY, CYCLES + 1, EVERY))
    current_5s, peak_5s = samples[EVERY]
    currents = np.array([samples[d][0] for d in sorted(samples)])
    peaks = np.array([samples[d][1] for d in sorted(samples)[1:]])
    assert currents.max() - current_5s < GROWTH_BOUND
    assert peaks.max() - peak_5s < GROWTH_BOUND

    # Log: complete and consistent.
    log = result.log
    assert not result.interrupted
    assert log.cycles_done == CYCLES
    assert log.command.shape == (CYCLES, 4)
    assert log.state.shape == (CYCLES + 1, 4, 2)
    for name in ("level", "cycle_time", "build_time", "solve_time", "iterations", "solves"):
        assert getattr(log, name).shape == (CYCLES,), name
    for name in ("state", "command", "cycle_time", "build_time", "solve_time", "task_time"):
        assert np.isfinite(getattr(log, name)).all(), name
    np.testing.assert_allclose(log.time, np.arange(CYCLES + 1) * T, rtol=0.0, atol=1e-12)
    assert (np.diff(log.task_time) > 0.0).all()
    assert (log.solves >= 1).all()
    assert (log.cycle_time >= log.solve_time).all()
    # The state log is the plant driven by the logged commands (exact zero-order hold).
    q, qd, u = log.state[:, :, 0], log.state[:, :, 1], log.command
    np.testing.assert_allclose(qd[1:], qd[:-1] + T * u, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(q[1:], q[:-1] + T * qd[:-1] + 0.5 * T**2 * u, rtol=0.0, atol=1e-9)

    # And the controller did its job over the whole minute.
    metrics = result.metrics
    assert metrics["cycles"] == CYCLES
    assert metrics["levels"]["fault"] == 0
    assert np.isin(log.level, [Level.NOMINAL, Level.SOFT_TAIL]).all()
    assert metrics["task_error_max"] < TASK_TOLERANCE
    assert metrics["violation"]["position"] <= STATE_TOLERANCE
    assert metrics["violation"]["velocity"] <= STATE_TOLERANCE
    assert metrics["violation"]["acceleration"] == 0.0
