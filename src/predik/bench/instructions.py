"""Instructions per predictive cycle, counted by callgrind: a measure that does not drift.

``python -m predik.bench.instructions [--order K] [--scenario NAME]`` (or
``python -m benchmarks.instructions`` in a checkout) runs the closed loop of the
scenario under ``valgrind --tool=callgrind`` twice, for 0.1 s and for 0.6 s of the task, and
prints the difference of the two instruction counts divided by the extra cycles (imports,
set-up and the metrics cancel out). With ``PYTHONHASHSEED=0`` (set here) the count repeats to
the instruction, so two commits can be compared on a noisy machine. About a minute per order.

``--ladder CASE`` counts the cycles of each fallback level instead, for a case of
:mod:`predik.bench.ladder`: a plain run finds each level's longest stretch of cycles
(:func:`~predik.bench.ladder.streaks`), and the difference of two runs under callgrind, to the
start and to the end of a window inside it, divided by its cycles, is that level's count.
Several minutes per case.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence

from .ladder import CASES

_RUN = (
    "import sys\n"
    "from predik.scenarios.builtin import get_builtin\n"
    "from predik.simulation import simulate\n"
    "scenario = get_builtin(sys.argv[1])\n"
    "controller = scenario.make_controller('predictive', int(sys.argv[2]))\n"
    "simulate(controller, scenario.initial_state(controller.order), duration=float(sys.argv[3]))\n"
)


_RUN_LADDER = (
    "import sys\n"
    "from predik.bench.ladder import run_cycles\n"
    "run_cycles(sys.argv[1], int(sys.argv[2]))\n"
)


def instructions(scenario: str, order: int, duration: float) -> int:
    """Instructions of one closed-loop run of ``duration`` seconds under callgrind."""
    return _callgrind([_RUN, scenario, str(order), str(duration)])


def ladder_instructions(case: str, cycles: int) -> int:
    """Instructions of the first ``cycles`` cycles of a ladder case, under callgrind."""
    return _callgrind([_RUN_LADDER, case, str(cycles)])


def ladder_counts(
    case: str, levels: Sequence[str] | None = None
) -> dict[str, tuple[int, int, float]]:
    """Per fallback level of ``case``: its window ``[start, stop)`` and instructions per cycle.

    Args:
        case: A case of :mod:`predik.bench.ladder`.
        levels: The levels to count (lower-case names); default every level with a window.
    """
    from .ladder import run_cycles, streaks

    windows = streaks(run_cycles(case).levels)
    if levels is not None:
        windows = {level: window for level, window in windows.items() if level in levels}
    ends = sorted({cycle for window in windows.values() for cycle in window})
    counts = {cycles: ladder_instructions(case, cycles) for cycles in ends}
    return {level: (a, b, (counts[b] - counts[a]) / (b - a)) for level, (a, b) in windows.items()}


def _callgrind(arguments: list[str]) -> int:
    """Instructions of ``python -c ARGUMENTS...`` under callgrind."""
    env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
    command = [
        "valgrind",
        "--tool=callgrind",
        "--callgrind-out-file=/dev/null",
        sys.executable,
        "-c",
        *arguments,
    ]
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=True)
    match = re.search(r"Collected : (\d+)", done.stderr)
    if match is None:
        raise RuntimeError(f"callgrind printed no instruction count:\n{done.stderr[-2000:]}")
    return int(match.group(1))


def main(argv: Sequence[str] | None = None) -> None:
    """Print the instructions per cycle of ``--scenario`` at ``--order``.

    Exits with a message when valgrind is not installed.
    """
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--order", type=int, default=1)
    parser.add_argument("--scenario", default="paper-planar4")
    parser.add_argument(
        "--ladder",
        choices=CASES,
        help="count each fallback level's cycles of a case of predik.bench.ladder instead",
    )
    parser.add_argument(
        "--levels",
        nargs="+",
        metavar="LEVEL",
        help="with --ladder: only these levels (e.g. scaled soft_state task_relaxed)",
    )
    args = parser.parse_args(argv)
    if shutil.which("valgrind") is None:
        sys.exit("valgrind is not installed (Debian: apt install valgrind)")
    if args.ladder is not None:
        for level, (a, b, per_cycle) in ladder_counts(args.ladder, args.levels).items():
            print(
                f"{args.ladder} {level} (cycles {a}-{b}): {per_cycle:,.0f} instructions per cycle"
            )
        return
    from ..scenarios.builtin import get_builtin

    short, long = 0.1, 0.6
    cycles = round((long - short) / get_builtin(args.scenario).sample_time)
    counts = [instructions(args.scenario, args.order, d) for d in (short, long)]
    per_cycle = (counts[1] - counts[0]) / cycles
    print(f"{args.scenario} k = {args.order}: {per_cycle:,.0f} instructions per cycle")


if __name__ == "__main__":
    main()
