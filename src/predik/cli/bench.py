"""``predik bench``: the timing comparison of :mod:`predik.bench` (a thin layer over its runner)."""

from __future__ import annotations

import os

import click

from .outputs import OutputPlan


@click.command()
@click.option(
    "--json",
    "json_path",
    type=click.Path(dir_okay=False),
    default="bench.json",
    show_default=True,
    help="Where to write the results (the scaling plot goes next to it).",
)
@click.option("--quick", "mode", flag_value="quick", help="Short run (seconds to a minute).")
@click.option("--full", "mode", flag_value="full", help="Long run with the full scaling sweep.")
@click.option(
    "--cpu",
    type=click.IntRange(min=0),
    default=None,
    help="Pin the process to this core (Linux). Set OPENBLAS_NUM_THREADS=1 in the environment too.",
)
def bench(json_path: str, mode: str | None, cpu: int | None) -> None:
    """Time whole cycles (paper-planar4, panda-circle vs pink), compare QP solvers, sweep sizes."""
    OutputPlan().file("--json", json_path)
    if cpu is not None:
        if not hasattr(os, "sched_setaffinity"):
            raise click.ClickException("--cpu needs os.sched_setaffinity (Linux)")
        allowed = sorted(os.sched_getaffinity(0))
        if cpu not in allowed:
            raise click.UsageError(
                f"--cpu {cpu}: no such core for this process; available: "
                + ", ".join(map(str, allowed))
            )
        os.sched_setaffinity(0, {cpu})
    from ..bench.runner import run

    run(json_path, mode or "default", echo=click.echo)
