"""The ``gaittool`` command line: a thin typer layer over the library.

Each command lives in ``gaittool/commands/<name>.py`` as a ``register(app)``
function that parses options, calls the library and prints a summary. This
module owns the one place where a :class:`~gaittool.errors.GaitError` becomes
one printed sentence and a non-zero exit code.
"""
from __future__ import annotations

import importlib
import sys
from typing import Annotated

import typer

from gaittool._version import __version__
from gaittool.errors import GaitError

app = typer.Typer(
    name="gaittool",
    help="Offline clinical gait analysis with the HBM-Gait model: calibrate, solve, events, report, browse.",
    context_settings={"help_option_names": ["-h", "--help"]},
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Command modules, in the order `gaittool --help` lists them.
COMMANDS = (
    "init", "inspect", "calibrate", "solve", "events", "report", "batch", "export",
    "normative", "browse", "simulate", "features",
)


def _version(value: bool):
    if value:
        typer.echo(f"gaittool {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show full tracebacks on errors.")] = False,
):
    """Offline clinical gait analysis with the HBM-Gait model."""


def _register_commands() -> None:
    for name in COMMANDS:
        importlib.import_module(f"gaittool.commands.{name}").register(app)


_register_commands()


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turning a GaitError into one line on stderr and its exit code."""
    debug = "--debug" in (argv if argv is not None else sys.argv[1:])
    try:
        rc = app(args=argv, standalone_mode=False)
    except GaitError as exc:
        if debug:
            raise
        typer.echo(f"error: {exc}", err=True)
        return exc.exit_code
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 130
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except Exception as exc:  # a bug: say so, traceback only with --debug
        import click
        if isinstance(exc, click.ClickException):
            exc.show()
            return exc.exit_code
        if debug:
            raise
        typer.echo(f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback, "
                   "and please report it)", err=True)
        return 70
    return rc if isinstance(rc, int) else 0


def run() -> None:  # pragma: no cover - console script shim
    sys.exit(main())
