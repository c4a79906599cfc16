"""``gaittool batch ROOT [--jobs N] [--force] [--since DATE]``: nightly reports of every session below ROOT."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Optional

import typer

from gaittool.commands._output import Json, Output, Quiet, Verbose


def register(app: typer.Typer) -> None:
    """Add the ``batch`` command to the app."""

    @app.command("batch")
    def batch(
        root: Annotated[Path, typer.Argument(metavar="ROOT", help="Folder below which the sessions are found.")],
        jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="Parallel worker processes.")] = 1,
        force: Annotated[bool, typer.Option("--force", help="Rerun sessions whose report is up to date.")] = False,
        since: Annotated[Optional[str], typer.Option("--since", help="Only sessions changed since this ISO date "
                                                     "(e.g. 2026-12-01).")] = None,
        template: Annotated[str, typer.Option("--template", "-t", help="Template name or .toml file.")] = "clinical",
        normative: Annotated[Optional[Path], typer.Option("--normative", "-n", help="Normative data file.")] = None,
        scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="Dask scheduler address "
                                                         "(tcp://HOST:PORT): run each session as a task on that "
                                                         "cluster; needs gaittool[distributed].")] = None,
        as_json: Json = False, quiet: Quiet = False, verbose: Verbose = False,
    ):
        """Report every session below ROOT in parallel; exit code 1 when any session failed (cron-friendly)."""
        from rich.console import Console
        from rich.table import Table
        from rich.text import Text

        from gaittool.batch import parse_since, run_batch, summary_fields
        from gaittool.report.template import load_template

        out = Output(quiet, verbose, as_json)
        load_template(template)
        console = Console()
        when = parse_since(since) if since else None
        top = root.resolve()

        def where(session: str) -> str:
            """A session as the folder path below ROOT ("." for ROOT itself): lab/patient/v1, not v1."""
            rel = os.path.relpath(session, top)
            return "." if rel == os.curdir else rel

        def show(o):
            if out.quiet or out.json:
                return
            console.print(f"{o.status:>7}  {where(o.session)}" + (f"  {o.reason}" if o.reason else ""),
                          style={"done": "green", "skipped": "dim", "failed": "bold red"}[o.status], markup=False,
                          highlight=False, soft_wrap=True)
            if o.log:
                out.detail(f"         log: {o.log}")

        summary = run_batch(root, jobs=jobs, force=force, since=when, template=template, normative=normative,
                            on_outcome=show, scheduler=scheduler)
        if not (out.quiet or out.json):
            table = Table(title=Text(f"gaittool batch {summary.root}"))
            for col in ("session", "status", "time (s)", "reason / report"):
                table.add_column(col)
            for o in summary.outcomes:  # Text cells: a reason's [brackets] are text, never rich markup
                report = o.reason or (os.path.relpath(o.pdf, o.session) if o.pdf.startswith(o.session) else o.pdf)
                table.add_row(Text(where(o.session)), Text(o.status), Text(f"{o.seconds:.1f}" if o.seconds else ""),
                              Text(report))
            console.print(table)
        out.say(f"{summary.count('done')} done, {summary.count('skipped')} skipped, "
                f"{summary.count('failed')} failed; summary: {summary.summary_file}")
        out.emit("batch", {**summary_fields(summary), "summary_file": summary.summary_file})
        if summary.failed:
            from gaittool.errors import GaitError

            raise GaitError(summary.summary_file, f"{summary.count('failed')} of {len(summary.outcomes)} sessions failed",
                            "see the table above and each failed session's gaittool/batch.log")
