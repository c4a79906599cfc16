"""The session tree that ``gaittool browse`` shows: plain data found on disk, no textual.

:func:`discover` turns a path (a session folder, a folder of sessions, a ``SESSION/gaittool``
results folder or one results file) into a :class:`BrowseTree` using only directory listings and
``stat`` calls, so the first screen appears at once; :func:`read_trial` then reads one trial's
results (``TRIAL.mox`` + ``TRIAL.gaittool.json``) with the results store, in the app's thread
worker. A result is *stale* when an input it was computed from (the trial's C3D/TRC/D-Flow file or
``session.toml``) is newer than the results file: the pipeline would recompute it.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Sequence

from gaittool.errors import GaitError, InputError
from gaittool.data import TrialResults
from gaittool.session import OUTPUT_DIR as RESULTS_DIR  # the pipeline's outputs folder (DESIGN.md §1)
from gaittool.session import TRIAL_SUFFIXES as INPUT_SUFFIXES  # trial recordings: C3D, TRC, D-Flow .txt/.tsv
from gaittool.io.trial import file_hash
#: Suffix of the results sidecar next to ``TRIAL.mox``.
SIDECAR_SUFFIX = ".gaittool.json"
#: Folder depth below a "folder of sessions" searched for sessions (patient/visit layouts).
MAX_DEPTH = 2


@dataclass(frozen=True)
class TrialEntry:
    """One trial's results as found on disk (or given in memory).

    Attributes
    ----------
    key : str
        Unique id in the tree, ``"<session>/<trial>"``.
    session : str
        Name of the session it belongs to.
    name : str
        Trial name (the results file stem).
    path : Path or None
        The results file (``.mox``, or the sidecar where there is no ``.mox``); None in memory.
    results : TrialResults or None
        Results given in memory (then nothing is read from disk).
    stale : str
        Why the result is out of date ("" when it is current).
    """

    key: str
    session: str
    name: str
    path: Path | None = None
    results: TrialResults | None = None
    stale: str = ""


@dataclass(frozen=True)
class SessionEntry:
    """One session folder and the trial results inside it.

    Attributes
    ----------
    name : str
        Folder name (relative to the browsed root where it is below it).
    path : Path
        The session folder (the one ``gaittool report`` takes).
    trials : tuple of TrialEntry
    report : Path or None
        The newest PDF report in ``SESSION/gaittool/``, if any.
    note : str
        Something to tell about the session as a whole ("no results yet ...").
    """

    name: str
    path: Path
    trials: tuple[TrialEntry, ...] = ()
    report: Path | None = None
    note: str = ""


@dataclass(frozen=True)
class BrowseTree:
    """Everything the browser lists: sessions, their trials, and where they came from
    (``root``, and ``extra_roots`` for the further paths of ``gaittool browse A B``)."""

    root: Path
    sessions: tuple[SessionEntry, ...] = field(default_factory=tuple)
    extra_roots: tuple[Path, ...] = ()

    def trial(self, key: str) -> TrialEntry | None:
        """The trial with this key, or None."""
        for session in self.sessions:
            for trial in session.trials:
                if trial.key == key:
                    return trial
        return None

    def session_of(self, key: str) -> SessionEntry | None:
        """The session holding the trial (or named) ``key``, or None."""
        for session in self.sessions:
            if session.name == key or any(t.key == key for t in session.trials):
                return session
        return None

    @property
    def trials(self) -> tuple[TrialEntry, ...]:
        """All trials, session by session."""
        return tuple(t for s in self.sessions for t in s.trials)


def discover(path: str | os.PathLike) -> BrowseTree:
    """Find the sessions and trial results below ``path`` (no results are read).

    Parameters
    ----------
    path : str or PathLike
        A session folder (trial recordings, ``session.toml`` and/or a ``gaittool/`` results
        folder), a folder of session folders (searched ``MAX_DEPTH`` levels down), a
        ``SESSION/gaittool`` folder, or one ``TRIAL.mox`` / ``TRIAL.gaittool.json`` file.

    Returns
    -------
    BrowseTree
        Sessions sorted by name, trials sorted by name.

    Raises
    ------
    InputError
        When ``path`` does not exist, is a file that is not a results file, or holds no session.
    """
    root = Path(path).expanduser()
    if not root.exists():
        raise InputError(root, "does not exist", "give a session folder, a folder of sessions or a TRIAL.mox file")
    root = root.resolve()
    if root.is_file():
        return _tree_from_file(root)
    if root.name == RESULTS_DIR and _result_stems(root):
        return BrowseTree(root=root, sessions=(_session(root.parent, root.parent.name),))
    if _is_session(root):
        return BrowseTree(root=root, sessions=(_session(root, root.name),))
    found = sorted(_find_sessions(root, depth=1), key=lambda p: str(p))
    if not found:
        raise InputError(root, "holds no gait session (no gaittool/ results folder, session.toml or "
                         "C3D/TRC trials, here or two levels down)",
                         "give a session folder, a folder of sessions or a TRIAL.mox file")
    return BrowseTree(root=root, sessions=tuple(_session(p, p.relative_to(root).as_posix()) for p in found))


def merge_trees(trees: Sequence[BrowseTree]) -> BrowseTree:
    """One tree listing the sessions of several (``gaittool browse A B``), in order.

    A session name already used by an earlier tree gets `` (2)``, `` (3)``... appended, and its
    trial keys follow, so that two visits of one patient, both named ``overground``, stay apart.
    """
    if len(trees) == 1:
        return trees[0]
    used: set[str] = set()
    sessions = []
    for tree in trees:
        for session in tree.sessions:
            name, n = session.name, 1
            while name in used:
                n += 1
                name = f"{session.name} ({n})"
            used.add(name)
            if name != session.name:
                trials = tuple(replace(t, key=f"{name}/{t.name}", session=name) for t in session.trials)
                session = replace(session, name=name, trials=trials)
            sessions.append(session)
    return BrowseTree(root=trees[0].root, sessions=tuple(sessions), extra_roots=tuple(t.root for t in trees[1:]))


def tree_from_results(results: Sequence[TrialResults], *, session: str = "memory",
                      path: str | os.PathLike = ".") -> BrowseTree:
    """A one-session tree over results already in memory (scripts, notebooks, tests)."""
    trials = tuple(TrialEntry(key=f"{session}/{r.name}", session=session, name=r.name,
                              path=Path(r.path) if r.path else None, results=r) for r in results)
    return BrowseTree(root=Path(path), sessions=(SessionEntry(name=session, path=Path(path), trials=trials),))


def read_trial(entry: TrialEntry) -> TrialResults:
    """The results of one trial: the in-memory object, or read from its file by the results store.

    Raises
    ------
    InputError
        When the entry has neither results nor a file, or the file is unreadable (the store's
        :class:`~gaittool.errors.GaitError` passes through unchanged).
    """
    if entry.results is not None:
        return entry.results
    if entry.path is None:
        raise InputError(entry.key, "has no results file", "run `gaittool report` on its session")
    from gaittool.results.store import read_results  # lazy: keeps `gaittool browse` start fast

    return read_results(entry.path)


def rediscover(tree: BrowseTree) -> BrowseTree:
    """Discover again what ``tree`` was made from (after a pipeline run wrote new results).

    A tree built in memory (:func:`tree_from_results`) is returned unchanged.
    """
    if all(t.results is not None for t in tree.trials) and tree.trials:
        return tree
    for root in (tree.root, *tree.extra_roots):
        if not root.exists():
            raise InputError(root, "is no longer there", "check the folder and start `gaittool browse` again")
    return merge_trees([discover(root) for root in (tree.root, *tree.extra_roots)])


# ---------------------------------------------------------------------------------------------
def _tree_from_file(path: Path) -> BrowseTree:
    name = path.name
    if not (name.endswith(".mox") or name.endswith(SIDECAR_SUFFIX)):
        raise InputError(path, "is not a results file (TRIAL.mox or TRIAL.gaittool.json)",
                         "give a results file, a session folder or a folder of sessions")
    stem = name[: -len(SIDECAR_SUFFIX)] if name.endswith(SIDECAR_SUFFIX) else path.stem
    session_dir = path.parent.parent if path.parent.name == RESULTS_DIR else path.parent
    session_name = session_dir.name
    entry = TrialEntry(key=f"{session_name}/{stem}", session=session_name, name=stem, path=path,
                       stale=_stale_reason(path, session_dir, stem))
    return BrowseTree(root=path, sessions=(SessionEntry(name=session_name, path=session_dir, trials=(entry,),
                                                        report=_newest_report(path.parent)),))


def _is_session(folder: Path) -> bool:
    if (folder / "session.toml").is_file():
        return True
    results = folder / RESULTS_DIR
    if results.is_dir() and _result_stems(results):
        return True
    try:
        # a .txt/.tsv alone does not make a session: any notes file would
        return any(p.suffix.lower() in (".c3d", ".trc") and p.is_file() for p in folder.iterdir())
    except OSError:
        return False


def _find_sessions(folder: Path, *, depth: int) -> Iterable[Path]:
    try:
        children = sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))
    except OSError:
        return
    for child in children:
        if child.name == RESULTS_DIR:
            continue
        if _is_session(child):
            yield child
        elif depth < MAX_DEPTH:
            yield from _find_sessions(child, depth=depth + 1)


def _result_stems(results_dir: Path) -> dict[str, Path]:
    """Trial stem -> results file (the .mox, else the sidecar) in a ``gaittool/`` folder."""
    stems: dict[str, Path] = {}
    try:
        names = sorted(p.name for p in results_dir.iterdir() if p.is_file() and not p.name.startswith("."))
    except OSError:
        return stems
    for name in names:
        if name.endswith(SIDECAR_SUFFIX):
            stems.setdefault(name[: -len(SIDECAR_SUFFIX)], results_dir / name)
    for name in names:
        if name.endswith(".mox"):
            stems[name[:-4]] = results_dir / name
    return dict(sorted(stems.items()))


def _session(folder: Path, name: str) -> SessionEntry:
    results_dir = folder / RESULTS_DIR
    stems = _result_stems(results_dir) if results_dir.is_dir() else {}
    trials = tuple(TrialEntry(key=f"{name}/{stem}", session=name, name=stem, path=path,
                              stale=_stale_reason(path, folder, stem)) for stem, path in stems.items())
    note = "" if trials else "no results yet: press r to run the report"
    return SessionEntry(name=name, path=folder, trials=trials,
                        report=_newest_report(results_dir) if results_dir.is_dir() else None, note=note)


def _newest_report(results_dir: Path) -> Path | None:
    try:
        pdfs = [p for p in results_dir.iterdir() if p.suffix.lower() == ".pdf" and p.is_file()]
    except OSError:
        return None
    return max(pdfs, key=lambda p: p.stat().st_mtime) if pdfs else None


def _stale_reason(result: Path, session_dir: Path, stem: str) -> str:
    """Why ``result`` is out of date, from file times: an input newer than it, or ""."""
    try:
        made = result.stat().st_mtime
    except OSError as exc:
        return f"cannot stat the results file ({exc.strerror})"
    sidecar = result.with_name(stem + SIDECAR_SUFFIX)
    if result.suffix == ".mox" and not sidecar.exists():
        return f"{sidecar.name} is missing (events, cycles and quality are unknown)"
    candidates = [session_dir / f"{stem}{suffix}" for suffix in INPUT_SUFFIXES]
    candidates += [session_dir / f"{stem}{suffix.upper()}" for suffix in INPUT_SUFFIXES]
    candidates.append(session_dir / "session.toml")
    for candidate in candidates:
        try:
            changed = candidate.stat().st_mtime
        except OSError:
            continue
        if changed > made:
            return f"{candidate.name} changed after these results were written: re-run the report"
    return ""


def provenance_stale(results: TrialResults, session_dir: Path | None) -> str:
    """Why ``results`` are out of date by their provenance, or "".

    Stale when another gaittool version wrote them, or when an input they record (path ->
    SHA-256) still exists and its contents have changed. Input paths are tried as written, then
    relative to the session folder, then by file name in the session folder; an input that cannot
    be found is not judged (the session may have been moved).
    """
    from gaittool._version import __version__

    version = results.provenance.gaittool_version
    if version and version != __version__:
        return f"written by gaittool {version}, this is gaittool {__version__}: re-run the report"
    for name, digest in results.provenance.inputs.items():
        if not isinstance(digest, str) or not digest:
            continue
        found = _find_input(Path(name), session_dir)
        if found is None:
            continue
        try:
            actual = file_hash(found)
        except OSError:
            continue
        if actual != digest.split(":", 1)[-1].lower():
            return f"input {found.name} has changed since these results were written: re-run the report"
    return ""


def pipeline_stale(session_dir: Path | None, trial_name: str, cache: dict) -> str:
    """Whether the session pipeline would recompute this trial, by its own test, or "".

    Uses :func:`gaittool.pipeline.trial_is_up_to_date` (input and model hashes, options, version)
    for the walking trial named ``trial_name`` of the session; a folder the pipeline cannot load
    as a session, or a trial it does not list as walking, is not judged (""). ``cache`` keeps, per
    folder, the verdict on every walking trial across the trials of one scan (the session, its
    model and its hashes are read once).
    """
    if session_dir is None or not session_dir.is_dir():
        return ""
    from gaittool import pipeline
    from gaittool.session import load_session

    if session_dir not in cache:
        try:
            session = load_session(session_dir)
            current = pipeline.trials_up_to_date(session, pipeline.session_options(session))
            cache[session_dir] = {Path(p).stem: ok for p, ok in current.items()}
        except GaitError:
            cache[session_dir] = None
    if cache[session_dir] is None or trial_name not in cache[session_dir]:
        return ""
    if cache[session_dir][trial_name]:
        return ""
    return "the pipeline would recompute it (its inputs, model or options changed): re-run the report"


def _find_input(path: Path, session_dir: Path | None) -> Path | None:
    candidates = [path]
    if session_dir is not None and not path.is_absolute():
        candidates.append(session_dir / path)
    if session_dir is not None:
        candidates.append(session_dir / path.name)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return None


def normative_for_browse(option: str | os.PathLike | None):
    """The normative set the browser draws and flags with, from ``--normative FILE|none``.

    ``None`` (no option): gaittool's default set; ``"none"``: no normative data; anything else:
    a file in any form :func:`gaittool.gait.normative_import.import_normative` reads. Called in the
    load worker: importing ``gaittool.gait`` takes about a second.

    Raises
    ------
    InputError
        When the file cannot be read as normative data.
    """
    from gaittool.gait import normative as norm_module
    from gaittool.gait.normative_import import import_normative

    if option is None:
        return norm_module.load_default()
    if str(option).strip().lower() == "none":
        return None
    return import_normative(Path(option).expanduser())


def describe_error(exc: BaseException) -> str:
    """One line for an error row: the GaitError sentence, or the type and message of anything else."""
    if isinstance(exc, GaitError):
        return str(exc)
    return f"unexpected {type(exc).__name__}: {exc} (a bug in the reader; please report it)"
