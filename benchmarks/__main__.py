"""``python -m benchmarks [--quick | --full] [--json PATH] [--cpu N]``: ``predik.bench``."""

from predik.bench.__main__ import main

if __name__ == "__main__":
    main(prog="python -m benchmarks")
