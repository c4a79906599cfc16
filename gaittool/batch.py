"""Batch runs: find every session below a folder, skip the up-to-date ones, report the rest in parallel
processes, go on past failures, and leave a summary (table, JSON file) and a log per session.

A session is a folder with a ``session.toml`` or with trial files including a static trial
(``gaittool.session.discover_trials`` decides the roles). The per-session work is a function
``stage(session_dir, *, template, normative, force, progress) -> Path`` (default
:func:`gaittool.pipeline.report_session`) and the up-to-date test a function
``is_up_to_date(session_dir, *, template, normative) -> bool`` (default
:func:`gaittool.pipeline.session_is_up_to_date`); both can be injected (tests, other pipelines) and
must be picklable (module-level functions) because they run in worker processes.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from gaittool._version import __version__
from gaittool.errors import GaitError, InputError
from gaittool.io.atomic import atomic_write_text
from gaittool.session import OUTPUT_DIR, SESSION_FILE, TrialsConfig, discover_trials

SUMMARY_FILE = "gaittool-batch.json"
LOG_FILE = "batch.log"


@dataclass
class SessionOutcome:
    """What happened to one session: ``status`` is ``"done"``, ``"skipped"`` or ``"failed"``."""

    session: str
    status: str
    reason: str = ""
    seconds: float = 0.0
    pdf: str = ""
    log: str = ""


@dataclass
class BatchSummary:
    """All outcomes of a batch run, plus where the JSON summary was written."""

    root: str
    started: str
    finished: str = ""
    outcomes: list = field(default_factory=list)
    summary_file: str = ""

    def count(self, status: str) -> int:
        return sum(o.status == status for o in self.outcomes)

    @property
    def failed(self) -> bool:
        return self.count("failed") > 0


def is_session_dir(folder: Path) -> bool:
    """Whether ``folder`` is a session: it has a session.toml, or trial files including a static trial."""
    if (folder / SESSION_FILE).is_file():
        return True
    try:
        roles = discover_trials(folder, TrialsConfig())
    except (InputError, OSError):
        return False
    return roles["static"] is not None


def find_sessions(root: str | Path) -> list[Path]:
    """Session folders below ``root`` (``root`` itself included), sorted; output and hidden folders skipped.

    The search does not descend into a session folder.
    """
    root = Path(root)
    if not root.is_dir():
        raise InputError(root, "is not a folder", "give the folder that holds the sessions")
    found = []
    for dirpath, dirnames, _ in os.walk(root):
        here = Path(dirpath)
        if is_session_dir(here):
            found.append(here.resolve())
            dirnames[:] = []
            continue
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".") and d != OUTPUT_DIR)
    return sorted(found)


def _newest_input(session: Path) -> float:
    """Latest modification time (s since the epoch) of the session's own files (outputs excluded)."""
    times = [p.stat().st_mtime for p in session.iterdir() if p.is_file() and not p.name.startswith(".")]
    return max(times, default=0.0)


def _default_stage():
    from gaittool.pipeline import report_session

    return report_session


def _default_up_to_date():
    from gaittool.pipeline import session_is_up_to_date

    return session_is_up_to_date


def _run_one(session: str, stage, template, normative, force: bool, log_path: str) -> SessionOutcome:
    """Worker: run ``stage`` on one session, logging to ``log_path``; never raises for a session failure."""
    stage = stage or _default_stage()
    start = time.perf_counter()
    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "w", encoding="utf-8") as log:
        log.write(f"gaittool {__version__} batch, session {session}, started {_dt.datetime.now().isoformat(timespec='seconds')}\n")

        def progress(message, fraction=None):
            log.write(f"{time.perf_counter() - start:8.2f} s  {message}"
                      + (f" ({100 * fraction:.0f} %)" if fraction is not None else "") + "\n")
            log.flush()

        try:
            pdf = stage(Path(session), template=template, normative=normative, force=force, progress=progress)
        except GaitError as exc:
            log.write(f"FAILED: {exc}\n")
            return SessionOutcome(session, "failed", str(exc), time.perf_counter() - start, log=log_path)
        except Exception as exc:  # a bug in a stage: record it with its traceback and go on with the others
            log.write("FAILED with an internal error:\n" + traceback.format_exc())
            return SessionOutcome(session, "failed", f"internal error: {type(exc).__name__}: {exc}",
                                  time.perf_counter() - start, log=log_path)
        seconds = time.perf_counter() - start
        log.write(f"done in {seconds:.2f} s: {pdf}\n")
    return SessionOutcome(session, "done", "", seconds, str(pdf), log_path)


def _log_path(session: Path) -> str:
    return str(session / OUTPUT_DIR / LOG_FILE)


def run_batch(root: str | Path, *, jobs: int = 1, force: bool = False, since: _dt.datetime | None = None,
              template: str = "clinical", normative: str | Path | None = None,
              stage: Callable | None = None, is_up_to_date: Callable | None = None,
              on_outcome: Callable[[SessionOutcome], None] | None = None,
              scheduler: str | None = None) -> BatchSummary:
    """Report every session below ``root``; returns the summary and writes ``ROOT/gaittool-batch.json``.

    Parameters
    ----------
    root : folder searched by :func:`find_sessions`.
    jobs : number of worker processes (each session runs in a process of its own pool).
    force : rerun sessions that are up to date.
    since : only sessions whose own files changed at or after this time; older ones are skipped.
    template, normative : passed to the stage.
    stage, is_up_to_date : the per-session functions (defaults: ``gaittool.pipeline``'s).
    on_outcome : called in the parent process with each outcome as it arrives (progress display).
    scheduler : address of a Dask distributed scheduler (``tcp://HOST:PORT``): each session is then
        one task on that cluster instead of a local process (``jobs`` is ignored); the workers read
        the sessions by path, so they must see the same shared filesystem (docs/batch.md).

    Notes
    -----
    A session that raises is recorded as failed with the error's sentence, and the others go on.
    A worker process that dies (a crash in native code) breaks the pool; the sessions it left
    unfinished are then rerun one per fresh process, so the crash is pinned to its session.
    """
    root = Path(root).resolve()
    summary = BatchSummary(root=str(root), started=_dt.datetime.now().isoformat(timespec="seconds"))
    sessions = find_sessions(root)
    check = is_up_to_date or (None if force else _default_up_to_date())

    def record(outcome: SessionOutcome):
        summary.outcomes.append(outcome)
        if on_outcome is not None:
            on_outcome(outcome)

    todo = []
    for s in sessions:
        if since is not None and _dt.datetime.fromtimestamp(_newest_input(s)) < since:
            record(SessionOutcome(str(s), "skipped", f"not changed since {since.isoformat(sep=' ')}"))
        elif not force and check(s, template=template, normative=normative):
            record(SessionOutcome(str(s), "skipped", "report up to date"))
        else:
            todo.append(s)

    if scheduler:
        _run_dask(todo, scheduler, stage, template, normative, force, record)
        pending = []
    else:
        pending = _run_pool(todo, max(1, int(jobs)), stage, template, normative, force, record)
    for s in pending:  # the pool broke: one fresh single-worker pool per unfinished session
        left = _run_pool([s], 1, stage, template, normative, force, record)
        for crashed in left:
            record(SessionOutcome(str(crashed), "failed", "the worker process crashed (see the log)",
                                  log=_log_path(crashed)))
    order = {str(s): i for i, s in enumerate(sessions)}
    summary.outcomes.sort(key=lambda o: order.get(o.session, len(order)))
    summary.finished = _dt.datetime.now().isoformat(timespec="seconds")
    summary.summary_file = str(root / SUMMARY_FILE)
    write_summary(summary, summary.summary_file)
    return summary


def _run_pool(todo, jobs, stage, template, normative, force, record) -> list[Path]:
    """Run sessions in a process pool; returns the sessions left unfinished by a broken pool."""
    if not todo:
        return []
    unfinished = list(todo)
    with ProcessPoolExecutor(max_workers=min(jobs, len(todo))) as pool:
        futures = {pool.submit(_run_one, str(s), stage, template, normative, force, _log_path(s)): s for s in todo}
        for fut in as_completed(futures):
            s = futures[fut]
            try:
                outcome = fut.result()
            except BrokenProcessPool:
                continue
            unfinished.remove(s)
            record(outcome)
    return unfinished


def _run_dask(todo, address, stage, template, normative, force, record) -> None:
    """Run sessions as tasks on a Dask distributed cluster, recording each outcome as it finishes.
    A task whose worker died is recorded as failed; the others go on."""
    if not todo:
        return
    try:
        from distributed import Client, as_completed as finished
    except ImportError:
        raise InputError(address, "is a Dask scheduler, but dask.distributed is not installed",
                         "pip install 'gaittool[distributed]', or run with --jobs N on this machine") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(address, f"is a Dask scheduler that cannot be reached ({exc})",
                         "start it (dask scheduler / dask-jobqueue) or check HOST:PORT") from None
    with client:
        futures = {client.submit(_run_one, str(s), stage, template, normative, force, _log_path(s),
                                 key=f"gaittool-{s}", pure=False): s for s in todo}
        for fut in finished(futures):
            s = futures[fut]
            try:
                outcome = fut.result()
            except Exception as exc:  # the worker died or the task was lost: pin it to its session
                outcome = SessionOutcome(str(s), "failed", f"the Dask task failed ({type(exc).__name__}: {exc})",
                                         log=_log_path(s))
            record(outcome)


def write_summary(summary: BatchSummary, path: str | Path) -> Path:
    """The machine-readable summary (JSON): :func:`summary_fields` under a format name and the version."""
    data = {"format": "gaittool batch summary", "gaittool_version": __version__, **summary_fields(summary)}
    atomic_write_text(path, json.dumps(data, indent=1) + "\n")
    return Path(path)


def summary_fields(summary: BatchSummary) -> dict:
    """Root, start and finish times, counts by status, then one entry per session (docs/cli.md)."""
    return {"root": summary.root, "started": summary.started, "finished": summary.finished,
            "counts": {s: summary.count(s) for s in ("done", "skipped", "failed")},
            "sessions": [asdict(o) for o in summary.outcomes]}


def parse_since(text: str) -> _dt.datetime:
    """``--since`` value: an ISO date or date-time (``2026-12-01``, ``2026-12-01T18:00``)."""
    try:
        return _dt.datetime.fromisoformat(text)
    except ValueError:
        raise InputError(None, f"--since {text!r} is not a date", "give an ISO date such as 2026-12-01") from None
