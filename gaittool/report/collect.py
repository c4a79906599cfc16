"""Finding a session's trial results on disk (``SESSION/gaittool/TRIAL.mox`` + sidecar) for reports and
normative builds."""
from __future__ import annotations

from pathlib import Path

from gaittool.errors import InputError
from gaittool.session import OUTPUT_DIR


def results_files(source: str | Path) -> list[Path]:
    """The .mox results files of a source: a .mox (or its sidecar) itself, or a session folder's
    ``gaittool/`` outputs (or .mox files directly in the folder), sorted by name."""
    source = Path(source)
    if source.is_file():
        return [source]
    if not source.is_dir():
        raise InputError(source, "does not exist", "give a session folder or a TRIAL.mox results file")
    for folder in (source / OUTPUT_DIR, source):
        found = sorted(folder.glob("*.mox")) if folder.is_dir() else []
        if found:
            return found
    raise InputError(source, f"has no results (.mox) in {OUTPUT_DIR}/",
                     "run `gaittool report` or `gaittool solve` and `gaittool events` on it first")


def collect_results(source: str | Path) -> list:
    """Every TrialResults of a source (see :func:`results_files`), read with ``results.store.read_results``."""
    from gaittool.results.store import read_results

    return [read_results(p) for p in results_files(source)]
