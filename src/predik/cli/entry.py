"""The ``predik`` command's entry point: it answers Ctrl-C from its first instant.

Importing the commands loads NumPy, SciPy and the solvers (half a second); a Ctrl-C then
ends the command with the shell's code 130 instead of a traceback.
"""

from __future__ import annotations

import sys

EXIT_INTERRUPTED = 130


def main() -> None:
    """Import the ``predik`` command group and run it.

    A Ctrl-C anywhere, the imports and click's own start-up included (the commands handle it
    themselves once they run), exits with 130 and one line; one that lands in a finaliser, where
    Python cannot raise it, is not printed as a traceback either.
    """
    sys.unraisablehook = _quiet_interrupts
    try:
        from .main import main as command

        command()
    except KeyboardInterrupt:
        sys.stderr.write("predik: interrupted\n")
        raise SystemExit(EXIT_INTERRUPTED) from None


def _quiet_interrupts(unraisable: sys.UnraisableHookArgs) -> None:
    """``sys.unraisablehook``: a KeyboardInterrupt in a finaliser is not printed.

    It is the user's Ctrl-C, which :func:`main` reports once; anything else goes to Python's
    default hook.
    """
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        return
    sys.__unraisablehook__(unraisable)
