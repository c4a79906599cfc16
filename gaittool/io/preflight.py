"""The pre-flight check of a trial file, as plain data (``gaittool inspect`` prints it, ``gaittool init``
reads it): rate, frames, HBM markers found and missing with their gaps, plates, events, subject,
the file's axes; what an OpenSim ``.mot`` and a D-Flow record-module file are.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.io.dflow import read_dflow_record
from gaittool.io.frame import axis_name
from gaittool.io.labels import HBM_MARKERS, stand_in_warnings
from gaittool.io.plates import plate_loads
from gaittool.io.read import read_trial
from gaittool.runs import true_runs


def _longest_gap(valid: np.ndarray) -> int:
    """Longest run of False in a (T,) boolean vector: the longest gap, frames."""
    return max((stop - start for start, stop in true_runs(~valid)), default=0)


def inspect_trial(path: str | Path, *, label_map=None, vertical=None, forward=None, grf=None) -> dict:
    """The pre-flight summary of one trial as plain data (what ``inspect --json`` prints).

    Keys: file, rate_hz, frames, duration_s, up_axis, forward_axis, rotation, markers
    (per HBM name: file label, % valid, longest gap in frames; missing names listed),
    other_markers, plates (name, type, size m, peak vertical force N), events, subject, belts.
    """
    t = read_trial(path, label_map=label_map, vertical=vertical, forward=forward, grf=grf)
    R = t.rotation
    markers = {}
    for name in HBM_MARKERS:
        if name in t.markers:
            valid = np.isfinite(t.markers[name]).all(axis=1)
            markers[name] = {"label": t.original_labels.get(name, name),
                             "valid_pct": round(100.0 * valid.mean(), 1) if len(valid) else 0.0,
                             "longest_gap_frames": _longest_gap(valid)}
    plates = []
    for p in t.force_plates:
        w = plate_loads(p, point_rate=t.rate)
        edges = np.linalg.norm(np.diff(np.vstack([p.corners, p.corners[:1]]), axis=0), axis=1)
        fz = w["force"][:, 2]
        plates.append({"name": p.name, "type": p.type, "size_m": [round(float(edges[0]), 3), round(float(edges[1]), 3)],
                       "peak_vertical_force_n": round(float(np.nanmax(fz)), 1) if len(fz) else 0.0})
    return {
        "file": str(path), "rate_hz": t.rate, "frames": t.n_frames, "duration_s": round(t.n_frames / t.rate, 3),
        "up_axis": axis_name(R[2]), "forward_axis": axis_name(R[0]), "rotation": R.round(6).tolist(),
        "markers": markers, "missing_markers": [n for n in HBM_MARKERS if n not in t.markers],
        "other_markers": sorted(k for k in t.markers if k not in HBM_MARKERS),
        "plates": plates,
        "events": [{"label": e.label, "side": e.side, "time_s": round(e.time, 4)} for e in t.events],
        "subject": t.subject,
        "belts": {k: round(float(np.nanmean(v)), 3) for k, v in t.belt_speeds.items()},
        "stand_ins": stand_in_warnings(t.original_labels),
    }


def _mot_header(path: Path) -> list[str]:
    """Column names of an OpenSim .mot/.sto file (the line after ``endheader``)."""
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.strip().lower() == "endheader":
                    return next(fh, "").split()
    except OSError as exc:
        raise InputError(path, f"cannot be read ({exc.strerror})", "check the file and its permissions") from None
    return []


def mot_trial(path: str | Path) -> Path:
    """The TRC trial whose force file an OpenSim ``.mot`` is, or an InputError saying what it is instead."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "does not exist", "check the file name and folder")
    columns = _mot_header(path)
    if not any("force" in c.lower() for c in columns):
        kind = "an OpenSim motion (coordinates) file" if columns else "not an OpenSim .mot file with an endheader line"
        raise InputError(path, f"is {kind}, not ground reaction forces; gaittool reads .mot files only as "
                         "the force file of a TRC trial", "inspect the trial's .trc (forces in NAME_grf.mot beside it)")
    stem = path.stem[:-4] if path.stem.lower().endswith("_grf") else path.stem
    trc = path.with_name(stem + ".trc")
    if not trc.is_file() or not path.stem.lower().endswith("_grf"):
        raise InputError(path, f"is an OpenSim force file whose TRC trial {stem}.trc is not beside it",
                         f"put the markers in {stem}.trc and name the forces {stem}_grf.mot")
    return trc


def inspect_record(path: str | Path) -> dict:
    """The summary of a D-Flow record-module file: duration, mean belt speeds and events."""
    r = read_dflow_record(path)
    return {"file": str(path), "kind": "D-Flow record module", "duration_s": round(float(r.time[-1] - r.time[0]), 3),
            "rows": int(len(r.time)), "belts": {k: round(float(np.nanmean(v)), 3) for k, v in r.speeds.items()},
            "events": [{"label": lab, "time_s": round(t, 4)} for lab, t in r.events]}
