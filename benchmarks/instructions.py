"""``python -m benchmarks.instructions [--order K] [--scenario NAME]``: ``predik.bench``."""

from predik.bench.instructions import instructions, main

__all__ = ["instructions", "main"]

if __name__ == "__main__":
    main()
