"""What every command shares: the ``--quiet`` / ``--verbose`` / ``--json`` options and the one place that prints.

A command takes ``quiet: Quiet = False, verbose: Verbose = False`` (and ``as_json: Json = False``
where it offers JSON), makes ``out = Output(quiet, verbose, as_json)`` and prints through it:

* ``out.say(text)``: the command's summary on stdout (not with ``--quiet`` or ``--json``);
* ``out.detail(text)``: extra lines on stdout with ``--verbose`` only;
* ``out.emit(command, payload)``: the ``--json`` document, one JSON object on stdout
  (schema ``docs/cli.md``: ``schema_version``, ``command``, ``gaittool_version``, then the payload);
* ``out.progress(description)``: a context manager yielding ``progress(stage, fraction)``: a bar on
  a terminal, each stage as a line on stderr with ``--verbose`` elsewhere, nothing otherwise.

Errors are not printed here: they are raised and ``gaittool.cli.main`` prints them (also with
``--quiet``). ``--quiet`` also silences warnings.
"""
from __future__ import annotations

import contextlib
import json
import sys
import time
import warnings
from typing import Annotated, Iterator

import typer

from gaittool._version import __version__
from gaittool.errors import GaitWarning, InputError

#: The version of every ``--json`` document's layout (docs/cli.md); bumped only when a field changes
#: meaning or disappears, not when one is added.
SCHEMA_VERSION = 1

Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing but errors (and the --json document).")]
Verbose = Annotated[bool, typer.Option("--verbose", "-v", help="Also print each stage as it runs (stderr) "
                                                               "and the details of the results.")]
Json = Annotated[bool, typer.Option("--json", help="Print one JSON document for scripts instead of text "
                                                   "(schema: docs/cli.md).")]


class Output:
    """The printing policy of one command run (module docstring)."""

    def __init__(self, quiet: bool = False, verbose: bool = False, as_json: bool = False):
        if quiet and verbose:
            raise InputError(None, "--quiet and --verbose were both given", "give one of them")
        self.quiet, self.verbose, self.json = quiet, verbose, as_json
        if quiet:
            warnings.simplefilter("ignore", GaitWarning)

    def say(self, text: str) -> None:
        """The command's normal summary (stdout)."""
        if not (self.quiet or self.json):
            typer.echo(text)

    def detail(self, text: str) -> None:
        """Extra detail, printed with ``--verbose`` only (stdout)."""
        if self.verbose and not self.json:
            typer.echo(text)

    def emit(self, command: str, payload: dict) -> None:
        """Print the ``--json`` document of ``command`` (when ``--json`` was given)."""
        if self.json:
            doc = {"schema_version": SCHEMA_VERSION, "command": command, "gaittool_version": __version__, **payload}
            typer.echo(json.dumps(doc, indent=1, allow_nan=False, default=str))

    @contextlib.contextmanager
    def progress(self, description: str = "working") -> Iterator:
        """Yield ``progress(stage, fraction)``: a rich bar on a terminal, stage lines with --verbose, else silent."""
        if self.quiet or (self.json and not self.verbose):
            yield lambda stage, fraction=None: None
        elif sys.stderr.isatty() and not self.verbose:
            with _bar(description) as update:
                yield update
        elif self.verbose:
            yield _stage_lines(description)
        else:
            yield lambda stage, fraction=None: None


def _stage_lines(description: str):
    """``progress`` that prints each new stage once on stderr with the seconds since the start."""
    start, last = time.perf_counter(), [None]

    def update(stage: str, fraction: float | None = None) -> None:
        if stage != last[0]:
            last[0] = stage
            typer.echo(f"{time.perf_counter() - start:7.1f} s  {description}: {stage}", err=True)

    return update


@contextlib.contextmanager
def _bar(description: str) -> Iterator:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description:<40}", markup=False), BarColumn(),
                  TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(), transient=True,
                  console=Console(stderr=True)) as bar:
        task = bar.add_task(description, total=1.0)

        def update(stage: str, fraction: float | None = None) -> None:
            bar.update(task, description=f"{description}: {stage}"[:40],
                       **({} if fraction is None else {"completed": max(0.0, min(1.0, fraction))}))

        yield update


def json_number(x) -> float | None:
    """A float for JSON: None where not finite (JSON has no NaN)."""
    import math

    x = float(x)
    return x if math.isfinite(x) else None
