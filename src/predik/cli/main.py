"""Entry point of the ``predik`` command."""

from __future__ import annotations

import click

from .. import __version__
from .bench import bench
from .compare import compare
from .run import run, scenarios


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="predik")
def main() -> None:
    """predik: predictive redundancy resolution for robot manipulators."""
    # The command line draws into files only: pyplot, if anything uses it, gets Agg. The
    # library itself never selects a backend (its figures are matplotlib.figure.Figure).
    import matplotlib

    matplotlib.use("Agg")


main.add_command(run)
main.add_command(scenarios)
main.add_command(compare)
main.add_command(bench)
