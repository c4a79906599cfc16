"""C3D files: read into a canonical :class:`~gaittool.io.trial.Trial`, write one back (ezc3d).

Reading takes the parameters from ezc3d and the data section from :mod:`gaittool.io.c3d_data` (NumPy).

Axis convention: axis 0 is the frame (marker frames T or analog samples Ta).
Everything leaves this module in SI units in gaittool's canonical frame (Z up,
X forward, Y left; see :mod:`gaittool.io.frame`); ezc3d dicts never leave it.

Quirks handled on reading (each checked against the files in ../shared/data):

* ``POINT:UNITS`` ``mm``/``cm``/``m`` (missing: mm); ``POINT:SCALE`` applies
  to integer files, float files store the values themselves.
* ``Subject:`` label prefixes are stripped; labels are mapped onto HBM-Gait names
  (:mod:`gaittool.io.labels`).
* A point with a negative residual or exactly (0, 0, 0) is missing: NaN.
* Points listed in ``POINT:ANGLES/FORCES/MOMENTS/POWERS/SCALARS/REACTIONS/MODELED_MARKERS``
  are model outputs, not markers: they stay out of ``Trial.markers`` and are
  returned by :func:`read_c3d_model_outputs`. Unlabelled Vicon points (``*12``) are dropped.
* Analog values: ``(raw − |ANALOG:OFFSET|) · ANALOG:SCALE · ANALOG:GEN_SCALE``, as ezc3d gives them.
* ``FORCE_PLATFORM`` types 2, 3 and 4; type 5 (8 Kistler channels, 6 x 8
  ``CAL_MATRIX``, which ezc3d cannot compute) is converted to a type-2 plate,
  ``[F; M_o] = CAL · ch``; an all-zero ``CAL_MATRIX`` is None; plates whose
  corners and channels are all zero (empty plate entries) are skipped; any other type
  (6, 7, 11, 12, 21 ...) is an :class:`~gaittool.errors.InputError` naming it.
  Plate data are made SI: type-2 moment channels in N·m, the moment rows of a
  type-4 calibration matrix scaled so that ``cal @ channels`` gives N and N·m,
  corners (canonical frame) and ``ORIGIN`` (plate frame, as stored) in m.
* ``EVENT`` group: ``CONTEXTS`` Left/Right, labels Foot Strike/Foot Off (and the
  Visual3D ``LHS/LTO/LON/LOFF`` spellings), times made relative to the first frame.
* ``PROCESSING`` (Vicon ``Bodymass``, ``Height``, ``LKneeWidth`` ...; Qualisys
  ``Weight``, ``Knee width left`` ...): subject parameters in SI (kg, m); zeros are absent.
* Analog channels ``Belt.Speed.Left`` / ``Belt.Speed.Right`` (m/s) become ``Trial.belt_speeds``.
"""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.io.atomic import atomic_path
from gaittool.io.c3d_data import decodable, parameters_only, read_data
from gaittool.io.c3d_header import read_c3d_layout
from gaittool.io.frame import canonical_frame, rotate
from gaittool.io.labels import apply_label_map, strip_prefix
from gaittool.io.plausibility import check_marker_units, check_unique_labels
from gaittool.io.trial import Event, ForcePlate, Trial, file_hash

SUPPORTED_PLATE_TYPES = (2, 3, 4)
"""FORCE_PLATFORM:TYPE values a ForcePlate carries (type 5 is converted to type 2 on reading)."""
MODEL_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS", "MODELED_MARKERS")
"""POINT parameters that list model outputs (not markers)."""
"""Vertical force (N) below which the centre of pressure is undefined (NaN)."""

_LENGTH_UNITS = {"mm": 1e-3, "millimeter": 1e-3, "millimetre": 1e-3, "cm": 1e-2, "m": 1.0,
                 "meter": 1.0, "metre": 1.0, "meters": 1.0, "metres": 1.0}
_BELT_LABELS = {"BELT.SPEED.LEFT": "left", "BELT.SPEED.RIGHT": "right", "BELT.SPEED": "belt"}
_CANONICAL_TAG = ("GAITTOOL", "FRAME", "canonical")

# PROCESSING parameter name (upper-cased, no spaces/underscores) -> (subject key, scale to SI or None for mm/m guess)
_SUBJECT_PARAMS = {
    "BODYMASS": ("mass", 1.0), "WEIGHT": ("mass", 1.0), "MASS": ("mass", 1.0),
    "HEIGHT": ("height", None),
    "LKNEEWIDTH": ("left_knee_width", 1e-3), "LEFTKNEEWIDTH": ("left_knee_width", 1e-3),
    "KNEEWIDTHLEFT": ("left_knee_width", 1e-3),
    "RKNEEWIDTH": ("right_knee_width", 1e-3), "RIGHTKNEEWIDTH": ("right_knee_width", 1e-3),
    "KNEEWIDTHRIGHT": ("right_knee_width", 1e-3),
    "LANKLEWIDTH": ("left_ankle_width", 1e-3), "LEFTANKLEWIDTH": ("left_ankle_width", 1e-3),
    "ANKLEWIDTHLEFT": ("left_ankle_width", 1e-3),
    "RANKLEWIDTH": ("right_ankle_width", 1e-3), "RIGHTANKLEWIDTH": ("right_ankle_width", 1e-3),
    "ANKLEWIDTHRIGHT": ("right_ankle_width", 1e-3),
    "LLEGLENGTH": ("left_leg_length", 1e-3), "LEFTLEGLENGTH": ("left_leg_length", 1e-3),
    "LEGLENGTHLEFT": ("left_leg_length", 1e-3),
    "RLEGLENGTH": ("right_leg_length", 1e-3), "RIGHTLEGLENGTH": ("right_leg_length", 1e-3),
    "LEGLENGTHRIGHT": ("right_leg_length", 1e-3),
    "LEGLENGTH": ("leg_length", 1e-3),
    "MARKERDIAMETER": ("marker_diameter", 1e-3),
}


# ----------------------------------------------------------------------------------------- helpers
def _ezc3d(p: Path):
    """``ezc3d.c3d(p)``, with every ezc3d failure as one InputError naming the file."""
    import ezc3d

    try:
        return ezc3d.c3d(str(p), extract_forceplat_data=False)
    except (RuntimeError, ValueError, IndexError, OverflowError, MemoryError, TypeError, OSError) as exc:
        msg = str(exc).strip().splitlines()[0][:120] if str(exc).strip() else type(exc).__name__
        if "bad_alloc" in msg or isinstance(exc, MemoryError):
            raise InputError(p, "is corrupt: one of its counts asks for more memory than any trial needs",
                             "re-export the trial from the capture software") from None
        raise InputError(p, f"is truncated or corrupt and ezc3d cannot read it ({msg})",
                         "re-export the trial from the capture software") from None


def _load(path: str | Path) -> dict:
    """A C3D's ``{"parameters", "header"}`` (ezc3d's), ``"points"`` (N, T, 3) in file units with NaN
    where the residual is negative, and ``"analogs"`` (C, Ta) scaled.

    Intel files: ezc3d parses the header and parameters of a data-free copy and the data
    section is decoded with NumPy (:mod:`gaittool.io.c3d_data`, a fraction of ezc3d's memory
    and time); other processors, unsigned analog data and files whose copy ezc3d cannot
    read (corrupt ones, which then get ezc3d's error on the file itself) go through ezc3d whole.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(p, "does not exist", "check the file name and folder")
    layout = read_c3d_layout(p)  # bounded check of the counts against the file size before ezc3d allocates
    c = None
    if layout.processor == 84 and layout.n_frames:
        try:
            c = parameters_only(p, layout, _ezc3d)
        except InputError:
            c = None  # ezc3d reads the copy differently from the layout (a corrupt file): let it read the file
    if c is not None and decodable(layout, c["parameters"]):
        points, analogs = read_data(p, layout, c["parameters"])
        return {"parameters": c["parameters"], "header": c["header"], "points": points, "analogs": analogs}
    c = _ezc3d(p)
    pts = np.asarray(c["data"]["points"], dtype=float)  # (4, N, T)
    analogs = np.asarray(c["data"]["analogs"], dtype=float)
    return {"parameters": c["parameters"], "header": c["header"], "points": np.transpose(pts[:3], (1, 2, 0)),
            "analogs": analogs[0] if analogs.ndim == 3 else np.zeros((0, 0))}


def _parsed(path: Path, group: str, fn, *args):
    """``fn(*args)``, with a parameter array of the wrong size or type (a corrupt group) as one InputError."""
    try:
        return fn(*args)
    except (ValueError, IndexError, TypeError) as exc:
        raise InputError(path, f"has {group} parameters of inconsistent sizes or types ({exc})",
                         "re-export the trial from the capture software") from None


def _pvalue(params, group: str, name: str, default=None):
    g = params[group] if group in params else None
    if g is None or name not in g:
        return default
    return g[name]["value"]


def _strings(params, group: str, name: str) -> list[str]:
    """A CHAR parameter with its continuation parameters (LABELS, LABELS2, ...)."""
    out: list[str] = []
    v = _pvalue(params, group, name)
    if v is None:
        return out
    out.extend(str(s) for s in v)
    k = 2
    while (v := _pvalue(params, group, f"{name}{k}")) is not None:
        out.extend(str(s) for s in v)
        k += 1
    return out


def _length_scale(params, source) -> float:
    units = _pvalue(params, "POINT", "UNITS")
    if not units or not str(units[0]).strip():
        return 1e-3
    u = str(units[0]).strip().lower()
    if u not in _LENGTH_UNITS:
        raise InputError(source, f"has POINT:UNITS {units[0]!r}, which is not a length unit",
                         "re-export the trial with marker units mm or m")
    return _LENGTH_UNITS[u]


def _moment_scale(unit: str, length_scale: float) -> float:
    """Factor to N·m of a moment channel from its unit string (N·mm, N·m, or the point unit)."""
    u = unit.strip().lower().replace(" ", "").replace("·", "").replace("*", "").replace(".", "")
    if u.endswith("mm"):
        return 1e-3
    if u in ("nm", "newtonmeter", "newtonmetre"):
        return 1.0
    return length_scale


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        if n in seen:
            seen[n] += 1
            out.append(f"{n}.{seen[n]}")
        else:
            seen[n] = 1
            out.append(n)
    return out


# ------------------------------------------------------------------------------------ force plates
# exponent (p of x, q of y) of each FPCOPPOLY term in the Δx and Δy polynomials
_COP_POLY_PQ = ((3, 4), (3, 2), (3, 0), (1, 4), (1, 2), (1, 0), (4, 3), (2, 3), (0, 3), (4, 1), (2, 1), (0, 1))


def _read_plates(params, analogs: np.ndarray, units: list[str], length_scale: float, rate_a: float,
                 source) -> tuple[list[ForcePlate], set[int]]:
    """Force plates of the FORCE_PLATFORM group (file frame) and the analog channels they use."""
    used = _pvalue(params, "FORCE_PLATFORM", "USED")
    if used is None or int(np.ravel(used)[0]) == 0:
        return [], set()
    n = int(np.ravel(used)[0])
    types = np.ravel(_pvalue(params, "FORCE_PLATFORM", "TYPE", np.zeros(n))).astype(int)
    corners = np.asarray(_pvalue(params, "FORCE_PLATFORM", "CORNERS", np.zeros((3, 4, n))), dtype=float)
    corners = corners.reshape(3, 4, -1)
    origins = np.asarray(_pvalue(params, "FORCE_PLATFORM", "ORIGIN", np.zeros((3, n))), dtype=float).reshape(3, -1)
    channel = np.asarray(_pvalue(params, "FORCE_PLATFORM", "CHANNEL", np.zeros((6, n))), dtype=int)
    channel = channel.reshape(channel.shape[0], -1)
    cal = _pvalue(params, "FORCE_PLATFORM", "CAL_MATRIX")
    cal = None if cal is None or np.size(cal) == 0 else np.asarray(cal, dtype=float)
    poly = _pvalue(params, "FORCE_PLATFORM", "FPCOPPOLY")
    poly = None if poly is None or np.size(poly) == 0 else np.reshape(poly, -1, order="F")
    zero_p = np.ravel(_pvalue(params, "FORCE_PLATFORM", "ZERO", np.zeros(2))).astype(int)
    zero = (int(zero_p[0]), int(zero_p[1])) if len(zero_p) >= 2 else (0, 0)
    plates: list[ForcePlate] = []
    taken: set[int] = set()
    n_ch = analogs.shape[0]
    for i in range(n):
        if i >= len(types) or i >= corners.shape[2] or i >= channel.shape[1]:
            raise InputError(source, f"has FORCE_PLATFORM:USED = {n} but parameters for fewer plates",
                             "re-export the trial with complete force-plate parameters")
        typ = int(types[i])
        c = corners[:, :, i].T * length_scale
        idx = channel[:, i]
        if not np.any(c) and not np.any(idx > 0):
            continue  # empty plate entry (e.g. Cortex static trials)
        if typ not in SUPPORTED_PLATE_TYPES + (5,):
            raise InputError(source, f"has force plate {i + 1} of FORCE_PLATFORM:TYPE {typ}, which gaittool "
                                     "cannot convert (types 2, 3, 4 and 5 only)",
                             "re-export the plates as type 2 (forces and moments) from the capture software")
        k = 8 if typ in (3, 5) else 6
        listed = idx[idx > 0]
        if len(listed) < k:
            raise InputError(source, f"has force plate {i + 1} of FORCE_PLATFORM:TYPE {typ}, which needs {k} "
                                     f"analog channels, but FORCE_PLATFORM:CHANNEL lists {len(listed)} "
                                     f"({listed.tolist()})",
                             "set the plate's TYPE to match its channels (2 or 4 for 6, 3 for 8) and export again")
        if n_ch == 0:
            raise InputError(source, f"has {n} force plates but no analog data (ANALOG:RATE {rate_a:g} Hz)",
                             "re-export the trial with its analog (force plate) data and ANALOG:RATE")
        idx = idx[:k] - 1
        if np.any(idx < 0) or np.any(idx >= n_ch):
            raise InputError(source, f"has force plate {i + 1} with FORCE_PLATFORM:CHANNEL {(idx + 1).tolist()} "
                                     f"outside the {n_ch} analog channels",
                             "re-export the trial with its force-plate channels")
        ch = analogs[idx].T.astype(float)
        ch_units = tuple(units[j] if j < len(units) else "" for j in idx)
        cal_i = None
        if cal is not None and cal.ndim == 3 and cal.shape[2] > i:
            m = cal[:, :, i]
            if np.any(m):
                cal_i = m.copy()
        if typ == 5:  # 8 Kistler channels through a 6 x 8 matrix: [F; M_o] = CAL ch, stored as type 2
            if cal is None or cal.ndim != 3 or cal.shape[:2] != (6, 8) or cal.shape[2] <= i or not np.any(cal[:, :, i]):
                raise InputError(source, f"has type-5 force plate {i + 1} without a 6 x 8 FORCE_PLATFORM:CAL_MATRIX",
                                 "re-export the trial with the plate's calibration matrix")
            ch = ch @ cal[:, :, i].T
            ch[:, 3:6] *= length_scale
            typ, cal_i, ch_units = 2, None, ("N", "N", "N", "N.m", "N.m", "N.m")
        if typ == 4 and cal_i is None:
            if cal is not None and cal.ndim == 3 and cal.shape[2] > i:
                raise InputError(source, f"has type-4 force plate {i + 1} with an all-zero FORCE_PLATFORM:CAL_MATRIX",
                                 "re-export the trial with the plate's calibration matrix")
            if _pvalue(params, "FORCE_PLATFORM", "CAL_MATRIX") is None:
                raise InputError(source, f"has type-4 force plate {i + 1} but no FORCE_PLATFORM:CAL_MATRIX",
                                 "re-export the trial with the plate's calibration matrix")
            cal_i = np.eye(6)  # an empty matrix (Motion Analysis): channels are already calibrated, as ezc3d assumes
        if typ == 2:
            ms = np.array([_moment_scale(u, length_scale) for u in ch_units[3:6]])
            ch[:, 3:6] *= ms
            ch_units = ch_units[:3] + ("N.m",) * 3
        elif typ == 4:
            cal_i = cal_i[:6, :6].copy()
            cal_i[3:6] *= _moment_scale(ch_units[3], length_scale)
        kw = dict(type=typ, corners=c, origin=origins[:, i] * length_scale, channels=ch, analog_rate=rate_a,
                  cal_matrix=cal_i, zero=zero, units=ch_units, name=f"FP{i + 1}")
        if typ == 3 and poly is not None and len(poly) >= 12 * (i + 1) and np.any(poly[12 * i: 12 * i + 12]):
            scale = np.array([length_scale ** (1 - p - q) for p, q in _COP_POLY_PQ])
            plates.append(ForcePlate(**kw, cop_poly=poly[12 * i: 12 * i + 12] * scale))
        else:
            plates.append(ForcePlate(**kw))
        taken.update(int(j) for j in idx)
    return plates, taken


# ------------------------------------------------------------------------------------------ events
_V3D_EVENT = re.compile(r"^([LR])(HS|TO|FS|FO|ON|OFF)$", re.IGNORECASE)
_V3D_LABEL = {"HS": "Foot Strike", "FS": "Foot Strike", "TO": "Foot Off", "FO": "Foot Off"}
# Visual3D's force-based ON/OFF events keep their own label (e.g. "LON"), with the side set.


def _read_events(params, first_time: float) -> tuple[Event, ...]:
    labels = _strings(params, "EVENT", "LABELS")
    if not labels:
        return ()
    contexts = _strings(params, "EVENT", "CONTEXTS")
    times = [np.asarray(_pvalue(params, "EVENT", "TIMES", np.zeros((2, 0))), dtype=float).reshape(2, -1)]
    while (more := _pvalue(params, "EVENT", f"TIMES{len(times) + 1}")) is not None:  # > 255 events (write_c3d)
        times.append(np.asarray(more, dtype=float).reshape(2, -1))
    times = np.concatenate(times, axis=1)
    used = _pvalue(params, "EVENT", "USED")
    n = min(len(labels), times.shape[1], int(np.ravel(used)[0]) if used is not None else len(labels))
    events: list[Event] = []
    for i in range(n):
        label = labels[i].strip()
        ctx = contexts[i].strip().lower() if i < len(contexts) else ""
        side = "L" if ctx.startswith("l") else "R" if ctx.startswith("r") else ""
        m = _V3D_EVENT.match(label)
        if m:
            side = m.group(1).upper()
            label = _V3D_LABEL.get(m.group(2).upper(), label.upper())
        elif label.lower() in ("foot strike", "foot off"):
            label = label.title()
        t = 60.0 * times[0, i] + times[1, i] - first_time
        events.append(Event(label=label, side=side, time=float(t), method="file"))
    events.sort(key=lambda e: (e.time, e.side, e.label))
    return tuple(events)


# ----------------------------------------------------------------------------------------- subject
#: Words of marker-set / model names that some systems write into SUBJECTS:NAMES instead of the subject
#: (Cortex/Visual3D: "IORlower_ISB" in the Fukuchi 2018 treadmill data; Vicon keeps them in MARKER_SETS).
_MARKER_SET_WORDS = re.compile(r"(^|[\s_\-.])(ISB|IOR\w*|PiG|PlugInGait\w*|Plug-in|CGM\w*|HelenHayes|"
                               r"markerset|MarkerSet|lowerbody|upperbody|fullbody)($|[\s_\-.])", re.IGNORECASE)


def _is_marker_set_name(name: str, marker_sets: set) -> bool:
    """Whether a SUBJECTS:NAMES entry is the name of a marker set or model rather than of a person."""
    return name.lower() in marker_sets or bool(_MARKER_SET_WORDS.search(name))


def _read_subject(params) -> dict:
    subject: dict = {}
    names = _strings(params, "SUBJECTS", "NAMES")
    marker_sets = {m.strip().lower() for m in _strings(params, "SUBJECTS", "MARKER_SETS")}
    if names and names[0].strip() and not _is_marker_set_name(names[0].strip(), marker_sets):
        subject["name"] = names[0].strip()
    if "PROCESSING" not in params:
        return subject
    for key, entry in params["PROCESSING"].items():
        if key == "__METADATA__":
            continue
        norm = re.sub(r"[\s_]", "", key).upper()
        if norm not in _SUBJECT_PARAMS:
            continue
        v = entry["value"]
        if isinstance(v, list) or np.size(v) == 0:
            continue
        x = float(np.ravel(v)[0])
        if not np.isfinite(x) or x <= 0:
            continue  # Qualisys writes 0 for "not measured"
        name, scale = _SUBJECT_PARAMS[norm]
        if scale is None:  # Height: Vicon in mm, Qualisys in m
            scale = 1.0 if x < 3.0 else 1e-3
        subject.setdefault(name, x * scale)
    if "leg_length" in subject:
        ll = subject.pop("leg_length")
        subject.setdefault("left_leg_length", ll)
        subject.setdefault("right_leg_length", ll)
    return subject


# -------------------------------------------------------------------------------------------- read
def _point_table(c, source):
    """Labels (prefix-stripped, unique), (N, T, 3) points in file units and frame, and the model-output names."""
    params = c["parameters"]
    raw = _strings(params, "POINT", "LABELS")
    pts = c["points"]  # (N, T, 3)
    n = pts.shape[0]
    if len(raw) < n:
        raw = raw + [f"unlabeled_{i}" for i in range(len(raw), n)]
    labels = _unique([strip_prefix(s) for s in raw[:n]])
    model: set[str] = set()
    for g in MODEL_OUTPUT_GROUPS:
        model.update(strip_prefix(s) for s in _strings(params, "POINT", g) if s.strip())
    return labels, pts, model


def read_c3d(
    path: str | Path,
    *,
    label_map: dict[str, str] | None = None,
    vertical: str | None = None,
    forward: str | None = None,
) -> Trial:
    """Read a C3D file into a canonical-frame Trial (SI units, HBM marker names, NaN for missing).

    Parameters
    ----------
    path : str or Path
    label_map : dict, optional
        User ``{file label: HBM name}`` (session.toml ``[labels]``), wins over the built-in aliases.
    vertical, forward : str, optional
        Override the detected up axis and direction of progression (file axes, ``"y"``, ``"-x"``).

    Returns
    -------
    Trial
        Markers (T, 3) m, plates with corners in m, events in s from the first frame,
        subject parameters in kg and m, ``rotation`` file -> canonical.

    Raises
    ------
    InputError
        Missing, truncated or non-C3D file; unsupported plate type; inconsistent parameters.
    """
    path = Path(path)
    c = _load(path)
    params = c["parameters"]
    header = c["header"]
    rate = float(header["points"]["frame_rate"])
    if not rate > 0:
        raise InputError(path, f"has a point rate of {rate} Hz", "re-export the trial with its POINT:RATE")
    ls = _length_scale(params, path)
    labels, pts, model = _point_table(c, path)
    xyz = pts  # (N, T, 3), the reader's own array: scaled in place
    xyz[np.all(xyz == 0.0, axis=2)] = np.nan
    xyz *= ls
    raw_markers = {lab: xyz[i] for i, lab in enumerate(labels)
                   if lab not in model and not lab.startswith("*")}
    check_unique_labels([strip_prefix(s) for s in _strings(params, "POINT", "LABELS")[: len(labels)]
                         if strip_prefix(s) not in model], path, label_map)
    units = _pvalue(params, "POINT", "UNITS")
    tagged = _strings(params, _CANONICAL_TAG[0], _CANONICAL_TAG[1])
    written_by_gaittool = bool(tagged) and tagged[0].strip().lower() == _CANONICAL_TAG[2]
    check_marker_units(raw_markers, path, unit=str(units[0]).strip() if units and str(units[0]).strip() else "mm",
                       fix="set POINT:UNITS to the unit the capture system wrote, or re-export the trial",
                       size=not written_by_gaittool)
    markers, original = apply_label_map(raw_markers, label_map)

    # analogs and plates (file frame)
    analogs = c["analogs"]
    rate_a = float(header["analogs"]["frame_rate"]) if analogs.shape[0] else 0.0
    if analogs.shape[0] and analogs.shape[1] and not rate_a > 0:
        raise InputError(path, f"has {analogs.shape[0]} analog channels but ANALOG:RATE {rate_a:g} Hz",
                         "set ANALOG:RATE to the analog sampling rate (a multiple of the marker rate) and export again")
    a_labels = _strings(params, "ANALOG", "LABELS")
    a_labels = [s.strip() for s in a_labels] + [f"analog_{i}" for i in range(len(a_labels), analogs.shape[0])]
    a_units = [s.strip() for s in _strings(params, "ANALOG", "UNITS")]
    plates, taken = _parsed(path, "FORCE_PLATFORM", _read_plates, params, analogs, a_units, ls, rate_a, path)
    free = [i for i in range(analogs.shape[0]) if i not in taken]
    names = _unique([a_labels[i] for i in free])
    other: dict[str, np.ndarray] = {}
    belts: dict[str, np.ndarray] = {}
    T = pts.shape[1]
    ratio = max(int(round(rate_a / rate)), 1) if rate_a else 1
    for i, name in zip(free, names):
        key = name.upper().replace(" ", "")
        if key in _BELT_LABELS:
            if analogs.shape[1] >= T * ratio:  # mean over each frame's analog samples
                speed = analogs[i, : T * ratio].reshape(T, ratio).mean(axis=1)
            else:
                speed = np.interp(np.arange(T) / rate, np.arange(analogs.shape[1]) / rate_a, analogs[i])
            belts[_BELT_LABELS[key]] = speed
        else:
            other[name] = analogs[i].copy()

    # canonical frame
    y_screen = _strings(params, "POINT", "Y_SCREEN")
    if written_by_gaittool and vertical is None and forward is None:
        R = np.eye(3)
    else:
        R = canonical_frame(markers, vertical=vertical, forward=forward,
                            plate_corners=[p.corners for p in plates],
                            screen_up=y_screen[0] if y_screen else None, source=str(path)).rotation
    markers = {k: rotate(R, v) for k, v in markers.items()}
    plates = [replace(p, corners=rotate(R, p.corners)) for p in plates]

    first_frame = int(header["points"]["first_frame"])
    events = _parsed(path, "EVENT", _read_events, params, first_frame / rate)
    return Trial(
        markers=markers, rate=rate, analogs=other, analog_rate=rate_a, force_plates=tuple(plates),
        events=events, belt_speeds=belts, subject=_parsed(path, "PROCESSING", _read_subject, params), rotation=R,
        source=str(path), source_hash=file_hash(path), original_labels=original,
    )


def read_c3d_model_outputs(path: str | Path) -> dict[str, np.ndarray]:
    """Model outputs stored as C3D points (angles, forces, moments, powers, modelled markers).

    Returns ``{label (prefix stripped): (T, 3) float64}`` in the units and frame as
    stored (no rotation, no unit conversion): Plug-in Gait / pyCGM2 angles in deg,
    forces N/kg, moments N·mm/kg, powers W/kg (in Z), although their unit
    parameters say N, Nmm, W (see ../shared/data/SOURCES.md). NaN where the
    residual is negative.
    """
    c = _load(path)
    labels, pts, model = _point_table(c, path)
    return {lab: pts[i].copy() for i, lab in enumerate(labels) if lab in model}


# ------------------------------------------------------------------------------------------- write
MAX_FRAMES = 65535
"""Most marker frames a written C3D may hold: the header's frame words are 16-bit and ezc3d reads no
more back (C3D.org, "The C3D frame count"; ezc3d 1.7 saturates at 0xFFFF). 10.9 minutes at 100 Hz."""
MAX_ARRAY = 255
"""Largest dimension of a C3D parameter array (its dimensions are stored in one byte each; C3D.org,
"POINT:LABELS2"): longer event lists go on in EVENT:LABELS2, TIMES2, ..., 255 events each."""
_PROCESSING = {"Bodymass": ("mass", 1.0), "Height": ("height", 1000.0),
               "LeftKneeWidth": ("left_knee_width", 1000.0), "RightKneeWidth": ("right_knee_width", 1000.0),
               "LeftAnkleWidth": ("left_ankle_width", 1000.0), "RightAnkleWidth": ("right_ankle_width", 1000.0),
               "LLegLength": ("left_leg_length", 1000.0), "RLegLength": ("right_leg_length", 1000.0),
               "MarkerDiameter": ("marker_diameter", 1000.0)}
"""PROCESSING parameter written (Vicon names) -> (subject key, scale from SI to mm or kg)."""


def _set_param(c, group: str, name: str, value) -> None:
    """Set a C3D parameter with an explicit type (ezc3d's add_parameter turns ints into floats)."""
    if isinstance(value, str):
        value = [value]
    if isinstance(value, (list, tuple)) and (not value or isinstance(value[0], str)):
        c.add_parameter(group, name, [str(v) for v in value] if value else [""])
        return
    arr = np.asarray(value)
    c.add_parameter(group, name, 0.0)
    is_int = np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool
    c["parameters"][group][name]["type"] = 2 if is_int else 4
    c["parameters"][group][name]["value"] = arr.astype(np.int64 if is_int else np.float64)


def _type2_from_lab(plate: ForcePlate) -> np.ndarray:
    """Type-2 channels (Ta, 6) [N, N·m] about the surface centre of a type-0 plate, in plate axes."""
    from gaittool.io.plates import lab_wrench, plate_axes
    force, moment, _, _ = lab_wrench(plate)
    A = plate_axes(plate.corners)
    return np.concatenate([force @ A, moment @ A], axis=1)


def _point_arrays(trial: Trial) -> tuple[list[str], np.ndarray]:
    """POINT:LABELS and the (4, M, T) points in mm with residual −1 and (0, 0, 0) where a marker is NaN."""
    labels = list(trial.markers)
    xyz = np.stack([trial.markers[k] for k in labels], axis=1) * 1000.0  # (T, M, 3) mm
    bad = ~np.isfinite(xyz).all(axis=2)
    pts = np.empty((4, len(labels), trial.n_frames))
    pts[:3] = np.transpose(np.where(bad[..., None], 0.0, xyz), (2, 1, 0))
    pts[3] = np.where(bad, -1.0, 0.0).T
    return labels, pts


def _plate_channels(path: Path, i: int, p: ForcePlate) -> tuple:
    """One plate as written: (type, channels (Ta, k) with moments in N·mm, units, origin, cal matrix)."""
    if p.type == 0:
        ch = _type2_from_lab(p) * np.array([1, 1, 1, 1000.0, 1000.0, 1000.0])
        return 2, ch, ("N", "N", "N", "Nmm", "Nmm", "Nmm"), np.zeros(3), None
    if p.type not in SUPPORTED_PLATE_TYPES:
        raise InputError(path, f"would get force plate {i + 1} of type {p.type}", "use plate type 0, 2, 3 or 4")
    ch = np.asarray(p.channels, dtype=float).copy()
    cal = p.cal_matrix
    units = tuple(p.units) if len(p.units) == ch.shape[1] else ("V",) * ch.shape[1]
    if p.type == 2:
        ch[:, 3:6] *= 1000.0
        units = units[:3] + ("Nmm",) * 3
    if p.type == 4:
        cal = (np.eye(6) if cal is None else np.asarray(cal, dtype=float)).copy()
        cal[3:6] *= 1000.0
        units = units[:3] + ("Nmm",) * 3
    return p.type, ch, units, np.asarray(p.origin, dtype=float), cal


def _analog_table(path: Path, trial: Trial) -> tuple:
    """(rate, (1, channels, samples) values, labels, units, plate rows) of the ANALOG group:
    ``trial.analogs``, each plate's channels, then the belt speeds repeated to the analog rate."""
    chans = [np.asarray(x, dtype=float) for x in trial.analogs.values()]
    labels, units = list(trial.analogs), ["V"] * len(trial.analogs)
    rates = {float(p.analog_rate) for p in trial.force_plates}
    if trial.analogs:
        rates.add(float(trial.analog_rate))
    if len(rates) > 1:
        raise InputError(path, f"would mix analog rates {sorted(rates)} Hz",
                         "resample the plates and analogs to one rate")
    rate_a = rates.pop() if rates else (float(trial.rate) if trial.belt_speeds else 0.0)
    ratio = rate_a / trial.rate
    written = bool(chans or trial.force_plates or trial.belt_speeds)
    if written and (abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1):
        raise InputError(path, f"would get an analog rate of {rate_a} Hz, not an integer multiple of "
                               f"the marker rate {trial.rate} Hz", "resample the analog data")
    plate_rows = []
    for i, p in enumerate(trial.force_plates):
        typ, ch, ch_units, origin, cal = _plate_channels(path, i, p)
        first = len(chans) + 1
        chans.extend(ch.T)
        labels.extend(f"{p.name or f'FP{i + 1}'}.ch{j + 1}" for j in range(ch.shape[1]))
        units.extend(ch_units)
        plate_rows.append((typ, p.corners, origin, list(range(first, first + ch.shape[1])), cal, p.zero))
    for key, label in (("left", "Belt.Speed.Left"), ("right", "Belt.Speed.Right"), ("belt", "Belt.Speed")):
        if key in trial.belt_speeds:
            chans.append(np.repeat(np.asarray(trial.belt_speeds[key], dtype=float), int(round(ratio))))
            labels.append(label)
            units.append("m/s")
    if not chans:
        return rate_a, np.zeros((1, 0, 0)), labels, units, plate_rows
    n_a = trial.n_frames * int(round(ratio))
    lengths = {len(x) for x in chans}
    if lengths != {n_a}:
        raise InputError(path, f"would get analog channels of {sorted(lengths)} samples, not {n_a} "
                               f"({trial.n_frames} frames x {int(round(ratio))})",
                         "trim the analog data to the marker frames")
    return rate_a, np.nan_to_num(np.stack(chans))[None], labels, units, plate_rows


def _set_plates(c, plate_rows: list, polys: list) -> None:
    """The FORCE_PLATFORM group: corners and origins in mm, channels 1-based, CAL_MATRIX, FPCOPPOLY (mm)."""
    n = len(plate_rows)
    corners, origin = np.zeros((3, 4, n)), np.zeros((3, n))
    channel = np.zeros((max(len(r[3]) for r in plate_rows), n), dtype=np.int64)
    cal = np.zeros((6, 6, n))
    for i, (_, cor, ori, idx, cm, _) in enumerate(plate_rows):
        corners[:, :, i] = np.asarray(cor, dtype=float).T * 1000.0
        origin[:, i] = np.asarray(ori, dtype=float) * 1000.0
        channel[: len(idx), i] = idx
        if cm is not None:
            cal[:, :, i] = np.asarray(cm, dtype=float)[:6, :6]
    _set_param(c, "FORCE_PLATFORM", "USED", np.array([n], dtype=np.int64))
    _set_param(c, "FORCE_PLATFORM", "TYPE", np.array([r[0] for r in plate_rows], dtype=np.int64))
    _set_param(c, "FORCE_PLATFORM", "CORNERS", corners)
    _set_param(c, "FORCE_PLATFORM", "ORIGIN", origin)
    _set_param(c, "FORCE_PLATFORM", "CHANNEL", channel)
    _set_param(c, "FORCE_PLATFORM", "CAL_MATRIX", cal)
    _set_param(c, "FORCE_PLATFORM", "ZERO", np.array(plate_rows[0][5], dtype=np.int64))
    if any(q is not None for q in polys):
        to_mm = np.array([1e-3 ** (p + q - 1) for p, q in _COP_POLY_PQ])
        table = np.zeros((12, n))
        for i, q in enumerate(polys):
            if q is not None:
                table[:, i] = np.asarray(q, dtype=float) * to_mm
        _set_param(c, "FORCE_PLATFORM", "FPCOPPOLY", table)


def _set_events(c, events) -> None:
    """The EVENT group, sorted by time; beyond 255 events LABELS2, CONTEXTS2, TIMES2, DESCRIPTIONS2, ...
    carry the next 255 each (the numbered continuation of C3D.org's POINT:LABELS2)."""
    ev = sorted(events, key=lambda e: e.time)
    _set_param(c, "EVENT", "USED", np.array([len(ev)], dtype=np.int64))
    for k, start in enumerate(range(0, len(ev), MAX_ARRAY)):
        part, suffix = ev[start: start + MAX_ARRAY], "" if k == 0 else str(k + 1)
        times = np.zeros((2, len(part)))
        times[1] = [e.time for e in part]
        _set_param(c, "EVENT", "LABELS" + suffix, [e.label for e in part])
        _set_param(c, "EVENT", "CONTEXTS" + suffix, [{"L": "Left", "R": "Right"}.get(e.side, "General") for e in part])
        _set_param(c, "EVENT", "TIMES" + suffix, times)
        _set_param(c, "EVENT", "DESCRIPTIONS" + suffix, [e.method for e in part])


def _set_subject(c, s: dict) -> None:
    """PROCESSING (Vicon names, mm and kg; LegLength the mean of both legs) and SUBJECTS:NAMES."""
    for pname, (key, scale) in _PROCESSING.items():
        v = s.get(key)
        if isinstance(v, (int, float)) and np.isfinite(v):
            _set_param(c, "PROCESSING", pname, np.array([float(v) * scale]))
    ll, lr = s.get("left_leg_length"), s.get("right_leg_length")
    if isinstance(ll, (int, float)) and isinstance(lr, (int, float)):
        _set_param(c, "PROCESSING", "LegLength", np.array([0.5 * (ll + lr) * 1000.0]))
    if s.get("name"):
        _set_param(c, "SUBJECTS", "NAMES", [str(s["name"])])
        _set_param(c, "SUBJECTS", "USED", np.array([1], dtype=np.int64))


def write_c3d(path: str | Path, trial: Trial, *, mark_canonical: bool = True) -> None:
    """Write a Trial to a C3D file (atomically), in its canonical frame, readable by :func:`read_c3d`.

    Markers go in mm (``POINT:UNITS mm``; NaN → residual −1 and (0, 0, 0)); analog
    channels are ``trial.analogs``, then each plate's channels, then the belt speeds
    as ``Belt.Speed.Left/Right`` (m/s, repeated to the analog rate). Type-2 moment
    channels are written in N·mm, a type-4 matrix with its moment rows in N·mm;
    type-0 plates (lab-frame force, COP, free moment) become type-2 plates with
    ORIGIN 0 at their surface centre. EVENT (255 events per parameter, see
    :data:`MAX_ARRAY`), PROCESSING (Vicon names, mm and kg) and SUBJECTS:NAMES carry
    events and subject parameters.

    Parameters
    ----------
    path : str or Path
        Output ``.c3d`` file.
    trial : Trial
        The trial; its canonical frame becomes the file frame (``X_SCREEN +X``, ``Y_SCREEN +Z``).
    mark_canonical : bool
        Write ``GAITTOOL:FRAME = canonical`` so that reading skips frame detection
        (set False to exercise the detector on written files).

    Raises
    ------
    InputError
        When the trial has no markers or more than :data:`MAX_FRAMES` frames, the analog
        channels have different lengths, or a rate that is not an integer multiple of the marker rate.
    """
    import ezc3d

    path = Path(path)
    if not trial.markers:
        raise InputError(path, "would get a trial without markers", "give the trial at least one marker")
    if trial.n_frames > MAX_FRAMES:
        raise InputError(path, f"would get {trial.n_frames} frames, more than the {MAX_FRAMES} a C3D file can "
                               "count", "split the trial into parts of at most 65535 frames")
    labels, pts = _point_arrays(trial)
    rate_a, analogs, a_labels, a_units, plate_rows = _analog_table(path, trial)
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([float(trial.rate)])
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c["data"]["points"] = pts
    c["data"]["meta_points"]["residuals"] = pts[3][None]
    c["data"]["meta_points"]["camera_masks"] = np.zeros((7, len(labels), trial.n_frames), dtype=bool)
    _set_param(c, "POINT", "X_SCREEN", "+X")
    _set_param(c, "POINT", "Y_SCREEN", "+Z")
    if a_labels:
        c["parameters"]["ANALOG"]["RATE"]["value"] = np.array([rate_a])
        c["parameters"]["ANALOG"]["LABELS"]["value"] = a_labels
        c["data"]["analogs"] = analogs
        _set_param(c, "ANALOG", "UNITS", a_units)
    if plate_rows:
        _set_plates(c, plate_rows, [p.cop_poly for p in trial.force_plates])
    if trial.events:
        _set_events(c, trial.events)
    _set_subject(c, trial.subject)
    if mark_canonical:
        _set_param(c, _CANONICAL_TAG[0], _CANONICAL_TAG[1], _CANONICAL_TAG[2])
    with atomic_path(path, suffix=".c3d") as tmp:
        c.write(str(tmp))
