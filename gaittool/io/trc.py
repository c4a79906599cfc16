"""TRC marker files (OpenSim, Motion Analysis) into a canonical-frame Trial.

Layout (OpenSim's ``subject01_walk1.trc``)::

    PathFileType  4  (X/Y/Z)  name.trc
    DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames
    60.00    60.00      151       41         mm    60.00        1                  151
    Frame#  Time  R.ASIS      L.ASIS ...
                  X1 Y1 Z1    X2 Y2 Z2 ...
    (optional blank line)
    1  0.000000  608.66 1072.71 157.44 ...

Tab-separated; a missing marker is an empty field (or NaN); the ``Units`` value
(mm, cm, m) scales to metres. Forces come from an OpenSim .mot beside it
(:func:`gaittool.io.mot.read_grf_mot`), rotated with the markers.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.io.frame import canonical_frame, rotate
from gaittool.io.labels import apply_label_map
from gaittool.io.plausibility import check_marker_units, check_unique_labels, first_non_number
from gaittool.io.mot import lab_force_plate, read_grf_mot_timed, rotate_plate
from gaittool.io.trial import Trial, file_hash

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


def read_trc(
    path: str | Path,
    *,
    label_map: dict[str, str] | None = None,
    vertical: str | None = None,
    forward: str | None = None,
    grf: str | Path | None = None,
) -> Trial:
    """Read a TRC file (and optionally its OpenSim GRF .mot) into a canonical-frame Trial.

    Parameters
    ----------
    path : str or Path
    label_map : dict, optional
        User ``{file label: HBM name}``; wins over the built-in aliases.
    vertical, forward : str, optional
        Override the detected up axis / direction of progression (file axes).
    grf : str or Path, optional
        OpenSim ground-reaction .mot whose plates become type-0 force plates.

    Returns
    -------
    Trial
        Markers (T, 3) m; ``timestamps`` from the Time column; plates from ``grf``.

    Raises
    ------
    InputError
        Missing or empty file, a header without DataRate/NumMarkers/Units, or rows
        whose field count does not match the marker count.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "does not exist", "check the file name and folder")
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    if len(lines) < 5 or not lines[0].strip():
        raise InputError(path, "is empty or has no TRC header",
                         "export the markers again as a TRC file (5 header lines, then data)")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    meta = {k.strip(): v.strip() for k, v in zip(keys, vals)}
    try:
        rate = float(meta["DataRate"])
        n_markers = int(float(meta["NumMarkers"]))
    except (KeyError, ValueError):
        raise InputError(path, "lacks a numeric DataRate or NumMarkers on its 3rd line",
                         "export the markers again as a TRC file") from None
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(path, f"has DataRate {meta['DataRate']!r} on its 3rd line, not a positive rate in Hz",
                         "write the capture rate (e.g. 100) under DataRate or export the markers again")
    unit = meta.get("Units", "mm").strip().lower()
    if unit not in _UNITS:
        raise InputError(path, f"has Units {meta.get('Units')!r}, not mm, cm or m", "export the markers in mm or m")
    scale = _UNITS[unit]
    names = [s.strip() for s in lines[3].split("\t")[2:]]
    labels = [s for s in names if s][:n_markers]
    if len(labels) != n_markers:
        raise InputError(path, f"names {len(labels)} markers on its 4th line but NumMarkers says {n_markers}",
                         "repair the header or export the markers again")
    rows = [ln.rstrip("\r\n").split("\t") for ln in lines[5:] if ln.strip()]
    if not rows:
        raise InputError(path, "has a header but no data rows", "export the markers again with their frames")
    width = 2 + 3 * n_markers
    _check_complete(path, meta, rows, width, text_ends_in_newline=path.read_bytes()[-1:] in (b"\n", b"\r"))
    if any(len(r) > width and any(v.strip() for v in r[width:]) for r in rows):
        raise InputError(path, f"has data rows with more than the {width} fields of {n_markers} markers",
                         "repair or re-export the TRC file")
    text = np.char.strip(np.array([(r + [""] * (width - len(r)))[:width] for r in rows], dtype=str))
    try:
        data = np.where(text == "", "nan", text).astype(float)
    except ValueError:
        raise InputError(path, f"has {first_non_number(text)}, which is not a number",
                         "repair or re-export the TRC file") from None
    times = data[:, 1]
    xyz = data[:, 2:].reshape(len(data), n_markers, 3) * scale
    check_unique_labels(labels, path, label_map)
    raw = {lab: xyz[:, i].copy() for i, lab in enumerate(labels)}
    for v in raw.values():
        v[np.all(v == 0.0, axis=1)] = np.nan
    check_marker_units(raw, path, unit=unit, fix="write the unit the markers were recorded in under Units "
                                                 "on the 3rd line (mm, cm or m)")
    markers, original = apply_label_map(raw, label_map)
    plates, t_grf = read_grf_mot_timed(grf) if grf is not None else ((), 0.0)
    info = canonical_frame(markers, vertical=vertical, forward=forward,
                           plate_corners=[p.corners for p in plates], screen_up="+Y", source=str(path))
    R = info.rotation
    markers = {k: rotate(R, v) for k, v in markers.items()}
    plates = tuple(rotate_plate(p, R) for p in plates)
    if plates:
        t0 = times[0] if np.isfinite(times[0]) else 0.0
        plates = tuple(_align(p, t0 - t_grf, len(data), rate) for p in plates)
    return Trial(markers=markers, rate=rate, timestamps=times if np.isfinite(times).all() else None,
                 analog_rate=plates[0].analog_rate if plates else 0.0, force_plates=plates, rotation=R,
                 source=str(path), source_hash=file_hash(path), original_labels=original)


def _check_complete(path: Path, meta: dict, rows: list[list[str]], width: int, *, text_ends_in_newline: bool) -> None:
    """Refuse a TRC with fewer data rows than its NumFrames, or whose last row is cut off (a truncated copy)."""
    try:
        n_frames = int(float(meta.get("NumFrames", "")))
    except ValueError:
        n_frames = None
    if n_frames is not None and len(rows) < n_frames:
        raise InputError(path, f"has {len(rows)} data rows where its header says NumFrames {n_frames}, "
                               "so it looks truncated", "copy the file again or export the markers again")
    if not text_ends_in_newline and len(rows[-1]) < width:
        raise InputError(path, f"ends inside data row {len(rows)} ({len(rows[-1])} of {width} fields), "
                               "so it looks truncated", "copy the file again or export the markers again")


def _align(plate, offset: float, n_frames: int, rate: float):
    """Crop a .mot plate to start at the TRC's first frame (``offset`` s after its own first row) and span its frames."""
    lf = plate.lab_forces
    start = int(round(offset * plate.analog_rate))
    ratio = plate.analog_rate / rate
    stop = start + int(round(n_frames * ratio))
    sl = slice(max(start, 0), stop)
    return lab_force_plate(lf["force"][sl], lf["cop"][sl], lf["free_moment"][sl],
                           analog_rate=plate.analog_rate, name=plate.name, up_axis=2)
