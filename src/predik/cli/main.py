"""Entry point of the ``predik`` command."""

from __future__ import annotations

from typing import Any

import click

from .. import __version__
from .bench import bench
from .compare import compare
from .entry import EXIT_INTERRUPTED
from .robot import robot
from .run import run, scenarios
from .sweep import sweep
from .view import view


class _Command(click.Group):
    """The ``predik`` group: Ctrl-C anywhere in a command exits with 130, without a traceback.

    The commands that run simulations handle Ctrl-C themselves (they write what they have
    first); this catches it everywhere else (loading a URDF, drawing figures, …).
    """

    def invoke(self, ctx: click.Context) -> Any:
        """Run the command; Ctrl-C exits with the shell's code 130."""
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            click.echo("predik: interrupted", err=True)
            raise SystemExit(EXIT_INTERRUPTED) from None


@click.group(cls=_Command, context_settings={"help_option_names": ["-h", "--help"]})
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
main.add_command(robot)
main.add_command(view)
main.add_command(sweep)
