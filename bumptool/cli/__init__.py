"""The ``bumptool`` command line: thin Typer commands over the library functions.

This module holds the app, its global options (``--debug``, ``--version``) and :func:`main`,
which maps errors, warnings and signals to one line and an exit code. The commands live one
concern per module: :mod:`.bake` (bake, inspect), :mod:`.view`, :mod:`.render` (render, bench),
:mod:`.plugins` (plugins, new-technique) and :mod:`.cache`; :mod:`.options` parses and declares
their options, :mod:`.output` writes notices, JSON and progress bars.

Heavy modules (GL, xatlas, trimesh, scikit-image) are imported inside the commands that need
them, so ``bumptool --help`` and ``bumptool --version`` start instantly.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from bumptool import __version__
from bumptool.cli import bake, cache, plugins, render, view
from bumptool.errors import BumptoolError

app = typer.Typer(
    name="bumptool",
    help="Preprocess 3D assets for bump mapping and compare the classic techniques side by side.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
# Commands in the order `bumptool --help` lists them: view, render, bench, plugins, new-technique,
# then the groups bake, inspect, cache.
app.add_typer(view.view_app)
app.add_typer(render.render_app)
app.add_typer(plugins.plugins_app)
app.add_typer(bake.bake_app, name="bake")
app.add_typer(bake.inspect_app, name="inspect")
app.add_typer(cache.cache_app, name="cache")

_state = {"debug": False}


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"bumptool {__version__}")
        raise typer.Exit()


@app.callback()
def _main_options(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show full tracebacks for errors.")
    ] = False,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    _state["debug"] = debug


def _warning_notice(message, category, filename, lineno, file=None, line=None) -> None:
    """warnings.showwarning for the CLI: a library warning (numpy, Pillow, ...) becomes one
    ``notice:`` line on stderr, without the source file and line Python shows by default."""
    text = " ".join(str(message).split())
    origin = (getattr(category, "__module__", "") or "").split(".")[0]
    where = f" ({category.__name__} from {origin})" if origin and origin != "builtins" else f" ({category.__name__})"
    typer.echo(f"notice: {text}{where}", err=True)


def _interrupted_line() -> str:
    from bumptool.fileio import finished_outputs

    done = finished_outputs()
    if not done:
        return "interrupted; nothing written"
    return f"interrupted; nothing more written (finished before: {', '.join(map(str, done))})"


def main() -> None:
    """Console entry point: run the app, mapping errors to exit codes 2 (user) and 1 (internal).

    Usage errors are Typer's own (exit 2). Without ``--debug`` no traceback is shown, and
    library warnings are one ``notice:`` line each. SIGINT and SIGTERM are alike: temporary
    files are removed, one line says so, and the exit code is 128 + the signal (130, 143).
    """
    from bumptool import interrupts

    interrupts.install()
    debug = "--debug" in sys.argv[1:]
    if not debug:
        import warnings

        warnings.showwarning = _warning_notice
    try:
        app()
    except SystemExit as exit:
        # Typer turns a KeyboardInterrupt (our Interrupted included) into exit code 130.
        signum = interrupts.received()
        # 130: Typer's code for our Interrupted; 0: a signal some library swallowed on the way
        if signum is not None and exit.code in (0, None, 130):
            typer.echo(_interrupted_line(), err=True)
            sys.exit(128 + signum)
        raise
    except interrupts.Interrupted as interrupted:  # one that arrived outside Typer's own handling
        typer.echo(_interrupted_line(), err=True)
        sys.exit(interrupted.exit_code)
    except BumptoolError as error:
        if debug:
            raise
        typer.echo(f"error: {error}", err=True)
        sys.exit(error.exit_code)
    except Exception as error:  # noqa: BLE001 - the last line of defence
        if debug:
            raise
        typer.echo(
            f"internal error: {type(error).__name__}: {error} (run with --debug for the traceback)",
            err=True,
        )
        sys.exit(1)
