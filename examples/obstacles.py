"""Obstacles (issue 15): the built-ins with obstacles compared, every controller side by side.

Usage: python examples/obstacles.py [OUT_DIR] [--duration SECONDS] [--only NAME ...]

Runs ``predik compare`` on ``planar4-obstacle`` (a disc in the way of link 2),
``planar4-crossing`` (a disc standing on the path, then leaving: the task must wait) and
``panda-obstacle`` (a ball in the way of the Panda's forearm; needs the [robots] extra, and the
peers pink and mink where installed). Each comparison's files go to OUT_DIR/<scenario>/
(metrics.md, the figures, clearance.png); OUT_DIR/obstacles.md gathers one table: per run the
clearance (smallest distance of any checked pair over every sample) against the margin, the
task error, the largest bound excess, the peaks of q̇ and q̈, the fallback cycles and the cycle
time (default OUT_DIR: obstacles).

``--duration`` cuts every run short (for a quick check; the numbers are then not the task's).
Cycle times are of one run on this machine: compare them within one table only.
"""

from __future__ import annotations

import argparse
from importlib.util import find_spec
from pathlib import Path

import predik
from predik.comparison import run_comparison, write_comparison
from predik.simulation.metrics import RunMetrics

SCENARIOS = ("planar4-obstacle", "planar4-crossing", "panda-obstacle")


def row(m: RunMetrics) -> str:
    """One Markdown row of the table."""
    levels = ", ".join(f"{name} {count}" for name, count in m["levels"].items() if count)
    excess = max(m["violation"].values())
    cycle = m["cycle_time_s"]
    return (
        f"| {m['scenario']} | {m['controller']} | {m['order']} "
        f"| {m.get('clearance_min', float('nan')):.4f} | {m['task_error_max']:.2g} "
        f"| {m['task_progress']:.0%}, {m['time_scaling']['final_delay_s']:.2f} s late "
        f"| {excess:.2g} | {m['peak']['velocity']:.3g} | {m['peak']['acceleration']:.3g} "
        f"| {levels} "
        f"| {cycle['median'] * 1e6:.0f} / {cycle['p99'] * 1e6:.0f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="obstacles")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--only", nargs="*", default=list(SCENARIOS), choices=SCENARIOS)
    args = parser.parse_args()
    out = Path(args.out)
    lines = [
        "| scenario | controller | k | clearance min [m] | task error max [m] | task done "
        "| bound excess | peak abs q̇ | peak abs q̈ | cycles by level | cycle median / p99 [µs] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in args.only:
        if name.startswith("panda") and find_spec("pinocchio") is None:
            print(f"{name}: skipped (needs the [robots] extra)")
            continue
        scenario = predik.get_builtin(name)
        comparison = run_comparison(scenario, duration=args.duration)
        write_comparison(comparison, out / name)
        for failure in comparison.failed:
            print(
                f"{name}: {failure['controller']} k={failure['order']} could not run: "
                f"{failure['error']}"
            )
        margin = scenario.collision.margin if scenario.collision is not None else 0.0
        print(f"\n{name} (margin {margin} m)")
        for m in comparison.metrics:
            lines.append(row(m))
            print(lines[-1])
    caption = (
        "\nClearance: the smallest distance between any checked pair over every sample "
        "(negative: overlap). Bound excess: the largest excess over any joint bound the run "
        "has (jerk included where the robot has a jerk bound). Task done: the path's fraction "
        "at the end of the run and the task clock's delay.\n"
    )
    out.mkdir(parents=True, exist_ok=True)
    (out / "obstacles.md").write_text("\n".join(lines) + "\n" + caption, encoding="utf-8")
    print(f"\nwrote {out / 'obstacles.md'}")


if __name__ == "__main__":
    main()
