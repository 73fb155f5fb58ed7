"""The ``foldopt`` command's entry point: Ctrl-C anywhere, one line and exit 130.

Nothing but the standard library is imported here, so that an interrupt while the
command line, numpy, h5py, ... are still being imported (the first second of
start-up) is caught too: ``error: interrupted (Ctrl-C)`` on stderr and exit 130
(128 + SIGINT, as shells report it), never a traceback. Once a command runs, the
command group catches it (:class:`foldopt.cli_common.Group`) with the same message;
``solve`` and ``sweep`` say what they kept.
"""

from __future__ import annotations

import _thread
import signal
import sys
import threading

#: the message and exit code of every command stopped by Ctrl-C
INTERRUPTED = "interrupted (Ctrl-C)"
EXIT_INTERRUPTED = 130


def _unraisable(hook):
    """``sys.unraisablehook`` that raises a Ctrl-C again where it can stop the command.

    A ``KeyboardInterrupt`` that lands in a weak-reference callback, a ``__del__`` or
    the garbage collector cannot propagate: Python prints "Exception ignored in ..."
    and goes on, and the command would finish as if never interrupted.
    """
    def handle(unraisable) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            # from another thread, a moment later: raised here, in the hook, it would be
            # swallowed again
            timer = threading.Timer(0.01, _thread.interrupt_main)
            timer.daemon = True
            timer.start()
        else:
            hook(unraisable)
    return handle


def main() -> None:
    """Console entry point (``foldopt``, ``python -m foldopt``)."""
    sys.unraisablehook = _unraisable(sys.unraisablehook)
    try:
        from foldopt.cli import main as run

        run()
    except KeyboardInterrupt:
        try:
            sys.stderr.write(f"error: {INTERRUPTED}\n")
            sys.stderr.flush()
        except (OSError, KeyboardInterrupt):  # a closed pipe, or a second Ctrl-C
            pass
        sys.exit(EXIT_INTERRUPTED)
    finally:  # the command is over, its output written: Python's teardown is not stopped
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        except (ValueError, OSError):  # not the main thread
            pass
