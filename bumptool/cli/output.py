"""What the CLI writes to the terminal besides its tables' contents: ``notice:`` lines, a result
as JSON or text, rich progress bars on stderr (terminals only) and the console for tables."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable, Sequence
from typing import Any

import typer


def notice(message: str) -> None:
    typer.echo(f"notice: {message}", err=True)


def echo_data(data: Any, as_json: bool, text: Callable[[], str | Sequence[str]]) -> None:
    """Print ``data`` as one JSON object (``--json``), else ``text()``: a line or a list of lines."""
    if as_json:
        typer.echo(json.dumps(data))
        return
    lines = text()
    typer.echo(lines if isinstance(lines, str) else "\n".join(lines))


def table_console():
    """A rich console for stdout tables: the terminal's width, or 120 columns in pipes and logs."""
    from rich.console import Console

    console = Console()
    return console if console.is_terminal else Console(width=120)


@contextlib.contextmanager
def stderr_progress():
    """Yield a ``progress(done, total, message)`` callback drawing a rich bar on stderr.

    The bar appears only when stderr is a terminal (never in pipes, logs or ``--json``
    captures), and is removed when the work is done.
    """
    from rich.console import Console

    console = Console(stderr=True)
    if not console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(), TimeElapsedColumn(),
        console=console, transient=True,
    ) as bar:
        task = bar.add_task("working", total=None)

        def update(done: int, total: int, message: str) -> None:
            # Updates come per stage or xatlas batch (a handful): draw each one.
            bar.update(task, completed=done, total=total, description=message, refresh=True)

        yield update


@contextlib.contextmanager
def batch_progress(enabled: bool):
    """Yield a ``progress(done, total, message)`` callback for a batch: one rich bar on stderr
    (terminals only), started at the first update, i.e. after the worker processes were forked,
    so no drawing thread exists when they are."""
    from rich.console import Console

    console = Console(stderr=True)
    if not enabled or not console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    state: dict = {}

    def update(done: int, total: int, message: str) -> None:
        if "bar" not in state:
            state["bar"] = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                    TimeElapsedColumn(), console=console, transient=True)
            state["bar"].start()
            state["task"] = state["bar"].add_task("baking", total=total)
        state["bar"].update(state["task"], completed=done, total=total, description=message)

    try:
        yield update
    finally:
        if "bar" in state:
            state["bar"].stop()
