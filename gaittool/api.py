"""The Python API for notebooks and scripts: load a trial's results, run the pipeline, build the
per-cycle feature table. The command line is a thin shell over these functions (docs/api.md).

    >>> import gaittool
    >>> trial = gaittool.load("SESSION/gaittool/walk01.mox")
    >>> trial["Rotation LKneeFlex"].shape, trial.unit("Rotation LKneeFlex"), trial.rate
    >>> df = trial.to_pandas()                      # time index, "label [unit]" columns
    >>> gaittool.run("SESSION")                     # calibrate, solve, events, report
    >>> rows = gaittool.features(["ROOT"])          # one dict per gait cycle
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaittool.data import TrialResults
from gaittool.errors import GaitError, InputError


@dataclass(frozen=True)
class TrialData:
    """One trial's results as NumPy arrays: time series with names, units and rate, events, cycles.

    Attributes
    ----------
    name : trial name;  rate : Hz;  time : (T,) s
    series : dict label -> (T,) float64, in the unit of ``units[label]`` (NaN where missing)
    units : dict label -> unit;  events : tuple of Event;  cycles : tuple of Cycle
    parameters : dict name -> {side: (mean, sd, n)} in SI (``gait/parameters.py``)
    results : the underlying :class:`TrialResults` (sidecar, normalised cycles per channel)
    """

    name: str
    rate: float
    time: np.ndarray
    series: dict
    units: dict
    events: tuple
    cycles: tuple
    parameters: dict
    results: TrialResults

    def __getitem__(self, label: str) -> np.ndarray:
        try:
            return self.series[label]
        except KeyError:
            raise KeyError(f"{self.name} has no channel {label!r}; see .labels") from None

    @property
    def labels(self) -> list[str]:
        return list(self.series)

    def unit(self, label: str) -> str:
        return self.units[label]

    def normalised(self, label: str) -> np.ndarray:
        """(n, 101) the channel over its side's valid gait cycles, 0..100 % (empty when none)."""
        ch = self.results.channels[label]
        return np.empty((0, 101)) if ch.cycles is None else np.asarray(ch.cycles)

    def to_pandas(self):
        """A pandas DataFrame: index ``time [s]``, one column ``"<label> [<unit>]"`` per series."""
        try:
            import pandas as pd
        except ImportError as exc:
            raise InputError("pandas", "is not installed", "pip install pandas, or use .series") from exc
        frame = pd.DataFrame({f"{k} [{self.units[k]}]": v for k, v in self.series.items()},
                             index=pd.Index(self.time, name="time [s]"))
        return frame


def load(path: str | Path) -> TrialData:
    """A trial's results (``TRIAL.mox`` with its sidecar, or a raw trial's results by its session's
    trial file name) as :class:`TrialData`."""
    from gaittool.results.store import read_results

    path = Path(path)
    if path.suffix.lower() != ".mox":
        candidate = path.parent / "gaittool" / f"{path.stem}.mox"
        if not candidate.is_file():
            raise InputError(path, "has no results yet", f"run `gaittool solve {path.parent}` first")
        path = candidate
    results = read_results(path)
    timed = {k: ch for k, ch in results.channels.items() if ch.rate > 0 and len(ch.data) > 1}
    if not timed:
        raise InputError(path, "holds no time series", "solve the trial again")
    rate = float(next(iter(timed.values())).rate)
    n = max(len(ch.data) for ch in timed.values())
    series = {k: np.asarray(ch.data, float) for k, ch in timed.items() if len(ch.data) == n}
    params = {name: {s: tuple(v) for s, v in by_side.items()}
              for name, by_side in results.sidecar.get("parameters", {}).items()}
    return TrialData(results.name, rate, np.arange(n) / rate, series, {k: timed[k].unit for k in series},
                     results.events, results.cycles, params, results)


def run(session: str | Path, *, report: bool = True, force: bool = False, template: str = "clinical",
        progress: Callable[[str, float], None] | None = None):
    """Run the pipeline on a session folder from Python: every out-of-date stage, then (``report``)
    the PDF. Returns the PDF path, or with ``report=False`` the per-trial outputs of the solve."""
    from gaittool import pipeline

    kwargs = {"progress": progress} if progress else {}
    if report:
        return pipeline.report_session(session, template=template, force=force, **kwargs)
    return pipeline.solve_session(session, force=force, **kwargs)


def session_features(session_dir: str | Path, *, kinds: Iterable[str] | None = None, force: bool = False) -> list[dict]:
    """The feature rows of every walking trial of one session, solving the trials whose results are
    missing or stale first (the same up-to-date test as ``gaittool batch``)."""
    from gaittool import pipeline
    from gaittool.results.features import DEFAULT_KINDS, cycle_rows
    from gaittool.results.store import read_results
    from gaittool.session import load_session

    session = load_session(session_dir)
    options = pipeline.session_options(session)
    current = {} if force else pipeline.trials_up_to_date(session, options)
    stale = [p for p in session.walking if not current.get(Path(p))]
    if stale:
        pipeline.solve_session(session, trials=stale, force=force)
    subject = str(session.subject.get("name") or session.subject.get("id") or "")
    rows = []
    for mox in pipeline.results_paths(session):
        rows += cycle_rows(read_results(mox), subject=subject, session=session.folder.name,
                           kinds=tuple(kinds) if kinds else DEFAULT_KINDS)
    return rows


def features(paths: Iterable[str | Path], *, kinds: Iterable[str] | None = None, force: bool = False,
             on_session: Callable[[Path, str, str], None] | None = None) -> tuple[list[dict], list[tuple[Path, str]]]:
    """Feature rows of every session at or below ``paths`` (``gaittool batch``'s discovery), going on
    past a failed session: ``(rows, failures)`` with failures as ``(session, sentence)``.
    ``on_session(session, status, detail)`` is called as each session finishes."""
    from gaittool.batch import find_sessions

    rows: list[dict] = []
    failures: list[tuple[Path, str]] = []
    for root in paths:
        sessions = find_sessions(root)
        if not sessions:
            raise InputError(root, "holds no session", "give a session folder or a folder of sessions")
        for folder in sessions:
            try:
                new = session_features(folder, kinds=kinds, force=force)
            except GaitError as exc:
                failures.append((folder, str(exc)))
                if on_session:
                    on_session(folder, "failed", str(exc))
                continue
            rows += new
            if on_session:
                on_session(folder, "done", f"{len(new)} cycles")
    return rows, failures
