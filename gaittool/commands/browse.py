"""``gaittool browse [PATH...]``: browse results in a terminal user interface (textual)."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from gaittool.commands._output import Output, Quiet, Verbose


def register(app: typer.Typer) -> None:
    """Add the ``browse`` command to the CLI."""

    @app.command("browse")
    def browse(
        paths: Annotated[Optional[list[Path]], typer.Argument(
            help="Session folders, folders of sessions, or TRIAL.mox / TRIAL.gaittool.json results files "
                 "(default: the current folder). With two, the first trial of the second is compared "
                 "with the selected one.")] = None,
        normative: Annotated[Optional[str], typer.Option(
            "--normative", "-n", metavar="FILE|none",
            help="Normative data for the bands and parameter flags (gaittool JSON, pyCGM2 table or JSON, "
                 "Vicon .gcd, Winter's table); 'none' for no bands. Default: gaittool's default set.")] = None,
        quiet: Quiet = False, verbose: Verbose = False,
    ) -> None:
        """Browse sessions and trials: curves, spatio-temporal parameters, events, quality; compare; run the report."""
        from gaittool.tui.sessions import discover, merge_trees, normative_for_browse

        Output(quiet, verbose)  # the terminal UI prints nothing itself; --quiet silences warnings
        roots = list(paths or [Path(".")])
        trees = [discover(p) for p in roots]
        tree = merge_trees(trees)
        later = tree.sessions[len(trees[0].sessions):]  # the sessions of the second path on
        compare = next((t.key for s in later for t in s.trials), None)
        norm, load, norm_path = None, None, None
        if normative is None:
            load = lambda: normative_for_browse(None)  # the default set, read in the app's worker (gait/ is slow to import)
        else:
            norm = normative_for_browse(normative)  # a bad file is one error line before the UI starts
            norm_path = None if normative.strip().lower() == "none" else Path(normative)
        from gaittool.tui.app import run_browser  # textual is imported only here

        run_browser(tree, normative=norm, normative_path=norm_path, load_normative=load, compare=compare)
