"""The paced loop on this machine: deadline misses and command latency at the sample rate.

``python -m predik.bench.realtime [--duration S] [--json PATH] [SCENARIO:KIND:ORDER …]`` runs
each case paced on the wall clock (``simulate(realtime=True)``, what ``predik run --realtime``
does) and prints, per case, the deadline misses and the latency from a period's start to its
command (median, p99, max), with the machine. The default cases are the paper's arm at k = 2
and the Panda's circle at k = 2 and k = 3, 10 s each at 1 kHz.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from importlib.util import find_spec
from pathlib import Path
from typing import Any

from ..exceptions import InvalidInputError
from ..scenarios.builtin import get_builtin
from ..simulation.loop import simulate
from .runner import machine

DEFAULT_CASES = (
    "paper-planar4:predictive:2",
    "panda-circle:predictive:2",
    "panda-circle:predictive:3",
)
"""SCENARIO:KIND:ORDER of the default cases (the Panda's need the [robots] extra)."""


def parse_case(text: str) -> tuple[str, str, int]:
    """``"panda-circle:predictive:3"`` → ``("panda-circle", "predictive", 3)``."""
    parts = text.split(":")
    if len(parts) != 3 or parts[2] not in {"1", "2", "3"}:
        raise InvalidInputError(
            f"a case is SCENARIO:KIND:ORDER with ORDER 1, 2 or 3, e.g. "
            f"'panda-circle:predictive:3'; got {text!r}"
        )
    return parts[0], parts[1], int(parts[2])


def run_case(scenario_name: str, kind: str, order: int, duration: float) -> dict[str, Any]:
    """One paced run of ``duration`` seconds: its realtime metrics, cycle time and fallbacks."""
    scenario = get_builtin(scenario_name)
    controller = scenario.make_controller(kind, order)
    result = simulate(
        controller,
        scenario.initial_state(order),
        duration,  # beyond the task's end the controller holds its last point
        scenario=scenario.name,
        realtime=True,
    )
    m = result.metrics
    return {
        "scenario": scenario_name,
        "controller": kind,
        "order": order,
        "cycles": m["cycles"],
        "sample_time_s": controller.sample_time,
        "realtime": m["realtime"],
        "cycle_time_s": m["cycle_time_s"],
        "fallback_cycles": m["fallback_cycles"],
    }


def main(argv: Sequence[str] | None = None) -> None:
    """Run the cases, print one line each, write ``--json``."""
    parser = argparse.ArgumentParser(prog="python -m predik.bench.realtime", description=__doc__)
    parser.add_argument("cases", nargs="*", default=list(DEFAULT_CASES), help="SCENARIO:KIND:ORDER")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per case")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    args = parser.parse_args(argv)
    results = []
    print(f"machine: {machine()}")
    for text in args.cases:
        name, kind, order = parse_case(text)
        if name.startswith(("panda", "ur5")) and find_spec("pinocchio") is None:
            print(f"{text}: skipped (needs the [robots] extra)")
            continue
        case = run_case(name, kind, order, args.duration)
        stats, latency = case["realtime"], case["realtime"]["latency_s"]
        print(
            f"{text}: {stats['deadline_misses']} deadline misses in {case['cycles']} cycles "
            f"({100 * stats['deadline_misses'] / case['cycles']:.2f} %); latency median "
            f"{1e6 * latency['median']:.0f} µs, p99 {1e6 * latency['p99']:.0f} µs, max "
            f"{1e6 * latency['max']:.0f} µs; cycle median "
            f"{1e6 * case['cycle_time_s']['median']:.0f} µs",
            flush=True,
        )
        results.append(case)
    if args.json is not None:
        args.json.write_text(json.dumps({"machine": machine(), "cases": results}, indent=2))


if __name__ == "__main__":
    main()
