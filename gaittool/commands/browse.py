"""``gaittool browse [PATH]``: browse results in a terminal user interface (textual)."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from gaittool.commands._output import Output, Quiet, Verbose


def register(app: typer.Typer) -> None:
    """Add the ``browse`` command to the CLI."""

    @app.command("browse")
    def browse(
        path: Annotated[Path, typer.Argument(metavar="PATH", help="A session folder, a folder of sessions, or a TRIAL.mox / "
                                                  "TRIAL.gaittool.json results file.")] = Path("."),
        normative: Annotated[Optional[Path], typer.Option(
            "--normative", "-n", help="Normative data for the bands and parameter flags (gaittool JSON, "
                                      "pyCGM2 table or JSON, Vicon .gcd, Winter's table).")] = None,
        quiet: Quiet = False, verbose: Verbose = False,
    ) -> None:
        """Browse sessions and trials: curves, spatio-temporal parameters, events, quality; run the report."""
        from gaittool.tui.sessions import discover

        Output(quiet, verbose)  # the terminal UI prints nothing itself; --quiet silences warnings
        tree = discover(path)
        norm = None
        if normative is not None:
            from gaittool.gait.normative import import_normative

            norm = import_normative(normative)
        from gaittool.tui.app import run_browser  # textual is imported only here

        run_browser(tree, normative=norm, normative_path=normative)
