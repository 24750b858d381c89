"""``python -m benchmarks [--quick | --full] [--json PATH] [--cpu N]``."""

from __future__ import annotations

import argparse
import os

from .runner import run


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--quick", action="store_true", help="short run (about 30 s)")
    group.add_argument("--full", action="store_true", help="long run, full scaling sweep")
    parser.add_argument("--json", default="bench.json", help="where to write the results")
    parser.add_argument("--cpu", type=int, default=None, help="pin the process to this core")
    args = parser.parse_args()
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    run(args.json, "quick" if args.quick else "full" if args.full else "default")


if __name__ == "__main__":
    main()
