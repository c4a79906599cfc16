"""The ``gaittool`` command line: a thin typer layer over the library.

Each command lives in ``gaittool/commands/<name>.py`` as a ``register(app)``
function that parses options, calls the library and prints a summary. This
module owns the one place where a :class:`~gaittool.errors.GaitError` becomes
one printed sentence and a non-zero exit code.
"""
from __future__ import annotations

import importlib
import sys
import warnings
from typing import Annotated

import typer

from gaittool._version import __version__
from gaittool.errors import GaitError

# Command modules, in the order `gaittool --help` lists them.
COMMANDS = (
    "init", "inspect", "calibrate", "solve", "events", "report", "batch", "export",
    "normative", "browse", "simulate", "features",
)


def _version(value: bool):
    if value:
        typer.echo(f"gaittool {__version__}")
        raise typer.Exit()


def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show full tracebacks on errors.")] = False,
):
    """Offline clinical gait analysis with the HBM-Gait model."""


def build_app(commands: tuple[str, ...] = COMMANDS) -> typer.Typer:
    """The typer app with the given commands (all of them by default)."""
    app = typer.Typer(
        name="gaittool",
        help="Offline clinical gait analysis with the HBM-Gait model: calibrate, solve, events, report, browse.",
        context_settings={"help_option_names": ["-h", "--help"]},
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,  # plain help and one-line usage errors, the same in a terminal and a log
    )
    app.callback()(_main)
    for name in commands:
        importlib.import_module(f"gaittool.commands.{name}").register(app)
    return app


def commands_to_build(args: list[str]) -> tuple[str, ...]:
    """The commands a command line needs: the one it names, or all of them (for the app's help, a
    mistyped command's suggestions, or no command at all).

    The app's own options (--version, --debug, -h/--help) take no value, so the first argument that
    is not an option names the command. Typer builds every registered command's parameters before
    it runs one, and the command modules import their libraries: one command instead of twelve
    takes ~0.05 s off each run (docs/performance.md, "Start-up of the command line").
    """
    name = next((a for a in args if not a.startswith("-")), None)
    return (name,) if name in COMMANDS else COMMANDS


def __getattr__(name: str):
    """``gaittool.cli.app``: the app with every command, built on first use (``main`` builds only what it runs)."""
    if name == "app":
        globals()["app"] = app = build_app()
        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app and return its exit code (docs/cli.md, "Exit codes").

    Usage mistakes are typer's own: the usage, ``Error: ...`` on one line, exit 2 (typer prints
    them in standalone mode, so gaittool never touches the click typer ships). A
    :class:`~gaittool.errors.GaitError` is one sentence and its exit code; any other exception is
    a bug: one sentence with the ``--debug`` hint and exit 70 (EX_SOFTWARE of BSD sysexits.h).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            build_app(commands_to_build(args))(args=args, prog_name="gaittool", standalone_mode=True)
    except SystemExit as exc:  # typer ends every run, success included, with sys.exit(code)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except GaitError as exc:
        if debug:
            raise
        typer.echo(f"error: {exc}", err=True)
        return exc.exit_code
    except Exception as exc:  # a bug: say so, traceback only with --debug
        if debug:
            raise
        typer.echo(f"internal error: {type(exc).__name__}: {exc} (run the same command with --debug for the "
                   "traceback, and please report it)", err=True)
        return 70
    return 0


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr (``warning: ...``), without Python's source-line echo."""
    typer.echo(f"warning: {message}", err=True)


def run() -> None:  # pragma: no cover - console script shim
    sys.exit(main())
