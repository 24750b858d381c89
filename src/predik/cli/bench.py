"""``predik bench``: the timing comparison of ``benchmarks/`` (a thin layer over its runner)."""

from __future__ import annotations

import os
import sys
from importlib import import_module
from pathlib import Path

import click


@click.command()
@click.option(
    "--json",
    "json_path",
    type=click.Path(dir_okay=False),
    default="bench.json",
    show_default=True,
    help="Where to write the results.",
)
@click.option("--quick", "mode", flag_value="quick", help="Short run (about 40 s).")
@click.option("--full", "mode", flag_value="full", help="Long run with the full scaling sweep.")
@click.option(
    "--cpu",
    type=click.IntRange(min=0),
    default=None,
    help="Pin the process to this core (Linux). Set OPENBLAS_NUM_THREADS=1 in the environment too.",
)
def bench(json_path: str, mode: str | None, cpu: int | None) -> None:
    """Time whole cycles (paper-planar4, panda-circle vs pink), compare QP solvers, sweep sizes."""
    if cpu is not None:
        if not hasattr(os, "sched_setaffinity"):
            raise click.ClickException("--cpu needs os.sched_setaffinity (Linux)")
        os.sched_setaffinity(0, {cpu})
    try:
        runner = import_module("benchmarks.runner")
    except ImportError:
        # The benchmarks live next to src/ in a source checkout.
        root = Path(__file__).resolve().parents[3]
        if not (root / "benchmarks" / "runner.py").exists():
            raise click.ClickException(
                "predik bench needs the benchmarks/ folder of a source checkout"
            ) from None
        sys.path.insert(0, str(root))
        runner = import_module("benchmarks.runner")
    runner.run(json_path, mode or "default", echo=click.echo)
