"""MoXie viewer XML (.mox): the writer gaittool's results use and a tolerant reader.

The format is the VUmc MoXie viewer datafile that Motek's GRAIL / D-Flow and the Gait Offline
Analysis Tool use (schema ``moxie_viewer.xsd`` + ``moxie_elements.xsd``, namespace
:data:`NAMESPACE`). One ``viewer_channel`` per signal: label, long label, body side, engineering
units, ``raw_channel_data`` (integer ``sampling_frequency`` + a list of xs:decimal) and
``normalized_data`` (one ``cycle`` per gait cycle with its two VITC boundaries and 101 points,
then ``cycles_mean`` and ``cycles_sd``).

Conventions (docs/mox.md):

* Numbers are fixed-point decimals (xs:decimal has no exponent, NaN or INF), with the channel's
  decimals from ``io/channel_labels.py`` (:data:`~gaittool.io.channel_labels.DEFAULT_DECIMALS` otherwise).
* **Missing samples**: xs:decimal cannot say NaN, so a missing sample is written as the linear
  interpolation of its finite neighbours (held constant before the first and after the last),
  a channel with no finite sample as zeros with ``<show>false</show>``. :func:`missing_runs`
  gives the runs that were filled; ``results/store.py`` records them in the sidecar and restores
  the NaN on reading.
* **VITC**: a time t (s from the first frame) is the 25 Hz video field number
  ``vitc_start + round(25 t)``, as in the MoXie sample (its 100 Hz Timecode channel steps every
  4 samples); ``vitc_start`` is the header's (0 for gaittool's results). Cycle boundaries come from
  ``cycle_times``, else from the VITC pairs read from a file (``header["cycles"][label]["vitc"]``),
  so a file read and written again keeps them. Exact cycle times are in the sidecar.
* A non-integer rate is written rounded (the schema wants an integer); the sidecar keeps it exact.

The reader ignores namespaces (files in the wild misspell them), finds children by local tag name
in any order, keeps channels it does not know, and makes labels unique by appending the short
anatomical label (``"EMG glumx_R"``) or a counter. Axis 0 of every array is the sample.
"""
from __future__ import annotations

import datetime as _dt
import math
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from os import PathLike
from pathlib import Path

import numpy as np

from gaittool._version import __version__
from gaittool.errors import InputError
from gaittool.io.atomic import atomic_write_files, output_errors
from gaittool.io import channel_labels as L
from gaittool.io.decimal_text import decimal_text, format_decimal_lists
from gaittool.data import Channel
from gaittool.runs import true_runs

NAMESPACE = "http://www.smalll.nl/vumc/rev/moxie"
ROOT = "moxie_viewer_datafile"
VITC_RATE = 25.0  # Hz, PAL video fields of the MoXie timecode

_SIDE_TO_MOX = {"L": "LEFT", "R": "RIGHT", "": "UNKNOWN"}
_SIDE_FROM_MOX = {"LEFT": "L", "RIGHT": "R"}

# header key -> (element, kind); nested dicts "patient" and "trial" below.
_TOP = {
    "original_datafile": ("original_datafile", "str"), "file_characterisation": ("file_characterisation", "str"),
    "comments": ("comments", "str"), "project": ("project", "str"), "version": ("version", "str"),
    "walking_velocity": ("trial_walking_velocity", "decimal"),
}
_PATIENT = {
    "name": ("patient_name", "str"), "id": ("patient_id", "str"), "birth_date": ("patient_birth_date", "date"),
    "diagnosis": ("admitting_diagnoses_description", "str"),
    "referring_physician": ("referring_physician_name", "str"),
    "performing_physician": ("performing_physician_name", "str"),
}
_TRIAL = {
    "date": ("trial_date", "date"), "time": ("trial_time", "time"), "number": ("trial_number", "ushort"),
    "condition": ("trial_condition", "str"), "session_date": ("session_date", "date"),
    "session_time": ("session_time", "time"), "body_side": ("trial_body_side", "side"),
}
_ELEMENT_TO_KEY = {el: (None, key, kind) for key, (el, kind) in _TOP.items()}
_ELEMENT_TO_KEY.update({el: ("patient", key, kind) for key, (el, kind) in _PATIENT.items()})
_ELEMENT_TO_KEY.update({el: ("trial", key, kind) for key, (el, kind) in _TRIAL.items()})

_DATE = re.compile(r"^-?\d{4,}-\d{2}-\d{2}(Z|[+-]\d{2}:\d{2})?$")
_TIME = re.compile(r"^\d{2}:\d{2}:\d{2}(\.\d+)?(Z|[+-]\d{2}:\d{2})?$")
_BAD_XML_CHARS = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
"""Characters outside the XML 1.0 ``Char`` production (W3C XML 1.0, 5th ed., §2.2): C0 controls
other than tab/LF/CR, surrogates, U+FFFE and U+FFFF. They are dropped from every text written."""


# ----------------------------------------------------------------------------------------- writing

def _text(value) -> str:
    """Character data of an element: the XML 1.0 characters only, ``& < >`` as entity references
    (what ``xml.sax.saxutils.escape`` does; that module imports urllib, ~0.03 s of every solve)."""
    text = _BAD_XML_CHARS.sub("", str(value))
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def missing_runs(x: np.ndarray) -> list[list[int]]:
    """Half-open index runs ``[[start, stop], ...]`` where ``x.ravel()`` is not finite."""
    x = np.asarray(x)
    missing = ~np.isfinite(x if x.dtype.kind == "f" else x.astype(float)).ravel()
    return [[a, b] for a, b in true_runs(missing)] if missing.any() else []


def restore_missing(x: np.ndarray, runs) -> np.ndarray:
    """A copy of ``x`` with NaN at the flat index runs of :func:`missing_runs`."""
    out = np.array(x, dtype=float)
    flat = out.reshape(-1)
    for start, stop in runs:
        flat[int(start):int(stop)] = np.nan
    return out


def _filled(x: np.ndarray) -> np.ndarray:
    """Non-finite samples replaced by linear interpolation of the finite ones (edges held); 0 if none."""
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    if ok.all():
        return x
    if not ok.any():
        return np.zeros_like(x)
    idx = np.arange(len(x))
    return np.interp(idx, idx[ok], x[ok])


def format_decimals(x: np.ndarray, decimals: int) -> str:
    """Space-separated fixed-point numbers (xs:decimal list); x must be finite."""
    return format_decimal_lists([x], decimals)[0]


def _check(kind: str, value, field: str, path) -> str:
    if kind == "str":
        return _text(value)
    if kind == "date":
        text = value.isoformat() if isinstance(value, _dt.date) else str(value).strip()
        if not _DATE.match(text):
            raise InputError(path, f"header field {field} is '{value}', not a date YYYY-MM-DD",
                             "give the date as YYYY-MM-DD in session.toml")
        return text
    if kind == "time":
        text = value.isoformat() if isinstance(value, _dt.time) else str(value).strip()
        if not _TIME.match(text):
            raise InputError(path, f"header field {field} is '{value}', not a time HH:MM:SS",
                             "give the time as HH:MM:SS in session.toml")
        return text
    if kind == "ushort":
        try:
            number = int(str(value).strip())
        except ValueError:
            number = -1
        if not 0 <= number <= 65535:
            raise InputError(path, f"header field {field} is '{value}', not a whole number 0-65535",
                             "give the trial number as a whole number")
        return str(number)
    if kind == "decimal":
        number = float(value)
        if not math.isfinite(number):
            raise InputError(path, f"header field {field} is {value}, not a finite number",
                             "leave it out or give a number")
        return f"{number:.4f}"
    if kind == "side":
        text = str(value).strip().upper()
        text = {"L": "LEFT", "R": "RIGHT", "": "UNKNOWN"}.get(text, text)
        if text not in ("LEFT", "RIGHT", "UNKNOWN"):
            raise InputError(path, f"header field {field} is '{value}', not L, R, LEFT, RIGHT or UNKNOWN",
                             "give the body side as L or R")
        return f"<body_side>{text}</body_side>"
    raise ValueError(kind)


def _header_xml(header: Mapping, channels: Mapping[str, Channel], filename: str, path) -> str:
    parts = [f"\t\t<filename>{_text(filename)}</filename>",
             f"\t\t<videofile>{_text(header.get('videofile', ''))}</videofile>"]
    values = dict(header)
    values.setdefault("file_characterisation", f"gait analysis, gaittool {__version__}")
    for key, (element, kind) in _TOP.items():
        if values.get(key) not in (None, ""):
            parts.append(f"\t\t<{element}>{_check(kind, values[key], key, path)}</{element}>")
    for group, table in (("patient", _PATIENT), ("trial", _TRIAL)):
        sub = header.get(group) or {}
        for key, (element, kind) in table.items():
            if sub.get(key) not in (None, ""):
                parts.append(f"\t\t<{element}>{_check(kind, sub[key], f'{group}.{key}', path)}</{element}>")
    n_samples = max((len(c.data) for c in channels.values() if c.rate > 0), default=0)
    parts.append(f"\t\t<nr_of_channels>{len(channels)}</nr_of_channels>")
    parts.append(f"\t\t<nr_of_samples>{n_samples}</nr_of_samples>")
    parts.append(f"\t\t<vitc_start>\n\t\t\t<vitc>{_vitc_start(header)}</vitc>\n\t\t</vitc_start>")
    dlt = header.get("dlt_matrices") or []
    if dlt:
        rows = "".join(f"\t\t\t<dlt_matrix>{format_decimals(np.asarray(m, dtype=float), 6)}</dlt_matrix>\n" for m in dlt)
        parts.append(f"\t\t<coordinate_transformations>\n{rows}\t\t</coordinate_transformations>")
    return "\t<viewer_header>\n" + "\n".join(parts) + "\n\t</viewer_header>\n"


def _vitc_start(header: Mapping) -> int:
    try:
        return max(0, int(header.get("vitc_start") or 0))
    except (TypeError, ValueError):
        return 0


def _boundaries(n: int, times, vitc_start: int, stored_vitc) -> list[tuple[int, int]]:
    """The (start, end) VITC of each of a channel's n cycles: from ``times`` (s; ``vitc_start +
    round(25 t)``, round half to even as Python's ``round``, and ``vitc_start`` where t is not finite),
    else the VITC pairs read from a file, else consecutive fields."""
    out = []
    if times is not None and len(times):
        t = np.asarray(times[:n], dtype=float).reshape(-1, 2)
        ok = np.isfinite(t)
        fields = vitc_start + np.maximum(0.0, np.rint(np.where(ok, t, 0.0) * VITC_RATE))   # round half even, as round()
        out = [tuple(v) for v in np.where(ok, fields, vitc_start).astype(np.int64).tolist()]
    for k in range(len(out), n):
        if stored_vitc is not None and k < len(stored_vitc) and len(stored_vitc[k]) == 2:
            out.append(tuple(max(0, int(v)) for v in stored_vitc[k]))
        else:
            out.append((vitc_start + k, vitc_start + k + 1))
    return out


def _filled_rows(cycles: np.ndarray) -> np.ndarray:
    """:func:`_filled` of each row of a (n, m) array (the rows with a non-finite value only)."""
    cycles = np.asarray(cycles, dtype=float)
    bad = ~np.isfinite(cycles).all(axis=1)
    if bad.any():
        cycles = cycles.copy()
        for k in np.flatnonzero(bad):
            cycles[k] = _filled(cycles[k])
    return cycles


def _cycle_openings(n: int, times, vitc_start: int, stored_vitc) -> list[bytes]:
    """The UTF-8 text before each of n cycles' data: ``<cycle>`` and its VITC boundaries."""
    return [f"\t\t\t\t<cycle>\n\t\t\t\t\t<cycle_boundaries>\n\t\t\t\t\t\t<vitc>{a}</vitc>\n"
            f"\t\t\t\t\t\t<vitc>{b}</vitc>\n\t\t\t\t\t</cycle_boundaries>\n"
            "\t\t\t\t\t<cycle_data>".encode() for a, b in _boundaries(n, times, vitc_start, stored_vitc)]


def _channel_xml(ch: Channel, decimals: int, times, vitc_start: int, stored_vitc, openings: dict) -> bytes:
    """One ``viewer_channel`` element as UTF-8; all its numbers are formatted in one pass and cut
    into the raw data, each cycle, the mean and the SD (no text is decoded and encoded again).
    ``openings`` keeps :func:`_cycle_openings` by the cycle times' list, which the channels of one
    kind and side share."""
    spec = L.lookup(ch.label)
    parts = [f"\t\t<viewer_channel>\n\t\t\t<channel_label>{_text(ch.label)}</channel_label>"]
    if spec is not None:
        parts.append(f"\t\t\t<channel_anatomical_label_long>{_text(spec.description)}</channel_anatomical_label_long>")
        if spec.channel_type != "OTHER":
            parts.append(f"\t\t\t<channel_type>{spec.channel_type}</channel_type>")
    if ch.side in ("L", "R"):
        parts.append(f"\t\t\t<channel_body_side>\n\t\t\t\t<body_side>{_SIDE_TO_MOX[ch.side]}</body_side>"
                     "\n\t\t\t</channel_body_side>")
    if ch.unit:
        parts.append(f"\t\t\t<channel_engineering_units>{_text(ch.unit)}</channel_engineering_units>")
    data = np.asarray(ch.data, dtype=float).ravel()
    has_cycles = ch.cycles is not None and len(ch.cycles) > 0
    meaningful = bool(np.isfinite(data).any()) or (has_cycles and bool(np.isfinite(ch.cycles).any()))
    if not meaningful:
        parts.append("\t\t\t<show>false</show>")
    values = [_filled(data)]
    if has_cycles:
        with warnings.catch_warnings():   # all-NaN columns: nanmean warns, the column is filled
            warnings.simplefilter("ignore", RuntimeWarning)
            mean, sd = ch.cycles_mean, ch.cycles_sd
        cycles = _filled_rows(np.asarray(ch.cycles, dtype=float).reshape(len(ch.cycles), -1))
        values += [cycles.ravel(), _filled(mean), _filled(sd)]
    text, ends = decimal_text(np.concatenate(values), decimals)   # one pass for the channel
    out = ["\n".join(parts).encode("utf-8")]
    if len(data):
        rate = int(round(ch.rate)) if math.isfinite(ch.rate) and ch.rate > 0 else 0
        out += [f"\n\t\t\t<raw_channel_data>\n\t\t\t\t<sampling_frequency>{rate}</sampling_frequency>\n"
                "\t\t\t\t<channel_data>".encode(), text[:ends[len(data)] - 1],
                b"</channel_data>\n\t\t\t</raw_channel_data>"]
    if has_cycles:
        n, width = cycles.shape
        cuts = ends[len(data) + width * np.arange(n + 1)].tolist()
        out.append(b"\n\t\t\t<normalized_data>\n")
        if times is None or len(times) < n:   # some boundaries from the channel's own stored VITC
            opened = _cycle_openings(n, times, vitc_start, stored_vitc)
        else:   # the key holds the list itself, so its id cannot be reused while the key lives
            key = (id(times), n)
            if key not in openings:
                openings[key] = (times, _cycle_openings(n, times, vitc_start, stored_vitc))
            opened = openings[key][1]
        for opening, first, last in zip(opened, cuts[:-1], cuts[1:]):
            out += [opening, text[first:last - 1], b"</cycle_data>\n\t\t\t\t</cycle>\n"]
        mean_end = int(ends[len(data) + (n + 1) * width])
        out += [b"\t\t\t\t<cycles_mean>\n\t\t\t\t\t<cycle_data>", text[cuts[-1]:mean_end - 1],
                b"</cycle_data>\n\t\t\t\t</cycles_mean>\n\t\t\t\t<cycles_sd>\n\t\t\t\t\t<cycle_data>",
                text[mean_end:-1], b"</cycle_data>\n\t\t\t\t</cycles_sd>\n\t\t\t</normalized_data>"]
    out.append(b"\n\t\t</viewer_channel>\n")
    return b"".join(out)


def channel_decimals(label: str) -> int:
    """Decimals written for a channel (labels table, else :data:`~gaittool.io.channel_labels.DEFAULT_DECIMALS`)."""
    spec = L.lookup(label)
    return spec.decimals if spec is not None else L.DEFAULT_DECIMALS


def mox_parts(header: Mapping, channels: Mapping[str, Channel], *, filename: str,
              cycle_times: Mapping | None = None, path: str | PathLike | None = None):
    """A schema-valid MoXie viewer file (see :func:`write_mox`) as UTF-8 parts, one per channel,
    so that a long trial's file (~240 MB for 10 minutes) need not be held whole."""
    if not channels:
        raise InputError(path, "has no channels to write", "run solve first so there are results")
    yield ('<?xml version="1.0" encoding="UTF-8"?>\n'
           f'<{ROOT} xmlns="{NAMESPACE}" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
           f'xsi:schemaLocation="{NAMESPACE} {NAMESPACE}/moxie_viewer.xsd">\n'
           + _header_xml(header, channels, filename, path) + "\t<viewer_data>\n").encode("utf-8")
    openings: dict = {}
    for label, ch in channels.items():
        if label != ch.label:
            raise ValueError(f"channel key {label!r} differs from its label {ch.label!r}")
        times = cycle_times.get(label) if cycle_times else None
        stored = ((header.get("cycles") or {}).get(label) or {}).get("vitc")
        yield _channel_xml(ch, channel_decimals(label), times, _vitc_start(header), stored, openings)
    yield f"\t</viewer_data>\n</{ROOT}>\n".encode("utf-8")


def write_mox(path: str | PathLike, header: Mapping, channels: Mapping[str, Channel], *,
              cycle_times: Mapping | None = None) -> Path:
    """Write channels as a MoXie viewer file, atomically.

    Parameters
    ----------
    path : path of the .mox to write (its name goes into ``filename``).
    header : dict
        ``videofile``, ``original_datafile``, ``file_characterisation``, ``comments``, ``project``,
        ``version``, ``walking_velocity`` (m/s), ``patient`` {name, id, birth_date, diagnosis,
        referring_physician, performing_physician} and ``trial`` {date, time, number, condition,
        session_date, session_time, body_side}; other keys are not MoXie fields and are ignored.
    channels : dict[str, Channel]
        By label, in writing order (keys must equal ``Channel.label``).
    cycle_times : dict[str, (n, 2) s] or None
        Start and end time of each normalised cycle per label, for the VITC boundaries.

    Returns
    -------
    Path of the file written. Raises InputError for a header value the schema cannot hold.
    """
    path = Path(path)
    with output_errors(path):   # streamed part by part, as the results store writes it
        atomic_write_files([(path, mox_parts(header, channels, filename=path.name, cycle_times=cycle_times, path=path))])
    return path


# ----------------------------------------------------------------------------------------- reading

def _local(tag) -> str:
    return tag.rsplit("}", 1)[-1].rsplit(":", 1)[-1] if isinstance(tag, str) else ""


def _child(elem, name: str):
    for c in elem:
        if _local(c.tag) == name:
            return c
    return None


def _children(elem, name: str) -> list:
    return [c for c in elem if _local(c.tag) == name]


def _numbers(elem, path, what: str) -> np.ndarray:
    text = (elem.text or "").split() if elem is not None else []
    try:
        return np.array(text, dtype=float)
    except ValueError:
        bad = next(t for t in text if not _is_number(t))
        raise InputError(path, f"channel {what} holds '{bad[:20]}', which is not a number",
                         "re-export the file from the program that made it") from None


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _header_value(kind: str, text: str):
    if kind == "decimal":
        return float(text)
    if kind == "ushort":
        return int(text)
    return text


def _read_header(elem) -> dict:
    header: dict = {"patient": {}, "trial": {}}
    if elem is None:
        return header
    for c in elem:
        name = _local(c.tag)
        text = (c.text or "").strip()
        if name in ("filename", "videofile"):
            header[name] = text
        elif name in ("nr_of_channels", "nr_of_samples"):
            header[name] = int(text) if text.isdigit() else text
        elif name == "vitc_start":
            v = _child(c, "vitc")
            header["vitc_start"] = int(v.text.strip()) if v is not None and (v.text or "").strip().isdigit() else 0
        elif name == "trial_body_side":
            side = _child(c, "body_side")
            header["trial"]["body_side"] = _SIDE_FROM_MOX.get((side.text or "").strip().upper(), "") if side is not None else ""
        elif name in _ELEMENT_TO_KEY:
            group, key, kind = _ELEMENT_TO_KEY[name]
            try:
                value = _header_value(kind, text)
            except ValueError:
                value = text
            (header[group] if group else header)[key] = value
        elif name == "coordinate_transformations":
            header["dlt_matrices"] = [np.array((m.text or "").split(), dtype=float).tolist()
                                      for m in _children(c, "dlt_matrix")]
        else:
            header.setdefault("other", {})[name] = text
    return header


def _unique(label: str, short: str, taken: set) -> str:
    candidate = f"{label} {short}" if short and label in taken else label
    k = 2
    while candidate in taken:
        candidate, k = f"{label} #{k}", k + 1
    return candidate


def read_mox(path: str | PathLike) -> tuple[dict, dict[str, Channel]]:
    """Read a MoXie viewer file (gaittool's or another program's).

    Returns
    -------
    header : dict
        The fields of :func:`write_mox` (``patient``, ``trial`` dicts, ``walking_velocity`` m/s,
        ``nr_of_samples``...), unknown header elements under ``"other"``, and ``"cycles"``:
        ``{label: {"vitc": [[start, end], ...], "mean": (101,), "sd": (101,)}}`` as stored.
    channels : dict[str, Channel]
        By (unique) label in file order: ``processed_channel_data`` where present, else
        ``raw_channel_data``, else ``channel_data_AD_units``; ``cycles`` (n, 101) from
        ``normalized_data``; kind and unit from the labels table where the file does not say.
        Missing samples are as stored (see the module notes); ``results/store.py`` restores them.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "does not exist", "check the path of the results file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(path, f"is not an XML file ({exc})",
                         "give a MoXie .mox file (moxie_viewer_datafile XML)") from None
    if _local(root.tag) != ROOT:
        raise InputError(path, f"is XML with root element <{_local(root.tag)}>, not a MoXie viewer file",
                         f"give a .mox file whose root element is <{ROOT}>")
    header = _read_header(_child(root, "viewer_header"))
    header["cycles"] = {}
    channels: dict[str, Channel] = {}
    data_elem = _child(root, "viewer_data")
    elems = _children(data_elem, "viewer_channel") if data_elem is not None else []
    names = []
    for number, ch in enumerate(elems, start=1):
        label_elem, short_elem = _child(ch, "channel_label"), _child(ch, "channel_anatomical_label_short")
        raw_label = (label_elem.text or "").strip() if label_elem is not None else ""
        names.append((raw_label or f"channel {number}", (short_elem.text or "").strip() if short_elem is not None else ""))
    repeated = {n for n, _ in names if sum(1 for m, _ in names if m == n) > 1}
    for ch, (raw_label, short) in zip(elems, names):
        base = f"{raw_label} {short}" if raw_label in repeated and short else raw_label
        label = _unique(base, "", set(channels))
        spec = L.lookup(label)
        side_elem = _child(ch, "channel_body_side")
        side = ""
        if side_elem is not None:
            body = _child(side_elem, "body_side")
            side = _SIDE_FROM_MOX.get((body.text or "").strip().upper(), "") if body is not None else ""
        elif spec is not None:
            side = spec.side
        elif short[-2:] in ("_L", "_R"):       # MoXie EMG channels: "glumx_R"
            side = short[-1]
        unit_elem = _child(ch, "channel_engineering_units")
        unit = (unit_elem.text or "").strip() if unit_elem is not None else (spec.unit if spec else "")
        rate, data = 0.0, np.empty(0)
        for block in ("processed_channel_data", "raw_channel_data", "channel_data_AD_units"):
            elem = _child(ch, block)
            if elem is not None:
                freq = _child(elem, "sampling_frequency")
                try:
                    rate = float((freq.text or "0").strip()) if freq is not None else 0.0
                except ValueError:
                    raise InputError(path, f"channel {label} has sampling_frequency '{freq.text}'",
                                     "re-export the file with a numeric rate") from None
                data = _numbers(_child(elem, "channel_data"), path, label)
                break
        cycles = None
        norm = _child(ch, "normalized_data")
        if norm is not None:
            rows, vitc = [], []
            for cyc in _children(norm, "cycle"):
                rows.append(_numbers(_child(cyc, "cycle_data"), path, f"{label} cycle"))
                bounds = _child(cyc, "cycle_boundaries")
                vitc.append([int(float(v.text)) for v in _children(bounds, "vitc")] if bounds is not None else [])
            if rows:
                width = max(len(r) for r in rows)
                cycles = np.full((len(rows), width), np.nan)
                for k, r in enumerate(rows):
                    cycles[k, :len(r)] = r
            stats = {"vitc": vitc}
            for key, name in (("mean", "cycles_mean"), ("sd", "cycles_sd")):
                elem = _child(norm, name)
                if elem is not None:
                    stats[key] = _numbers(_child(elem, "cycle_data"), path, f"{label} {name}")
            header["cycles"][label] = stats
        kind = spec.kind if spec is not None else "other"
        channels[label] = Channel(label, unit, side, rate, data, cycles, kind)
    return header, channels
