"""The log of a closed-loop run: every state, input, flag and time, savable to ``.npz``."""

from __future__ import annotations

from dataclasses import dataclass, fields
from os import PathLike
from pathlib import Path

import numpy as np

from ..validation import FloatArray


@dataclass
class RunLog:
    """Arrays of a run with N cycles (states have N + 1 samples).

    Attributes:
        time: Sample instants [s], ``(N + 1,)``.
        state: Joint-major states ξ per sample, ``(N + 1, n, k)``.
        command: Applied inputs ``q^(k)``, ``(N, n)``.
        level: :class:`~predik.controllers.base.Level` of each cycle, ``(N,)``.
        cycle_time: Whole cycle (build + solve) [s], ``(N,)``.
        build_time: QP build and bookkeeping [s], ``(N,)``.
        solve_time: Time inside the solver [s], ``(N,)``.
        iterations: Solver iterations, ``(N,)``.
        solves: QP solves per cycle, ``(N,)``.
        time_scaling: Progress rate along the task, ``(N,)``.
        task_time: Time along the reference at each sample [s], ``(N + 1,)`` (equal to
            ``time`` unless the task was scaled).
        order: k.
        sample_time: T [s].
        cycles_done: Cycles actually run (less than N if interrupted).
        scenario: What the run was made on: the scenario's name, or what ``predik run`` was
            given (a built-in name or a TOML file's absolute path), so that ``predik view``
            can redraw it; ``""`` if unknown.
        controller: The controller's name (``""`` if unknown).
        prediction: Optional, ``simulate(record_prediction=True)``: the joint positions q̂ the
            cycle's accepted plan predicts at t + τ_1 … t + τ_p, ``(N, p, n)`` (NaN for
            cycles without one: faults, or controllers that do not predict); ``None``: not
            recorded.
        prediction_times: τ_1 … τ_p [s] of ``prediction``, ``(p,)``; ``None`` with it.
    """

    time: FloatArray
    state: FloatArray
    command: FloatArray
    level: np.ndarray
    cycle_time: FloatArray
    build_time: FloatArray
    solve_time: FloatArray
    iterations: np.ndarray
    solves: np.ndarray
    time_scaling: FloatArray
    task_time: FloatArray
    order: int
    sample_time: float
    cycles_done: int = 0
    scenario: str = ""
    controller: str = ""
    prediction: FloatArray | None = None
    prediction_times: FloatArray | None = None

    @staticmethod
    def nbytes_for(cycles: int, n_joints: int, order: int) -> int:
        """Bytes of the arrays :meth:`allocate` makes for ``cycles`` cycles."""
        per_sample = 8 * (2 + n_joints * order)  # time, task_time and state have N + 1 rows
        per_cycle = 8 * (n_joints + 4) + 1 + 4 + 2  # command, times, scaling; level, counts
        return (cycles + 1) * per_sample + cycles * per_cycle

    @classmethod
    def allocate(cls, cycles: int, n_joints: int, order: int, sample_time: float) -> RunLog:
        """Preallocate a log for ``cycles`` cycles (NaN until written)."""
        nan = np.nan
        return cls(
            time=np.arange(cycles + 1) * sample_time,
            state=np.full((cycles + 1, n_joints, order), nan),
            command=np.full((cycles, n_joints), nan),
            level=np.zeros(cycles, dtype=np.int8),
            cycle_time=np.full(cycles, nan),
            build_time=np.full(cycles, nan),
            solve_time=np.full(cycles, nan),
            iterations=np.zeros(cycles, dtype=np.int32),
            solves=np.zeros(cycles, dtype=np.int16),
            time_scaling=np.ones(cycles),
            task_time=np.arange(cycles + 1) * sample_time,
            order=order,
            sample_time=sample_time,
        )

    def trimmed(self) -> RunLog:
        """The part of the log that was run (all of it unless interrupted)."""
        N = self.cycles_done
        return RunLog(
            self.time[: N + 1],
            self.state[: N + 1],
            self.command[:N],
            self.level[:N],
            self.cycle_time[:N],
            self.build_time[:N],
            self.solve_time[:N],
            self.iterations[:N],
            self.solves[:N],
            self.time_scaling[:N],
            self.task_time[: N + 1],
            self.order,
            self.sample_time,
            N,
            self.scenario,
            self.controller,
            None if self.prediction is None else self.prediction[:N],
            self.prediction_times,
        )

    @property
    def positions(self) -> FloatArray:
        """Joint positions per sample, ``(N + 1, n)``."""
        return self.state[:, :, 0]

    def save(self, path: str | PathLike[str]) -> Path:
        """Write every field to a compressed ``.npz`` archive at exactly ``path``.

        Optional fields that are ``None`` are left out (:meth:`load` restores them as None).

        Returns:
            The path written (NumPy's own ``savez`` would append ``.npz`` to another suffix).
        """
        target = Path(path)
        with target.open("wb") as file:
            arrays = {f.name: getattr(self, f.name) for f in fields(self)}
            np.savez_compressed(file, **{k: v for k, v in arrays.items() if v is not None})
        return target

    @classmethod
    def load(cls, path: str | PathLike[str]) -> RunLog:
        """Read a log written by :meth:`save`.

        Fields the file lacks (a log of an older predik) take their defaults.
        """
        with np.load(path) as data:
            values = {f.name: data[f.name] for f in fields(cls) if f.name in data}
        values["order"] = int(values["order"])
        for name in ("scenario", "controller"):
            values[name] = str(values.get(name, ""))
        values["sample_time"] = float(values["sample_time"])
        values["cycles_done"] = int(values["cycles_done"])
        return cls(**values)
