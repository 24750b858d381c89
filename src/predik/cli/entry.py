"""The ``predik`` command's entry point: it answers Ctrl-C from its first instant.

Importing the commands loads NumPy, SciPy, numba and the solvers (about a second); a Ctrl-C
then ends the command with the shell's code 130 instead of a traceback.

A Ctrl-C is never raised inside an import or inside numba's compiler. Both run Python code
from C (an extension module's initialisation, LLVM's callbacks), and the C code turns the
KeyboardInterrupt into something else: numba's ``_helperlib`` prints the traceback and carries
on, pybind11's modules (MuJoCo's) raise an ImportError that the caller reads as "not
installed", CPython's ``_elementtree`` falls back to Python without a word, and in numba's
compiler a lost interrupt comes back as "RuntimeError: no compiled object yet". The command
would then run to its end or fail with a traceback. So the SIGINT handler waits until the
outermost frame of such code returns, and raises the KeyboardInterrupt there.
"""

from __future__ import annotations

import _thread
import os
import signal
import sys
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from types import FrameType

EXIT_INTERRUPTED = 130

# How long after a KeyboardInterrupt that Python could not raise it is raised again.
_AGAIN_SECONDS = 0.01

_IMPORTLIB_FILES = ("<frozen importlib._bootstrap>", "<frozen importlib._bootstrap_external>")


class _Interrupts:
    """The command's Ctrl-C state.

    (Not a dataclass: until this module is imported, Python's own handler answers Ctrl-C, so
    it imports as little as it can.)
    """

    def __init__(self) -> None:
        self.waiting_for: FrameType | None = None  # the frame whose return raises it
        self.reported = False  # the command is leaving with 130: later ones are not news


_interrupts = _Interrupts()


def main() -> None:
    """Import the ``predik`` command group and run it.

    A Ctrl-C anywhere, the imports and click's own start-up included (the commands handle it
    themselves once they run), exits with 130 and one line. One that lands in a finaliser or a
    C callback, where Python cannot raise it, is raised again at the next instruction that can.
    """
    sys.unraisablehook = _raise_unraisable_interrupts_again
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        # Not where SIGINT is ignored (a shell's background job): that choice is the caller's.
        signal.signal(signal.SIGINT, interrupt_outside_shielded_code)
    try:
        from .main import main as command

        command()
    except KeyboardInterrupt:
        exit_interrupted()


def exit_interrupted(message: str | None = "predik: interrupted") -> NoReturn:
    """Leave the command with the shell's code 130 for Ctrl-C, after ``message`` on stderr.

    Every exit for Ctrl-C goes through here: from then on, a KeyboardInterrupt that a
    finaliser swallows is not raised again (see :func:`_raise_unraisable_interrupts_again`).
    """
    _interrupts.reported = True
    if message is not None:
        sys.stderr.write(message + "\n")
    raise SystemExit(EXIT_INTERRUPTED)


def interrupt_outside_shielded_code(signum: int, frame: FrameType | None) -> None:
    """SIGINT handler: raise KeyboardInterrupt as Python's default does, but not in shielded code.

    In code that :func:`shielding_frame` names, it is raised as that code's outermost frame
    returns: a profile function watches for that return. A second Ctrl-C while the first waits is
    raised at once, so code that hangs can still be interrupted; under a profiler (which the
    profile function would displace) it is raised at once too.
    """
    waiting, _interrupts.waiting_for = _interrupts.waiting_for, None
    if waiting is not None:
        sys.setprofile(None)
        raise KeyboardInterrupt
    shield = shielding_frame(frame)
    if shield is None or sys.getprofile() is not None:
        raise KeyboardInterrupt
    _interrupts.waiting_for = shield
    sys.setprofile(_raise_when_the_shield_returns)


def _raise_when_the_shield_returns(frame: FrameType, event: str, _: object) -> None:
    """Profile function: raise the waiting KeyboardInterrupt as its frame returns.

    It leaves that frame into the code that imported or called the compiler.
    """
    if event == "return" and frame is _interrupts.waiting_for:
        _interrupts.waiting_for = None
        sys.setprofile(None)
        raise KeyboardInterrupt


def shielding_frame(frame: FrameType | None) -> FrameType | None:
    """The outermost frame of the import system or numba's, of ``frame`` and its callers.

    None if there is none. The frames of code that C runs (an import an extension module
    makes, a callback of LLVM's) are on the chain too: each Python frame links to the one
    below it across C calls.
    """
    numba = _numba_directory()
    outermost = None
    while frame is not None:
        file = frame.f_code.co_filename
        if file in _IMPORTLIB_FILES or (numba is not None and file.startswith(numba)):
            outermost = frame
        frame = frame.f_back
    return outermost


def _numba_directory() -> str | None:
    """The numba package's directory, with a trailing separator; None before numba is imported."""
    path = getattr(sys.modules.get("numba"), "__file__", None)
    return None if path is None else os.path.dirname(path) + os.sep


def _raise_unraisable_interrupts_again(unraisable: sys.UnraisableHookArgs) -> None:
    """``sys.unraisablehook``: a KeyboardInterrupt Python could not raise is raised again.

    Such a Ctrl-C (in a finaliser, in a ctypes callback) is not printed but delivered again
    :data:`_AGAIN_SECONDS` later, as a second SIGINT; once the command is leaving for one
    (:func:`exit_interrupted`), it is dropped.
    Anything else goes to Python's default hook.
    """
    if not isinstance(unraisable.exc_value, KeyboardInterrupt):
        sys.__unraisablehook__(unraisable)
    elif not _interrupts.reported:
        # From another thread: here, in the hook, the handler would run at once and the
        # KeyboardInterrupt would be lost again. The main thread takes it once the hook returns.
        import threading

        again = threading.Timer(_AGAIN_SECONDS, _thread.interrupt_main, (signal.SIGINT,))
        again.daemon = True
        again.start()
