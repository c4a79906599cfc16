"""``gaittool export RESULTS --format csv|mot|sto [-o OUT]``: results for other tools."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from gaittool.commands._output import Output, Quiet, Verbose


def register(app: typer.Typer) -> None:
    """Add the ``export`` command to the app."""

    @app.command("export")
    def export(
        results: Annotated[Path, typer.Argument(metavar="RESULTS", help="TRIAL.mox, its TRIAL.gaittool.json sidecar, or the stem TRIAL.")],
        format: Annotated[str, typer.Option("--format", "-f", help="csv (all channels), mot (OpenSim coordinates) "
                                                                    "or sto (OpenSim joint moments).")] = "csv",
        out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output file or folder "
                                                                        "(default: beside the results).")] = None,
        quiet: Quiet = False, verbose: Verbose = False,
    ):
        """Export a results file as CSV or as OpenSim .mot / .sto (gait2392 coordinate names)."""
        from gaittool.results.export import export_results, read_opensim_table

        show = Output(quiet, verbose)
        path = export_results(results, format, out)
        if path.suffix in (".mot", ".sto"):
            meta, names, _ = read_opensim_table(path)
            show.say(f"wrote {path} ({meta.get('nRows')} rows, {len(names) - 1} columns)")
        else:
            show.say(f"wrote {path}")
