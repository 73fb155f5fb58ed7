"""What every command shares: the two consoles and the one way to fail.

A failure prints one line ``error: MESSAGE`` on stderr (the message escaped,
so text from a spec or a path is never read as rich markup) and exits with
``code``: 2 for bad input, as the contract says.
"""

from __future__ import annotations

import typer
from rich.console import Console
from rich.markup import escape

out = Console(highlight=False)
err = Console(stderr=True, highlight=False)


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print ``error: message`` on stderr; return the ``typer.Exit`` to raise."""
    err.print(f"[bold red]error:[/] {escape(message)}", soft_wrap=True)
    return typer.Exit(code)
