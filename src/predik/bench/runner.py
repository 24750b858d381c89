"""Run every benchmark, print the tables, write bench.json and the scaling plot.

``predik bench`` and ``python -m predik.bench`` (or ``python -m benchmarks`` in a checkout) call
:func:`run`.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import compiled as _compiled
from ..exceptions import InvalidInputError, ScenarioError
from . import cycle as bench_cycle
from . import ladder as bench_ladder
from . import scaling as bench_scaling
from . import solvers as bench_solvers

MODES: dict[str, dict[str, Any]] = {
    "quick": {"repeats": 1, "keep_every": 100, "scaling_cycles": 40, "full_sweep": False},
    "default": {"repeats": 2, "keep_every": 10, "scaling_cycles": 150, "full_sweep": False},
    "full": {"repeats": 3, "keep_every": 3, "scaling_cycles": 500, "full_sweep": True},
}
"""Per mode: repeats of each closed-loop run (the quietest is reported), every how many
cycles a QP is kept for the solver comparison, cycles per scaling case, the full sweep."""

PLANAR = "paper-planar4"
PANDA = "panda-circle"
OBSTACLE_SCENARIOS = ("planar4-obstacle", "panda-obstacle")
"""The built-ins whose cycle is timed with and without its distance rows."""


def machine() -> dict[str, Any]:
    """CPU model, cores, affinity, BLAS threads, Python and NumPy versions."""
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        model = next(
            (
                line.split(":", 1)[1].strip()
                for line in lscpu.splitlines()
                if line.startswith("Model name")
            ),
            platform.processor(),
        )
    except OSError:
        model = platform.processor()
    affinity = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "affinity": affinity,
        "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": _compiled.numba_version(),
    }


def load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (``None`` where unavailable)."""
    return [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None


def us(value: float) -> str:
    """A time [s] in µs, 9 characters wide."""
    return f"{1e6 * value:9.1f}"


def quietest(runs: list[bench_cycle.CycleRun]) -> bench_cycle.CycleRun:
    """The run of smallest median cycle time."""
    return min(runs, key=lambda r: float(np.median(r.cycle_time)))


def timing_entry(run: bench_cycle.CycleRun) -> tuple[dict[str, float], dict[str, float]]:
    """Summaries of the cycle times (with the first) and of the solve times [s]."""
    cycle = bench_cycle.summary(run.cycle_time)
    cycle["first"] = float(run.cycle_time[0])
    return cycle, bench_cycle.summary(run.solve_time)


def ladder_cases(repeats: int, echo: Callable[[str], Any]) -> list[dict[str, Any]]:
    """The fallback levels' cycles (:mod:`~predik.bench.ladder`), printed; one row per level.

    Each case runs ``repeats`` times, the cases alternating; per case the run of smallest
    total time is reported. Without the ``[robots]`` extra: a message and no rows.
    """
    echo(
        f"\nfallback levels on a 7-joint arm (Franka Panda, {', '.join(bench_ladder.CASES)}; "
        f"predik.bench.ladder): whole cycle [µs], quietest of {repeats} runs"
    )
    try:
        runs: dict[str, list[bench_ladder.LevelRun]] = {case: [] for case in bench_ladder.CASES}
        for _ in range(repeats):
            for case in bench_ladder.CASES:
                runs[case].append(bench_ladder.run_cycles(case))
    except (ImportError, InvalidInputError) as error:  # without the [robots] extra
        echo(f"skipped ({error!r})")
        return []
    echo(
        f"{'case':>19} {'vars':>4} {'level':>13} {'cycles':>6} {'median':>9} {'p99':>9} "
        f"{'max':>9} {'solves':>6}"
    )
    rows = []
    for case, case_runs in runs.items():
        best = min(case_runs, key=lambda r: float(r.cycle_time.sum()))
        for row in bench_ladder.level_table(best):
            times = row["cycle_time_s"]
            echo(
                f"{case:>19} {row['variables']:>4} {row['level']:>13} {row['cycles']:>6} "
                f"{us(times['median'])} {us(times['p99'])} {us(times['max'])} "
                f"{row['solves_median']:>6.0f}"
            )
            rows.append(row)
    return rows


def obstacle_cases(
    repeats: int,
    report: Callable[[bench_cycle.CycleRun], dict[str, Any]],
    echo: Callable[[str], Any],
) -> list[dict[str, Any]]:
    """The predictive cycle with distance rows against the same controller without them.

    On each of :data:`OBSTACLE_SCENARIOS` (k = 2) the two alternate, so that both see the same
    load; the ratio of their medians and p99 is the price of the rows, and the ratio of the
    median of the cycles that ask the scene (``asking_median``: those near an obstacle; of the
    run where it is smallest) to the median without rows its price where it is paid. A third
    run, alternating with them, writes the rows by the NumPy code (``compiled_kernels``
    False), the reference of :mod:`predik.compiled`. Without the ``[robots]`` extra the
    Panda's case is skipped with a message.
    """
    cases: list[dict[str, Any]] = []
    for scenario in OBSTACLE_SCENARIOS:
        try:
            with_rows, without, plain = [], [], []
            for _ in range(repeats):
                with_rows.append(bench_cycle.run_cycle(2, 0, scenario))
                without.append(
                    bench_cycle.run_cycle(2, 0, scenario, "predictive-ignoring-obstacles")
                )
                plain.append(bench_cycle.run_cycle(2, 0, scenario, compiled=False))
        except (ImportError, InvalidInputError, ScenarioError) as error:  # no [robots] extra
            echo(f"{scenario}: skipped ({error!r})")
            continue
        ignoring = report(quietest(without))
        compared = []
        for runs in (with_rows, plain):
            best = quietest(runs)
            avoiding = report(best)
            avoiding["compiled_kernels"] = best.compiled
            ratio = {
                key: avoiding["cycle_time_s"][key] / ignoring["cycle_time_s"][key]
                for key in ("median", "p99")
            }
            # The cycles that ask the scene are the ones near an obstacle: their median is
            # the price of the rows there, which the whole run's median dilutes. They come in
            # one stretch of the run, which a burst of the host's noise can cover: their
            # quietest run is taken, as the quietest run is for the whole.
            near = min(
                (run.cycle_time[run.asked] for run in runs if run.asked is not None),
                key=lambda times: float(np.median(times)),
            )
            ratio["asking_median"] = float(np.median(near)) / ignoring["cycle_time_s"]["median"]
            avoiding["ratio_to_ignoring_obstacles"] = ratio
            avoiding["asking_cycles"] = {"count": int(near.size), **bench_cycle.summary(near)}
            compared.append(avoiding)
            path = "compiled kernels" if avoiding["compiled_kernels"] else "NumPy rows"
            echo(
                f"{scenario} k = 2 ({path}): with distance rows / without, whole cycle = "
                f"{ratio['median']:.2f} (medians), {ratio['p99']:.2f} (p99); the {near.size} "
                f"cycles that ask the scene: {ratio['asking_median']:.2f} (their median)"
            )
        cases += [compared[0], ignoring, compared[1]]
    return cases


def solver_case(run: bench_cycle.CycleRun) -> dict[str, Any]:
    """The solver comparison on the hard QPs of the cycles DAQP solved "optimal"."""
    problems, excluded = bench_solvers.hard_problems(run.problems, run.problem_statuses)
    results = bench_solvers.solve_all(problems)
    case: dict[str, Any] = {
        "solver_comparison": {
            "kept_qps": len(run.problems),
            "compared_qps": len(problems),
            "excluded_not_optimal": excluded,
            "agreement": bench_solvers.agreement(results),
            "ratio_daqp_to": bench_solvers.ratios(results),
        }
    }
    for name, result in results.items():
        if "times" not in result:
            case[f"{name}_solve_time_s"] = {"error": result["error"]}
            continue
        times = result["times"][np.isfinite(result["times"])]
        entry: dict[str, Any] = bench_cycle.summary(times) if times.size else {}
        entry["failed"] = result["failed"]
        case[f"{name}_solve_time_s"] = entry
    return case


def run(
    json_path: str | os.PathLike[str] = "bench.json",
    mode: str = "default",
    plot_path: str | os.PathLike[str] | None = None,
    echo: Callable[[str], Any] = print,
) -> dict[str, Any]:
    """Run every benchmark of ``mode``, print the tables through ``echo``, write the files.

    Args:
        json_path: Where ``bench.json`` goes.
        mode: A key of :data:`MODES` (``quick``, ``default``, ``full``).
        plot_path: Where the scaling plot goes; default ``bench_scaling.png`` next to
            ``json_path``.
        echo: Prints one line.

    Returns:
        What was written to ``json_path``.

    panda-circle (and pink) are skipped, with a message, without the ``[robots]`` extra.
    """
    settings = MODES[mode]
    started = time.perf_counter()
    load_start = load_average()
    cases: list[dict[str, Any]] = []
    echo(f"machine: {machine()}")
    echo(f"load average (1, 5, 15 min) at start: {load_start}")
    echo(
        f"\nwhole control cycle [µs] (quietest of {settings['repeats']} runs by median; "
        "soft = cycles not solved at the nominal level)"
    )
    header = (
        f"{'scenario':>14} {'controller':>10} {'k':>2} {'tail':>6} {'median':>9} {'p99':>9} "
        f"{'max':>9} {'first':>9} {'solve med':>9} {'solve p99':>9} {'soft':>5}"
    )
    echo(header)

    def report(run: bench_cycle.CycleRun) -> dict[str, Any]:
        cycle, solve = timing_entry(run)
        echo(
            f"{run.scenario:>14} {run.controller:>10} {run.order:>2} {run.tail or '—':>6} "
            f"{us(cycle['median'])} {us(cycle['p99'])} {us(cycle['max'])} {us(cycle['first'])} "
            f"{us(solve['median'])} {us(solve['p99'])} {int((run.levels > 0).sum()):>5}"
        )
        return {
            "scenario": run.scenario,
            "controller": run.controller,
            "order": run.order,
            "tail": run.tail,
            "cycles": int(run.cycle_time.size),
            "non_nominal_cycles": int((run.levels > 0).sum()),
            "cycle_time_s": cycle,
            "solve_time_s": solve,
        }

    keep = settings["keep_every"]
    best = quietest([bench_cycle.run_cycle(1, keep) for _ in range(settings["repeats"])])
    case = report(best)
    case.update(solver_case(best))
    cases.append(case)
    # k = 2 with the scenario's zero tail and with the viable tail, alternating so that both
    # see the same load: the ratio of their medians is the price of the viable tail's rows.
    zero_runs, viable_runs = [], []
    for _ in range(settings["repeats"]):
        zero_runs.append(bench_cycle.run_cycle(2, keep, tail="zero"))
        viable_runs.append(bench_cycle.run_cycle(2, keep, tail="viable"))
    for runs in (zero_runs, viable_runs):
        best = quietest(runs)
        case = report(best)
        case.update(solver_case(best))
        cases.append(case)
    zero, viable = cases[-2]["cycle_time_s"], cases[-1]["cycle_time_s"]
    ratio = {key: viable[key] / zero[key] for key in ("median", "p99")}
    cases[-1]["ratio_to_zero_tail"] = ratio
    echo(
        f"{PLANAR} k = 2: viable tail / zero tail, whole cycle = {ratio['median']:.2f} (medians), "
        f"{ratio['p99']:.2f} (p99)"
    )
    try:
        # predictive and pink alternate, so that both see the same load.
        predictive_runs, pink_runs = [], []
        for _ in range(settings["repeats"]):
            predictive_runs.append(bench_cycle.run_cycle(2, 5 * keep, PANDA))
            pink_runs.append(bench_cycle.run_cycle(1, 0, PANDA, "pink"))
    except (ImportError, KeyError, InvalidInputError) as error:  # Pinocchio / pink not installed
        echo(f"{PANDA}: skipped ({error!r})")
    else:
        best = quietest(predictive_runs)
        case = report(best)
        case.update(solver_case(best))
        cases.append(case)
        pink = report(quietest(pink_runs))
        ratio = case["cycle_time_s"]["median"] / pink["cycle_time_s"]["median"]
        case["ratio_to_pink_median"] = ratio
        cases.append(pink)
        echo(f"{PANDA}: predictive whole cycle / pink single step (medians) = {ratio:.2f}")
    cases += obstacle_cases(settings["repeats"], report, echo)
    fallback_levels = ladder_cases(settings["repeats"], echo)
    echo(
        "\nthe same hard QPs (every kept cycle that DAQP solved 'optimal'; soft-tail cycles "
        "excluded) by each backend: solve time [µs], per-QP ratio DAQP/backend, agreement"
    )
    echo(
        f"{'scenario':>14} {'k':>2} {'tail':>6} {'backend':>8} {'median':>9} {'p99':>9} "
        f"{'ratio med':>9} {'ratio p99':>9} {'max |Δx|':>9} {'agree':>9} {'excl':>5}"
    )
    for case in cases:
        if "solver_comparison" not in case:
            continue
        comparison = case["solver_comparison"]
        for name in bench_solvers.BACKENDS:
            entry = case.get(f"{name}_solve_time_s", {})
            tail = case["tail"] or "—"
            prefix = f"{case['scenario']:>14} {case['order']:>2} {tail:>6} {name:>8}"
            if "median" not in entry:
                echo(f"{prefix} unavailable {entry.get('error', '')}")
                continue
            ratio = comparison["ratio_daqp_to"].get(name, {"median": 1.0, "p99": 1.0})
            agree = comparison["agreement"].get(name)
            shown = (
                f"{agree['max_deviation']:9.1e} "
                f"{agree['within_tolerance']:>4}/{agree['compared']:<4}"
                if agree
                else f"{'—':>9} {'—':>9}"
            )
            echo(
                f"{prefix} {us(entry['median'])} {us(entry['p99'])} {ratio['median']:9.3f} "
                f"{ratio['p99']:9.3f} {shown} {comparison['excluded_not_optimal']:>5}"
            )
    echo(
        f"\nscaling ({settings['scaling_cycles']} cycles each, TimeGrid.geometric over 0.705 s, "
        "control horizon max(p_h/20, c T)) [µs]"
    )
    rows = bench_scaling.sweep(settings["scaling_cycles"], settings["full_sweep"])
    echo(
        f"{'k':>2} {'n':>3} {'c':>3} {'p':>4} {'vars':>5} {'rows':>5} {'cycle':>9} {'p99':>9} "
        f"{'solve':>9} {'build':>9}"
    )
    for r in rows:
        echo(
            f"{r['order']:>2} {r['joints']:>3} {r['control']:>3} {r['prediction']:>4} "
            f"{r['variables']:>5} {r['rows']:>5} {us(r['cycle_median_s'])} {us(r['cycle_p99_s'])} "
            f"{us(r['solve_median_s'])} {us(r['build_median_s'])}"
        )
    json_file = Path(json_path)
    plot_file = Path(plot_path) if plot_path else json_file.with_name("bench_scaling.png")
    bench_scaling.plot(rows, plot_file)
    report_data = {
        "machine": machine(),
        "load_average_start": load_start,
        "load_average_end": load_average(),
        "mode": mode,
        "cases": cases,
        "fallback_levels": fallback_levels,
        "scaling": rows,
        "scaling_plot": str(plot_file),
        "wall_time_s": time.perf_counter() - started,
    }
    json_file.write_text(json.dumps(report_data, indent=2))
    echo(f"load average (1, 5, 15 min) at end: {report_data['load_average_end']}")
    echo(f"\nwrote {json_file} and {plot_file} in {report_data['wall_time_s']:.0f} s")
    return report_data
