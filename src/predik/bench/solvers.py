"""The same QPs (saved during a run) solved by DAQP and by qpOASES, OSQP and ProxQP.

Only the cycles that DAQP solved as ``"optimal"`` at the nominal level are compared: there the
hard QP is feasible and its solution is the controller's, so every backend gets the same hard
problem (soft flags cleared; the slack reformulation of :mod:`predik.qp.backends.soft` would
otherwise give another problem than DAQP's soft rows). The other cycles are counted as excluded.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..qp.problem import QuadraticProgram
from ..qp.solvers import make_solver
from ..validation import FloatArray

BACKENDS = ("daqp", "qpoases", "osqp", "proxqp")
"""The backends compared, DAQP (the reference) first."""

SETTINGS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-7, "eps_rel": 1e-7},
    "proxqp": {"eps_abs": 1e-12},
}
"""Tolerances at which each backend's x agrees with DAQP's to :data:`AGREEMENT` on these QPs
(ProxQP at its default 1e-9 residual tolerance is off by ~5e-5 in x; at 1e-12 by ~1e-7)."""

AGREEMENT = 1e-6
"""Largest accepted |x - x_daqp| (relative to max(1, |x_daqp|_inf))."""


def hard_problems(
    problems: list[QuadraticProgram], statuses: list[str]
) -> tuple[list[QuadraticProgram], int]:
    """The QPs whose cycle was solved ``"optimal"``, with no soft row; and the excluded count."""
    kept = []
    for problem, status in zip(problems, statuses, strict=True):
        if status != "optimal":
            continue
        hard = problem.copy()
        hard.soft[:] = False
        kept.append(hard)
    return kept, len(problems) - len(kept)


def solve_all(problems: list[QuadraticProgram]) -> dict[str, dict[str, Any]]:
    """Solve the sequence with every backend in order, each through one warm workspace.

    Returns per backend the solve times [s] (NaN where it failed) and, for the others, the
    per-QP largest difference from DAQP's solution relative to ``max(1, |x_daqp|_inf)``; a
    backend that is not installed gets ``{"error": ...}``.
    """
    out: dict[str, dict[str, Any]] = {}
    reference: list[FloatArray | None] = [None] * len(problems)
    for name in BACKENDS:
        try:
            solver = make_solver(name, SETTINGS.get(name)).workspace()
        except ImportError as error:
            out[name] = {"error": repr(error)}
            continue
        times = np.full(len(problems), np.nan)
        deviation = np.full(len(problems), np.nan)
        for i, problem in enumerate(problems):
            start = time.perf_counter()
            solution = solver.solve(problem)
            elapsed = time.perf_counter() - start
            if solution.x is None:
                continue
            times[i] = elapsed
            ref = reference[i]
            if name == "daqp":
                reference[i] = solution.x
            elif ref is not None:
                scale = max(1.0, float(np.abs(ref).max()))
                deviation[i] = float(np.abs(solution.x - ref).max()) / scale
        out[name] = {"times": times, "deviation": deviation, "failed": int(np.isnan(times).sum())}
    return out


def ratios(results: dict[str, dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per QP, DAQP's time divided by each backend's; median and p99 of the ratio.

    A ratio below 1 means DAQP (our LDP form, warm-started) is faster.
    """
    ours = results["daqp"]["times"]
    table: dict[str, dict[str, float]] = {}
    for name in BACKENDS[1:]:
        if "times" not in results.get(name, {}):
            continue
        ratio = ours / results[name]["times"]
        ratio = ratio[np.isfinite(ratio)]
        if ratio.size:
            table[name] = {
                "median": float(np.median(ratio)),
                "p99": float(np.percentile(ratio, 99)),
                "compared": int(ratio.size),
            }
    return table


def agreement(results: dict[str, dict[str, Any]]) -> dict[str, dict[str, float | int]]:
    """Per backend: QPs within :data:`AGREEMENT` of DAQP, QPs compared, largest deviation."""
    table: dict[str, dict[str, float | int]] = {}
    for name in BACKENDS[1:]:
        deviation = results.get(name, {}).get("deviation")
        if deviation is None:
            continue
        finite = deviation[np.isfinite(deviation)]
        table[name] = {
            "within_tolerance": int((finite <= AGREEMENT).sum()),
            "compared": int(finite.size),
            "max_deviation": float(finite.max()) if finite.size else float("nan"),
            "tolerance": AGREEMENT,
        }
    return table
