"""Timing benchmarks of predik, from a source checkout: ``python -m benchmarks``.

The benchmarks ship inside the package (:mod:`predik.bench`, also ``predik bench``); the
modules here only forward to it, so that the commands of the README work from the repository
root.
"""
