"""``gaittool events SESSION``: gait events, cycles and spatio-temporal parameters, printed as a table."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer


def register(app: typer.Typer) -> None:
    @app.command("events")
    def events(
        session: Annotated[Path, typer.Argument(help="Session folder (or its session.toml).")],
        trial: Annotated[Optional[list[Path]], typer.Option("--trial", help="Only these walking trials.")] = None,
        events_from: Annotated[str, typer.Option("--events", help="'detect' (plates, foot velocity, Zeni) or "
                                                 "'file': the events stored in the input files.")] = "detect",
    ):
        """Detect events (plates, Zeni, foot velocity), cut gait cycles, compute the parameters; write the results."""
        from gaittool.commands._progress import progress_bar
        from gaittool.gait.parameters import format_gait_table
        from gaittool.pipeline import session_options, solve_session
        from gaittool.session import load_session

        if events_from not in ("detect", "file"):
            from gaittool.errors import InputError
            raise InputError("--events", f"is {events_from!r}", "use --events detect or --events file")
        s = load_session(session)
        options = session_options(s, use_file_events=events_from == "file")
        with progress_bar("events") as progress:
            outs = solve_session(s, options=options, trials=[t.resolve() for t in trial] if trial else None,
                                 progress=progress)
        for o in outs:
            typer.echo(f"{o.path.stem}: {len(o.gait.events)} events "
                       f"({', '.join(sorted({e.method for e in o.gait.events}))})")
            typer.echo(format_gait_table(o.gait))
            for d in o.gait.disagreements:
                typer.echo(f"  disagreement: {d}")
            for n in o.gait.notes:
                typer.echo(f"  note: {n}")
