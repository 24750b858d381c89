"""``python -m predik.bench [--quick | --full] [--json PATH] [--cpu N]``."""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

from .runner import run


def main(argv: Sequence[str] | None = None, prog: str = "python -m predik.bench") -> None:
    """Parse the command line and run the benchmarks (:func:`~predik.bench.runner.run`)."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--quick", action="store_true", help="short run (about 30 s)")
    group.add_argument("--full", action="store_true", help="long run, full scaling sweep")
    parser.add_argument("--json", default="bench.json", help="where to write the results")
    parser.add_argument("--cpu", type=int, default=None, help="pin the process to this core")
    args = parser.parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    run(args.json, "quick" if args.quick else "full" if args.full else "default")


if __name__ == "__main__":
    main()
