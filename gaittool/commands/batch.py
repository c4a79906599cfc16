"""``gaittool batch ROOT [--jobs N] [--force] [--since DATE]``: nightly reports of every session below ROOT."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``batch`` command to the app."""

    @app.command("batch")
    def batch(
        root: Annotated[Path, typer.Argument(help="Folder below which the sessions are found.")],
        jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="Parallel worker processes.")] = 1,
        force: Annotated[bool, typer.Option("--force", help="Rerun sessions whose report is up to date.")] = False,
        since: Annotated[Optional[str], typer.Option("--since", help="Only sessions changed since this ISO date "
                                                     "(e.g. 2026-12-01).")] = None,
        template: Annotated[str, typer.Option("--template", "-t", help="Template name or .toml file.")] = "clinical",
        normative: Annotated[Optional[Path], typer.Option("--normative", "-n", help="Normative data file.")] = None,
        scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="Dask scheduler address "
                                                         "(tcp://HOST:PORT): run each session as a task on that "
                                                         "cluster; needs gaittool[distributed].")] = None,
    ):
        """Report every session below ROOT in parallel; exit code 1 when any session failed (cron-friendly)."""
        from rich.console import Console
        from rich.table import Table

        from gaittool.batch import parse_since, run_batch
        from gaittool.report.template import load_template

        load_template(template)
        console = Console()
        when = parse_since(since) if since else None

        def show(o):
            console.print(f"{o.status:>7}  {Path(o.session).name}" + (f"  {o.reason}" if o.reason else ""),
                          style={"done": "green", "skipped": "dim", "failed": "bold red"}[o.status], markup=False,
                          soft_wrap=True)

        summary = run_batch(root, jobs=jobs, force=force, since=when, template=template, normative=normative,
                            on_outcome=show, scheduler=scheduler)
        table = Table(title=f"gaittool batch {summary.root}")
        for col in ("session", "status", "time (s)", "reason / report"):
            table.add_column(col)
        for o in summary.outcomes:
            table.add_row(str(Path(o.session).relative_to(summary.root)) if o.session != summary.root else ".",
                          o.status, f"{o.seconds:.1f}" if o.seconds else "",
                          o.reason or (str(Path(o.pdf).relative_to(o.session)) if o.pdf.startswith(o.session) else o.pdf))
        console.print(table)
        console.print(f"{summary.count('done')} done, {summary.count('skipped')} skipped, "
                      f"{summary.count('failed')} failed; summary: {summary.summary_file}", markup=False, soft_wrap=True)
        if summary.failed:
            from gaittool.errors import GaitError

            raise GaitError(summary.summary_file, f"{summary.count('failed')} of {len(summary.outcomes)} sessions failed",
                            "see the table above and each failed session's gaittool/batch.log")
