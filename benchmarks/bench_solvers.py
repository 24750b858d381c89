"""The same QPs (saved during a run) solved by DAQP and by qpOASES, OSQP and ProxQP."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from predik.qp.problem import QuadraticProgram
from predik.qp.solvers import make_solver

BACKENDS = ("daqp", "qpoases", "osqp", "proxqp")
SETTINGS: dict[str, dict[str, Any]] = {"osqp": {"eps_abs": 1e-6, "eps_rel": 1e-6}}


def solve_all(problems: list[QuadraticProgram]) -> dict[str, dict[str, Any]]:
    """Solve the sequence with every backend in order (warm where the backend allows).

    Returns per backend the solve times [s] (NaN where it failed) and the largest difference
    of its solution from DAQP's.
    """
    out: dict[str, dict[str, Any]] = {}
    reference: list[np.ndarray | None] = []
    for name in BACKENDS:
        try:
            solver = make_solver(name, SETTINGS.get(name))
        except ImportError as error:
            out[name] = {"error": repr(error)}
            continue
        times = np.full(len(problems), np.nan)
        deviation = 0.0
        for i, problem in enumerate(problems):
            start = time.perf_counter()
            solution = solver.solve(problem)
            elapsed = time.perf_counter() - start
            if solution.x is None:
                continue
            times[i] = elapsed
            if name == "daqp":
                reference.append(solution.x)
            elif i < len(reference) and reference[i] is not None:
                deviation = max(deviation, float(np.abs(solution.x - reference[i]).max()))
        out[name] = {
            "times": times,
            "max_deviation_from_daqp": deviation,
            "failed": int(np.isnan(times).sum()),
        }
    return out


def ratios(results: dict[str, dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per QP, DAQP's time divided by each backend's; median and p99 of the ratio."""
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
            }
    return table
