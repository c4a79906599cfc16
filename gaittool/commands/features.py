"""``gaittool features SESSION|ROOT... -o TABLE.csv|.parquet [--muscles] [--force]``."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gaittool.commands._output import Json, Output, Quiet, Verbose


def register(app: typer.Typer) -> None:
    """Add the ``features`` command to the app."""

    @app.command("features")
    def features(
        paths: Annotated[list[Path], typer.Argument(help="Session folders, or folders holding sessions.")],
        out: Annotated[Path, typer.Option("--out", "-o", help="Table to write: .csv, or .parquet (needs pyarrow).")],
        muscles: Annotated[bool, typer.Option("--muscles", help="Add the 43 muscle activations per side.")] = False,
        force: Annotated[bool, typer.Option("--force", help="Solve every trial again, even if up to date.")] = False,
        as_json: Json = False, quiet: Quiet = False, verbose: Verbose = False,
    ):
        """One row per gait cycle of every session: spatio-temporal parameters, stability, and each
        channel's min, max, mean, sd and range over the cycle, stance and swing (docs/features.md).
        Out-of-date sessions are solved first; a failed session is reported and the rest go on."""
        from gaittool.api import features as collect
        from gaittool.errors import GaitError
        from gaittool.results.features import DEFAULT_KINDS, write_table

        output = Output(quiet, verbose, as_json)
        kinds = DEFAULT_KINDS + (("activation",) if muscles else ())

        def said(folder: Path, status: str, detail: str) -> None:
            if status == "failed" and not output.quiet:
                typer.echo(f"failed {folder}: {detail}", err=True)
            else:
                output.detail(f"{status:6} {folder}: {detail}")

        rows, failures = collect(paths, kinds=kinds, force=force, on_session=said)
        if not rows:
            raise GaitError(", ".join(str(p) for p in paths), "gave no gait cycle",
                            "check the sessions' errors above, or solve them with `gaittool report`")
        write_table(rows, out)
        trials = len({(r["session"], r["trial"]) for r in rows})
        output.say(f"wrote {out}: {len(rows)} cycles of {trials} trials, {len(rows[0])} columns")
        output.emit("features", {"table": str(out), "cycles": len(rows), "trials": trials,
                                 "columns": len(rows[0]),
                                 "failed": [{"session": str(f), "error": e} for f, e in failures]})
        if failures:
            raise typer.Exit(1)
