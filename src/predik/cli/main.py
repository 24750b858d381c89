"""Entry point of the ``predik`` command."""

from __future__ import annotations

import sys
from typing import Any

import click

from .. import __version__
from .bench import bench
from .compare import compare
from .entry import exit_interrupted
from .robot import robot
from .run import run, scenarios
from .sweep import sweep
from .view import view


class _Command(click.Group):
    """The ``predik`` group: Ctrl-C anywhere in a command exits with 130, without a traceback.

    The commands that run simulations handle Ctrl-C themselves (they write what they have
    first); this catches it everywhere else (loading a URDF, drawing figures, …), click's own
    parsing of the command line included.
    """

    def main(
        self,
        args: Any = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        """The group's ``main``: a Ctrl-C while click parses exits with 130 too.

        Click turns a KeyboardInterrupt into ``Abort`` ("Aborted!", exit code 1) in standalone
        mode; outside ``invoke`` only its cause tells the two apart, so this runs click in
        non-standalone mode and does the rest of what standalone mode does.
        """
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except click.ClickException as error:
            error.show()
            sys.exit(error.exit_code)
        except click.Abort as abort:
            if isinstance(abort.__cause__, KeyboardInterrupt):
                exit_interrupted()
            click.echo("Aborted!", err=True)
            sys.exit(1)
        # click returns the code of an explicit ``ctx.exit(code)``, else the command's value
        sys.exit(code if isinstance(code, int) else 0)

    def invoke(self, ctx: click.Context) -> Any:
        """Run the command; Ctrl-C exits with the shell's code 130."""
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            exit_interrupted()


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
