"""The ``report`` command (added to the main app by ``register``).

plotly and the page code are imported inside the command, so that
``foldopt solve`` (without ``--report``) never imports them.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from foldopt.cli_common import err, fail, input_file


def write_page(source: Path, output: Path | None = None, assets: Path | None = None) -> Path:
    """Write the page of ``source`` (result or sweep); exit 2 with one line on failure."""
    from foldopt.report import ReportError, write_report

    status = err.status(f"writing the page of {source}") if err.is_terminal else None
    try:
        if status is not None:
            status.start()
        return write_report(source, output, assets=assets)
    except ReportError as exc:
        raise fail(str(exc)) from None
    finally:
        if status is not None:
            status.stop()


def report(
    source: Annotated[Path, typer.Argument(
        metavar="RESULT.h5|SWEEP.h5",
        help="A foldopt result, or a sweep's sweep.h5 (or its folder).")],
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="The page (default: the source with .html).")] = None,
    assets: Annotated[Path | None, typer.Option(
        "--assets", metavar="DIR",
        help="Put plotly.js in this folder (shared by every page that names it) "
             "instead of inside the page.")] = None,
) -> None:
    """Write one self-contained HTML page of a result or a sweep.

    The folded sheet in 3-D, the flat pattern, the fields along the crease, the numbers."""
    if not os.path.isdir(source):  # a sweep's folder is read as its sweep.h5
        input_file(source)
    typer.echo(str(write_page(source, output, assets)))


def register(app: typer.Typer) -> None:
    """Add the ``report`` command to ``app``."""
    app.command("report")(report)
