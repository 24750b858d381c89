"""Instructions per predictive cycle, counted by callgrind: a measure that does not drift.

``python -m predik.bench.instructions [--order K] [--scenario NAME]`` (or
``python -m benchmarks.instructions`` in a checkout) runs the closed loop of the
scenario under ``valgrind --tool=callgrind`` twice, for 0.1 s and for 0.6 s of the task, and
prints the difference of the two instruction counts divided by the extra cycles (imports,
set-up and the metrics cancel out). With ``PYTHONHASHSEED=0`` (set here) the count repeats to
the instruction, so two commits can be compared on a noisy machine. About a minute per order.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence

_RUN = (
    "import sys\n"
    "from predik.scenarios.builtin import get_builtin\n"
    "from predik.simulation import simulate\n"
    "scenario = get_builtin(sys.argv[1])\n"
    "controller = scenario.make_controller('predictive', int(sys.argv[2]))\n"
    "simulate(controller, scenario.initial_state(controller.order), duration=float(sys.argv[3]))\n"
)


def instructions(scenario: str, order: int, duration: float) -> int:
    """Instructions of one closed-loop run of ``duration`` seconds under callgrind."""
    env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
    command = [
        "valgrind",
        "--tool=callgrind",
        "--callgrind-out-file=/dev/null",
        sys.executable,
        "-c",
        _RUN,
        scenario,
        str(order),
        str(duration),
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
    args = parser.parse_args(argv)
    if shutil.which("valgrind") is None:
        sys.exit("valgrind is not installed (Debian: apt install valgrind)")
    from ..scenarios.builtin import get_builtin

    short, long = 0.1, 0.6
    cycles = round((long - short) / get_builtin(args.scenario).sample_time)
    counts = [instructions(args.scenario, args.order, d) for d in (short, long)]
    per_cycle = (counts[1] - counts[0]) / cycles
    print(f"{args.scenario} k = {args.order}: {per_cycle:,.0f} instructions per cycle")


if __name__ == "__main__":
    main()
