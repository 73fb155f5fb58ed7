"""What every command shares: the two consoles and the one way to fail.

A failure prints one line ``error: MESSAGE`` on stderr (the message escaped,
so text from a spec or a path is never read as rich markup) and exits with
``code``: 2 for bad input, as the contract says; Ctrl-C in any command exits 130
with one line (:class:`Group`, and :mod:`foldopt.launch` during start-up).

The consoles never break a line when they write to a pipe or a file (a log
keeps one line per message, numbers and paths whole); on a terminal they wrap
at its width, between words (a path is printed on a line of its own, with
``soft_wrap=True``, so that the terminal, not a newline, breaks it).
"""

from __future__ import annotations

import logging
import os
import re
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console, ConsoleDimensions
from rich.markup import escape
from typer.core import TyperGroup

#: control characters but newline and tab: C0, DEL and C1 (ESC starts terminal escape codes;
#: 0x9b is a one-byte CSI)
_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def printable(text: str) -> str:
    """``text`` with its control characters written as ``\\xNN``: text from a file (a
    result's name, an optimizer message) can never drive the terminal."""
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)


#: The exit code where the output's reader closed it before the end (``| head``):
#: 128 + SIGPIPE, as a shell reports a command a closed pipe ended (1 would read as a
#: solve that did not converge). Results are written whole before anything is printed.
EXIT_CLOSED_PIPE = 141


def _silence_stdout() -> None:
    """Point standard output at the null device: Python flushes it at exit, which would
    fail again on the closed pipe."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no file descriptor (a test's stream)
        pass


class _Console(Console):
    """A rich console that wraps only on a terminal (see the module's docstring) and
    prints control characters escaped (:func:`printable`); into a file or a pipe its
    tables are as wide as they need (a terminal's, or ``COLUMNS``', are cut to fit),
    decided at every print: the same console writes to a terminal and to a test's pipe."""

    #: the width of a file or a pipe (no ``COLUMNS`` set): wider than any table here
    UNBOUNDED = 1000

    @property
    def size(self) -> ConsoleDimensions:
        size = Console.size.fget(self)
        if self.is_terminal or self._width is not None or "COLUMNS" in self._environ:
            return size
        return ConsoleDimensions(self.UNBOUNDED, size.height)

    @size.setter
    def size(self, new_size: tuple[int, int]) -> None:
        Console.size.fset(self, new_size)

    def print(self, *objects, **kwargs) -> None:  # type: ignore[override]
        if not self.is_terminal:
            kwargs.setdefault("soft_wrap", True)
        objects = tuple(printable(o) if isinstance(o, str) else o for o in objects)
        super().print(*objects, **kwargs)

    def on_broken_pipe(self) -> None:
        """The reader closed the output (``| head``): exit :data:`EXIT_CLOSED_PIPE` (rich
        exits 1, which reads as a solve that did not converge)."""
        self.quiet = True
        _silence_stdout()
        raise SystemExit(EXIT_CLOSED_PIPE)


out = _Console(highlight=False, emoji=False)  # "1:100:12" is a range, not an emoji
err = _Console(stderr=True, highlight=False, emoji=False)


class _Notes(logging.Handler):
    """The core's notices, one line each on :data:`err` (prefixed ``note:``)."""

    def emit(self, record: logging.LogRecord) -> None:
        err.print(f"note: {record.getMessage()}", markup=False, highlight=False,
                  soft_wrap=True)


def show_notices() -> None:
    """Print the core's notices (the ``foldopt`` logger at INFO, such as the one-time
    compile of the fast kernel) on stderr through :data:`err` (so that a progress bar
    on it stays whole)."""
    logger = logging.getLogger("foldopt")
    if not any(isinstance(h, _Notes) for h in logger.handlers):
        logger.addHandler(_Notes())
    logger.setLevel(logging.INFO)


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print ``error: message`` on stderr; return the ``typer.Exit`` to raise."""
    err.print(f"[bold red]error:[/] {escape(message)}", soft_wrap=True)
    return typer.Exit(code)


#: ``--jobs`` of the commands that draw figures (``plot``, ``plot-sweep``): None, every core
DrawingJobs = Annotated[int | None, typer.Option(
    "--jobs", "-j", min=1, max=256,
    help="Processes drawing figures side by side (default: every core; 1 on systems "
         "without fork).")]


def model_units_note(spec) -> str:
    """For a message of the core (a sheet that cannot exist, an infeasible start) about a
    spec with units: that its numbers are the model's, and how long a model unit is."""
    if spec.units is None:
        return ""
    system = spec.units.system
    return (f" (lengths and s in model units: 1 model unit = {system.length_scale:.6g} "
            f"{system.length_unit})")


def interrupted() -> typer.Exit:
    """Print ``error: interrupted (Ctrl-C)``; return the ``typer.Exit`` (130) to raise."""
    from foldopt.launch import EXIT_INTERRUPTED, INTERRUPTED

    return fail(INTERRUPTED, EXIT_INTERRUPTED)


def input_file(path: Path, what: str = "") -> Path:
    """``path`` checked as an input file (:func:`foldopt.paths.check_input`); a refusal
    fails with one line, exit 2."""
    from foldopt import paths

    try:
        return paths.check_input(path, what)
    except paths.PathError as exc:
        raise fail(str(exc)) from None


def output_file(path: Path, *, inputs=(), replaceable=None, force: bool = False,
                what: str = "output") -> Path:
    """``path`` checked as an output file (:func:`foldopt.paths.check_output`); a refusal
    fails with one line, exit 2."""
    from foldopt import paths

    try:
        return paths.check_output(path, inputs=inputs, replaceable=replaceable, force=force,
                                  what=what)
    except paths.PathError as exc:
        raise fail(str(exc)) from None


def output_folder(path: Path, what: str = "output folder") -> Path:
    """``path`` checked as a folder to write into (:func:`foldopt.paths.check_output_folder`)."""
    from foldopt import paths

    try:
        return paths.check_output_folder(path, what)
    except paths.PathError as exc:
        raise fail(str(exc)) from None


def _plain_flags(command, ctx) -> None:
    """Show on/off flags (``--json``, ``--help``) without a value type in ``--help``:
    they take no value, and recent Typer would print ``--json <bool>``."""
    for param in command.get_params(ctx):
        if getattr(param, "is_flag", False) and getattr(param, "metavar", "") is None:
            param.metavar = ""


class Group(TyperGroup):
    """foldopt's command group (``typer.Typer(cls=Group)``): its commands' flags are
    listed as flags in ``--help``, and Ctrl-C in any of them ends with one line
    ``error: interrupted (Ctrl-C)`` and exit 130 (Typer alone exits 130 saying nothing)."""

    def make_context(self, *args, **kwargs):
        try:  # parsing the command line
            return super().make_context(*args, **kwargs)
        except KeyboardInterrupt:
            raise interrupted() from None

    def invoke(self, ctx):
        try:  # the command
            return super().invoke(ctx)
        except KeyboardInterrupt:
            raise interrupted() from None
        except BrokenPipeError:  # its reader went away (| head): 141, as a shell has it
            _silence_stdout()
            raise typer.Exit(EXIT_CLOSED_PIPE) from None

    def get_command(self, ctx, cmd_name):
        command = super().get_command(ctx, cmd_name)
        if command is not None:
            _plain_flags(command, ctx)
        return command

    def format_help(self, ctx, formatter) -> None:
        _plain_flags(self, ctx)
        super().format_help(ctx, formatter)
