"""``gaittool features SESSION|ROOT... -o TABLE.csv|.parquet [--muscles] [--force]``."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    """Add the ``features`` command to the app."""

    @app.command("features")
    def features(
        paths: Annotated[list[Path], typer.Argument(help="Session folders, or folders holding sessions.")],
        out: Annotated[Path, typer.Option("--out", "-o", help="Table to write: .csv, or .parquet (needs pyarrow).")],
        muscles: Annotated[bool, typer.Option("--muscles", help="Add the 43 muscle activations per side.")] = False,
        force: Annotated[bool, typer.Option("--force", help="Solve every trial again, even if up to date.")] = False,
    ):
        """One row per gait cycle of every session: spatio-temporal parameters, stability, and each
        channel's min, max, mean, sd and range over the cycle, stance and swing (docs/features.md).
        Out-of-date sessions are solved first; a failed session is reported and the rest go on."""
        from gaittool.api import features as collect
        from gaittool.errors import GaitError
        from gaittool.results.features import DEFAULT_KINDS, write_table

        kinds = DEFAULT_KINDS + (("activation",) if muscles else ())

        def said(folder: Path, status: str, detail: str) -> None:
            typer.echo(f"{status:6} {folder}: {detail}", err=True)

        rows, failures = collect(paths, kinds=kinds, force=force, on_session=said)
        if not rows:
            raise GaitError(", ".join(str(p) for p in paths), "gave no gait cycle",
                            "check the sessions' errors above, or solve them with `gaittool report`")
        write_table(rows, out)
        typer.echo(f"wrote {out}: {len(rows)} cycles, {len({(r['session'], r['trial']) for r in rows})} trials")
        if failures:
            raise typer.Exit(1)
