"""Run every benchmark, print the tables, write bench.json and the scaling plot."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import bench_cycle, bench_scaling, bench_solvers

MODES: dict[str, dict[str, Any]] = {
    # repeats of each closed-loop run, every how many cycles a QP is kept, scaling cycles
    "quick": {"repeats": 1, "keep_every": 100, "scaling_cycles": 40, "full_sweep": False},
    "default": {"repeats": 2, "keep_every": 30, "scaling_cycles": 150, "full_sweep": False},
    "full": {"repeats": 3, "keep_every": 5, "scaling_cycles": 500, "full_sweep": True},
}


def machine() -> dict[str, Any]:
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
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def us(value: float) -> str:
    return f"{1e6 * value:9.1f}"


def run(
    json_path: str | os.PathLike[str] = "bench.json",
    mode: str = "default",
    plot_path: str | os.PathLike[str] | None = None,
    echo=print,
) -> dict[str, Any]:
    settings = MODES[mode]
    started = time.perf_counter()
    cases = []
    echo(f"machine: {machine()}")
    echo(
        "\npaper-planar4, predictive, whole cycle [µs] (quietest of "
        f"{settings['repeats']} runs by median)"
    )
    echo(
        f"{'k':>2} {'median':>9} {'p99':>9} {'max':>9} {'first':>9} {'solve med':>9} "
        f"{'solve p99':>9} {'soft':>5}"
    )
    for order in (1, 2):
        runs = [
            bench_cycle.run_cycle(order, settings["keep_every"]) for _ in range(settings["repeats"])
        ]
        best = min(runs, key=lambda r: float(np.median(r.cycle_time)))
        cycle = bench_cycle.summary(best.cycle_time)
        cycle["first"] = float(best.cycle_time[0])
        solve = bench_cycle.summary(best.solve_time)
        echo(
            f"{order:>2} {us(cycle['median'])} {us(cycle['p99'])} {us(cycle['max'])} "
            f"{us(cycle['first'])} {us(solve['median'])} {us(solve['p99'])} "
            f"{int((best.levels > 0).sum()):>5}"
        )
        results = bench_solvers.solve_all(best.problems)
        case: dict[str, Any] = {
            "scenario": best.scenario,
            "order": order,
            "cycles": int(best.cycle_time.size),
            "non_nominal_cycles": int((best.levels > 0).sum()),
            "cycle_time_s": cycle,
            "solve_time_s": solve,
            "solver_comparison_qps": len(best.problems),
        }
        for name, result in results.items():
            if "times" not in result:
                case[f"{name}_solve_time_s"] = {"error": result["error"]}
                continue
            times = result["times"][np.isfinite(result["times"])]
            entry = bench_cycle.summary(times) if times.size else {}
            entry.update(
                failed=result["failed"], max_deviation_from_daqp=result["max_deviation_from_daqp"]
            )
            case[f"{name}_solve_time_s"] = entry
        case["ratio_daqp_to"] = bench_solvers.ratios(results)
        cases.append(case)
    echo(
        "\nthe same QPs (every "
        f"{settings['keep_every']}th cycle) by each backend: solve time [µs], ratio DAQP/backend"
    )
    echo(
        f"{'k':>2} {'backend':>8} {'median':>9} {'p99':>9} {'ratio med':>9} {'ratio p99':>9} "
        f"{'max |Δx|':>9} {'failed':>6}"
    )
    for case in cases:
        for name in bench_solvers.BACKENDS:
            entry = case.get(f"{name}_solve_time_s", {})
            if "median" not in entry:
                echo(f"{case['order']:>2} {name:>8} unavailable {entry.get('error', '')}")
                continue
            ratio = case["ratio_daqp_to"].get(name, {"median": 1.0, "p99": 1.0})
            echo(
                f"{case['order']:>2} {name:>8} {us(entry['median'])} {us(entry['p99'])} "
                f"{ratio['median']:9.3f} {ratio['p99']:9.3f} "
                f"{entry['max_deviation_from_daqp']:9.1e} {entry['failed']:>6}"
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
    json_path = Path(json_path)
    plot_path = Path(plot_path) if plot_path else json_path.with_name("bench_scaling.png")
    bench_scaling.plot(rows, str(plot_path))
    report = {
        "machine": machine(),
        "mode": mode,
        "cases": cases,
        "scaling": rows,
        "scaling_plot": str(plot_path),
        "wall_time_s": time.perf_counter() - started,
    }
    json_path.write_text(json.dumps(report, indent=2))
    echo(f"\nwrote {json_path} and {plot_path} in {report['wall_time_s']:.0f} s")
    return report
