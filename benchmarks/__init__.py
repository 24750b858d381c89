"""Timing benchmarks of predik: ``python -m benchmarks`` or ``predik bench``."""
