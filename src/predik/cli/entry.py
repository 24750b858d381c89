"""The ``predik`` command's entry point: it answers Ctrl-C from its first instant.

Importing the commands loads NumPy, SciPy and the solvers (half a second); a Ctrl-C then
ends the command with the shell's code 130 instead of a traceback.
"""

from __future__ import annotations

import sys

EXIT_INTERRUPTED = 130


def main() -> None:
    """Import the ``predik`` command group and run it."""
    try:
        from .main import main as command
    except KeyboardInterrupt:
        sys.stderr.write("predik: interrupted\n")
        raise SystemExit(EXIT_INTERRUPTED) from None
    command()
