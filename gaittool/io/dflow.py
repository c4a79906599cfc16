"""Motek D-Flow exports: the mocap-module TSV and the record-module file.

Mocap module (``mocap-module-NNN.txt``; the CSU HBM test file ``rawdata.txt``):
tab-separated, one header line (optionally starting with ``%``, names possibly
padded with spaces), columns ``TimeStamp``, optional ``FrameNumber``, markers as
``NAME.PosX/PosY/PosZ`` in metres in D-Flow's Y-up lab frame, and force plates
as ``FPn.ForX/Y/Z`` (N), ``FPn.MomX/Y/Z`` (N·m about the lab origin, as the
HBM 2-D analysis ``leg2d.m`` applies them "to foot at global origin") and
optionally ``FPn.CopX/Y/Z`` (m). D-Flow ≥ 3.16 writes a missing marker as
0.000000: all written components zero is NaN here. Timestamps jitter and
stack up, so frames are placed by ``FrameNumber`` (missing frames become NaN
rows) and the rate comes from frame numbers over elapsed time; the timestamps
are kept in ``Trial.timestamps``. A 2-D export (no ``PosZ`` / ``ForZ`` anywhere)
gets 0 for the absent components (the sagittal plane).

Record module (``record-module-NNN.txt``): ``Time LeftBeltSpeed RightBeltSpeed``
rows with ``# EVENT X - COUNT n`` comment blocks; belt speeds become
``Trial.belt_speeds`` (interpolated onto the mocap timestamps, same D-Flow clock)
and each event an :class:`~gaittool.io.trial.Event` at the time of the next row.

Force plates are type 0 (:func:`gaittool.io.mot.lab_force_plate`) at the marker rate.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.io.frame import canonical_frame, rotate
from gaittool.io.labels import apply_label_map
from gaittool.io.plausibility import check_marker_units, check_unique_labels, first_non_number
from gaittool.io.mot import lab_force_plate, rotate_plate
from gaittool.io.trial import Event, Trial, file_hash

_MARKER = re.compile(r"^(?P<name>.+)\.Pos(?P<ax>[XYZ])$", re.IGNORECASE)
_PLATE = re.compile(r"^(?P<name>FP\d+)\.(?P<kind>For|Mom|Cop)(?P<ax>[XYZ])$", re.IGNORECASE)
_EVENT = re.compile(r"^#\s*EVENT\s+(?P<label>\S+)\s+-\s+COUNT", re.IGNORECASE)


@dataclass(frozen=True)
class DFlowRecord:
    """A D-Flow record-module file: times (s, D-Flow clock), belt speeds (m/s) and events."""

    time: np.ndarray
    speeds: dict[str, np.ndarray] = field(default_factory=dict)
    events: tuple[tuple[str, float], ...] = ()


def _split(line: str, sep: str | None) -> list[str]:
    return [s.strip() for s in (line.split(sep) if sep else line.split())]


def read_dflow_record(path: str | Path) -> DFlowRecord:
    """Read a record-module file (or a two-column ``time, belt speed`` CSV) into a DFlowRecord.

    Columns named ``LeftBeltSpeed`` / ``RightBeltSpeed`` give ``speeds["left"]`` /
    ``["right"]``; a single speed column gives ``speeds["belt"]``.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "does not exist", "check the file name and folder")
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    sep = "," if any("," in ln for ln in lines[:3]) else "\t" if any("\t" in ln for ln in lines[:3]) else None
    header: list[str] | None = None
    rows: list[list[float]] = []
    pending: list[str] = []
    events: list[tuple[str, float]] = []
    for ln in lines:
        s = ln.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _EVENT.match(s)
            if m:
                pending.append(m.group("label"))
            continue
        parts = _split(s, sep)
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            if header is None and not rows:
                header = parts
                continue
            raise InputError(path, f"has a row that is not numbers: {s[:40]!r}", "repair or re-export the record file") from None
        rows.append(vals)
        for label in pending:
            events.append((label, vals[0]))
        pending = []
    if not rows:
        raise InputError(path, "has no data rows", "export the D-Flow record module again")
    width = len(rows[0])
    if any(len(r) != width for r in rows):
        raise InputError(path, "has rows of different lengths", "repair or re-export the record file")
    data = np.array(rows)
    names = [h.lower() for h in (header or [])]
    speeds: dict[str, np.ndarray] = {}
    for j, n in enumerate(names):
        if "left" in n and "speed" in n:
            speeds["left"] = data[:, j]
        elif "right" in n and "speed" in n:
            speeds["right"] = data[:, j]
    if not speeds and width == 2:
        speeds["belt"] = data[:, 1]
    return DFlowRecord(time=data[:, 0], speeds=speeds, events=tuple(events))


def _numbers(path: Path, rows: list[list[str]], width: int) -> np.ndarray:
    """(rows, width) float64 from split text rows; empty fields are NaN."""
    bad = next((k for k, r in enumerate(rows) if len(r) != width), None)
    if bad is not None:
        raise InputError(path, f"has {len(rows[bad])} columns on data row {bad + 1} but {width} in its header",
                         "repair or re-export the D-Flow file")
    text = np.char.strip(np.array(rows, dtype=str))
    try:
        return np.where(text == "", "nan", text).astype(float)
    except ValueError:
        raise InputError(path, f"has {first_non_number(text)}, which is not a number",
                         "repair or re-export the D-Flow file") from None


def _plate_column(column, cj: dict[str, int], key: str, T: int) -> np.ndarray:
    """A plate channel on the frame grid, 0 where absent (2-D export) or missing."""
    return np.nan_to_num(column(cj[key])) if key in cj else np.zeros(T)


def _rate_from(frames: np.ndarray, times: np.ndarray) -> float:
    span = times[-1] - times[0]
    if not span > 0:
        return 0.0
    rate = (frames[-1] - frames[0]) / span
    return float(round(rate)) if abs(rate - round(rate)) < 0.01 * rate else float(rate)


def _markers(path: Path, comps: dict[str, dict[str, int]], column, T: int, three_d: bool) -> dict[str, np.ndarray]:
    """Marker name -> (T, 3) m in the file's axes from its ``NAME.PosX/Y/Z`` columns (``comps``: name ->
    axis -> column index; 2-D files get Z = 0); a frame written as all zeros is missing (NaN)."""
    raw: dict[str, np.ndarray] = {}
    need = "XYZ" if three_d else "XY"
    for name, cj in comps.items():
        miss = [a for a in need if a not in cj]
        if miss:
            raise InputError(path, f"has marker {name} without its {name}.Pos{miss[0]} column",
                             "export all marker coordinates from D-Flow")
        xyz = np.stack([column(cj[a]) if a in cj else np.zeros(T) for a in "XYZ"], axis=1)
        written = np.stack([column(cj[a]) for a in "XYZ" if a in cj], axis=1)
        xyz[np.all(written == 0.0, axis=1)] = np.nan
        raw[name] = xyz
    if not raw:
        raise InputError(path, "has no NAME.PosX marker columns", "export the D-Flow mocap module with markers")
    return raw


def _plate(path: Path, name: str, cj: dict[str, int], column, T: int, three_d: bool, rate: float):
    """One plate's ForcePlate (lab frame, Y up) from its ``NAME.ForX ... MomZ`` (and ``CopX..Z``) columns;
    without COP columns the COP on the floor (y = 0) from the moments about the lab origin."""
    req = ["ForX", "ForY", "ForZ", "MomX", "MomY", "MomZ"] if three_d else ["ForX", "ForY", "MomZ"]
    miss = [k for k in req if k not in cj]
    if miss:
        raise InputError(path, f"has force plate {name} without its {name}.{miss[0]} column",
                         "export all force and moment columns of the plate from D-Flow")
    F = np.stack([_plate_column(column, cj, k, T) for k in ("ForX", "ForY", "ForZ")], axis=1)
    M = np.stack([_plate_column(column, cj, k, T) for k in ("MomX", "MomY", "MomZ")], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        if all(f"Cop{a}" in cj for a in "XYZ"):
            cop = np.stack([column(cj[f"Cop{a}"]) for a in "XYZ"], axis=1)
        else:  # COP on the floor (y = 0) from moments about the lab origin: Mz = px Fy, Mx = -pz Fy
            cop = np.stack([M[:, 2] / F[:, 1], np.zeros(T), -M[:, 0] / F[:, 1]], axis=1)
    cop[~(np.abs(F[:, 1]) > 20.0)] = np.nan
    T_free = M - np.cross(np.nan_to_num(cop), F)
    return lab_force_plate(F, cop, T_free, analog_rate=rate, name=name, up_axis=1)


def _record(path: Path, record, grid_t: np.ndarray) -> tuple[dict[str, np.ndarray], list[Event]]:
    """Belt speeds on the mocap time grid and the events of the record-module file (``record``, else
    ``record-module-NNN.txt`` beside a ``mocap-module-NNN.txt``); none without one."""
    if record is None and "mocap-module" in path.name:
        guess = path.with_name(path.name.replace("mocap-module", "record-module"))
        record = guess if guess.is_file() else None
    belts: dict[str, np.ndarray] = {}
    events: list[Event] = []
    if record is not None:
        rec = read_dflow_record(record)
        for key, v in rec.speeds.items():
            belts[key] = np.interp(grid_t, rec.time, v)
        events = [Event(label=lab, side="", time=float(t - grid_t[0]), method="file") for lab, t in rec.events]
    return belts, events


def read_dflow(
    path: str | Path,
    *,
    record: str | Path | None = None,
    label_map: dict[str, str] | None = None,
    vertical: str | None = None,
    forward: str | None = None,
) -> Trial:
    """Read a D-Flow mocap-module TSV (plus its record-module file) into a canonical-frame Trial.

    Parameters
    ----------
    path : str or Path
        The mocap TSV.
    record : str or Path, optional
        The record-module file; default: ``record-module-NNN.txt`` beside a
        ``mocap-module-NNN.txt``, where it exists.
    label_map : dict, optional
        User ``{file label: HBM name}``.
    vertical, forward : str, optional
        Overrides (file axes); D-Flow is Y-up, which is also the fallback hint.

    Raises
    ------
    InputError
        Missing or empty file, no TimeStamp column, a marker or plate missing a
        component column, or a row that is not numbers.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "does not exist", "check the file name and folder")
    lines = [ln for ln in path.read_text(encoding="utf-8", errors="replace").splitlines() if ln.strip()]
    if len(lines) < 2:
        raise InputError(path, "is empty or has no data rows", "export the D-Flow mocap module again")
    names = [s.strip() for s in lines[0].lstrip("%").split("\t")]
    lower = [n.lower() for n in names]
    if "timestamp" not in lower:
        raise InputError(path, "has no TimeStamp column in its header", "export the D-Flow mocap module with its TimeStamp column")
    data = _numbers(path, [ln.split("\t") for ln in lines[1:]], len(names))
    times = data[:, lower.index("timestamp")]
    if "framenumber" in lower:
        fn = data[:, lower.index("framenumber")].astype(np.int64)
        fn, first = np.unique(fn, return_index=True)  # stacked duplicates: keep the first
        data, times = data[first], times[first]
    else:
        fn = np.arange(len(data))
    rate = _rate_from(fn.astype(float), times)
    if not rate > 0:
        raise InputError(path, "has timestamps that do not increase", "repair or re-export the D-Flow file")
    T = int(fn[-1] - fn[0] + 1)
    slot = fn - fn[0]
    grid_t = np.interp(np.arange(T), slot, times)

    def column(j: int) -> np.ndarray:
        out = np.full(T, np.nan)
        out[slot] = data[:, j]
        return out

    three_d = any(n.lower().endswith(".posz") or n.lower().endswith(".forz") for n in names)
    comps: dict[str, dict[str, int]] = {}
    plates_c: dict[str, dict[str, int]] = {}
    for j, n in enumerate(names):
        if (m := _MARKER.match(n)):
            comps.setdefault(m.group("name"), {})[m.group("ax").upper()] = j
        elif (m := _PLATE.match(n)):
            plates_c.setdefault(m.group("name").upper(), {})[m.group("kind").capitalize() + m.group("ax").upper()] = j
    raw = _markers(path, comps, column, T, three_d)
    twice = next((n for n in names if names.count(n) > 1 and _MARKER.match(n)), None)
    if twice is not None:
        raise InputError(path, f"has the column {twice} twice, so one marker was relabelled by mistake",
                         "rename the wrong marker in D-Flow and export again")
    check_unique_labels(list(raw), path, label_map)
    check_marker_units(raw, path, unit="m", fix="D-Flow writes marker positions in metres: export them in "
                                                "metres (or divide the NAME.PosX/Y/Z columns by 1000)")

    markers, original = apply_label_map(raw, label_map)
    plates = [_plate(path, name, cj, column, T, three_d, rate) for name, cj in sorted(plates_c.items())]

    info = canonical_frame(markers, vertical=vertical, forward=forward,
                           plate_corners=[p.corners for p in plates], screen_up="+Y", source=str(path))
    R = info.rotation
    markers = {k: rotate(R, v) for k, v in markers.items()}
    plates = [rotate_plate(p, R) for p in plates]

    belts, events = _record(path, record, grid_t)
    return Trial(markers=markers, rate=rate, timestamps=grid_t, analog_rate=rate if plates else 0.0,
                 force_plates=tuple(plates), events=tuple(events), belt_speeds=belts, rotation=R,
                 source=str(path), source_hash=file_hash(path), original_labels=original)
