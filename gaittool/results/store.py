"""Results on disk: ``TRIAL.mox`` (MoXie channels) + ``TRIAL.gaittool.json`` (what MoXie cannot hold).

The sidecar holds events with their method, cycles with validity and exclusion reasons,
spatio-temporal parameters, quality figures, the subject (mass, height, sex), provenance
(gaittool version, input file hashes, model file, options), the full header, and per channel what
the .mox cannot say: the exact rate, the runs of missing samples (NaN; written interpolated in the
.mox, see ``io/mox.py``), the kind and the cycle times. It also records the SHA-256 of the .mox it
belongs to, so a pair that does not belong together is detected. JSON ``null`` stands for NaN.

Both files are written as one atomic pair (:func:`gaittool.io.atomic.atomic_write_files`): a failure
never leaves one new and one old file.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import math
import os
from collections.abc import Mapping
from os import PathLike
from pathlib import Path

import numpy as np

from gaittool._version import __version__
from gaittool.errors import InputError
from gaittool.io.atomic import atomic_write_files
from gaittool.io.mox import missing_runs, mox_parts, read_mox, restore_missing
from gaittool.io.trial import Event, file_hash
from gaittool.dofs import DOF_NAMES
from gaittool.dynamics.residuals import pelvis_residuals
from gaittool.results.channels import channel_cycles
from gaittool.data import Channel, Cycle, Provenance, Quality, TrialResults

SIDECAR_SUFFIX = ".gaittool.json"
SCHEMA_VERSION = 1
FORMAT = "gaittool results sidecar"
_OWN_KEYS = ("format", "schema_version", "header", "mox", "provenance", "events", "cycles", "quality")
SIDECAR_KEYS = ("parameters", "subject")


# ------------------------------------------------------------------------------------------- paths

def result_paths(path: str | PathLike) -> tuple[Path, Path]:
    """(``TRIAL.mox``, ``TRIAL.gaittool.json``) for the .mox, its sidecar or the stem ``TRIAL``."""
    path = Path(path)
    name = path.name
    if name.endswith(SIDECAR_SUFFIX):
        stem = name[: -len(SIDECAR_SUFFIX)]
    elif path.suffix.lower() == ".mox":
        stem = path.stem
    else:
        stem = name
    return path.with_name(stem + ".mox"), path.with_name(stem + SIDECAR_SUFFIX)


# -------------------------------------------------------------------------------------------- JSON

def jsonable(obj):
    """A JSON-ready copy: dataclasses as dicts, arrays as lists, NaN/inf as None, paths as str."""
    kind = type(obj)   # the exact built-in types first: a sidecar holds ~10,000 numbers and strings
    if kind is str or obj is None or kind is bool or kind is int:
        return obj
    if kind is float:
        return obj if math.isfinite(obj) else None
    if kind is list or kind is tuple:
        return [jsonable(v) for v in obj]
    if kind is dict:
        return {str(k): jsonable(v) for k, v in obj.items()}
    if kind is np.ndarray and obj.dtype.kind in "fiub" and (obj.dtype.kind != "f" or np.isfinite(obj).all()):
        return obj.tolist()   # Python floats, ints and bools: nothing left to convert
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, (_dt.date, _dt.time)):
        return obj.isoformat()
    if isinstance(obj, PathLike):
        return os.fspath(obj)
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


# ----------------------------------------------------------------------------------------- helpers

def make_trial_results(name: str, header: Mapping, channels: Mapping[str, Channel], sidecar: Mapping) -> TrialResults:
    """A :class:`TrialResults` with a complete header and sidecar skeleton.

    ``header`` gets ``nr_of_samples`` (longest time series); ``sidecar`` gets empty ``parameters``
    and ``subject`` where absent. Its ``provenance``, ``events``, ``cycles`` and ``quality`` (objects,
    or the sidecar's JSON form) become :attr:`TrialResults.provenance` (with this gaittool's version
    where it names none), ``.events``, ``.cycles`` and ``.quality``.
    Raises ValueError if a channel's key differs from its label.
    """
    for key, ch in channels.items():
        if key != ch.label:
            raise ValueError(f"channel key {key!r} differs from its label {ch.label!r}")
    head = dict(header)
    head["nr_of_samples"] = max((len(c.data) for c in channels.values() if c.rate > 0), default=0)
    side = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in sidecar.items()}
    for key in SIDECAR_KEYS:
        side.setdefault(key, {})
    prov = side.pop("provenance", None)
    prov = prov if isinstance(prov, Provenance) else provenance_from_json(prov)
    if not prov.gaittool_version:
        prov = dataclasses.replace(prov, gaittool_version=__version__)
    quality = side.pop("quality", None)
    return TrialResults(name=name, header=head, channels=dict(channels), sidecar=side, provenance=prov,
                        events=events_from_json(side.pop("events", ())), cycles=cycles_from_json(side.pop("cycles", ())),
                        quality=quality if isinstance(quality, Quality) else quality_from_json(quality))


def events_from_json(items) -> tuple[Event, ...]:
    """Events from the sidecar's ``events`` list ({label, side, time, method}; Event objects kept)."""
    return tuple(e if isinstance(e, Event) else
                 Event(str(e.get("label", "")), str(e.get("side", "")), _float(e.get("time")), str(e.get("method", "file")))
                 for e in items or ())


def cycles_from_json(items) -> tuple[Cycle, ...]:
    """Cycles from the sidecar's ``cycles`` list (Cycle fields, null foot off as NaN; Cycle objects kept)."""
    return tuple(c if isinstance(c, Cycle) else
                 Cycle(side=str(c.get("side", "")), start=_float(c.get("start")), end=_float(c.get("end")),
                       foot_off=_float(c.get("foot_off")), valid_kinematics=bool(c.get("valid_kinematics", True)),
                       valid_kinetics=bool(c.get("valid_kinetics", True)), reason=str(c.get("reason") or ""))
                 for c in items or ())


def _float(v) -> float:
    return math.nan if v is None else float(v)


_QUALITY_TUPLES = ("outliers", "event_disagreements", "calibration_warnings", "notes")


def quality_to_json(quality: Quality) -> dict:
    """The sidecar's ``quality`` object: each recorded section under its field name, the unknown ones last."""
    return jsonable(dict(quality.sections()))


def quality_from_json(data) -> Quality:
    """A :class:`Quality` from the sidecar's ``quality`` object; sections it does not know go to ``other``."""
    data = data if isinstance(data, Mapping) else {}
    known = {f.name for f in dataclasses.fields(Quality)} - {"other"}
    parts = {k: (tuple(v) if k in _QUALITY_TUPLES and isinstance(v, (list, tuple)) else v)
             for k, v in data.items() if k in known}
    return Quality(**parts, other={k: v for k, v in data.items() if k not in known})


def provenance_to_json(prov: Provenance) -> dict:
    """The sidecar's ``provenance`` object: ``gaittool_version``, ``inputs``, ``options``,
    ``model_file`` ({``path``, ``sha256``} or null) and ``created``."""
    return {"gaittool_version": prov.gaittool_version, "inputs": dict(prov.inputs), "options": jsonable(prov.options),
            "model_file": {"path": prov.model_file, "sha256": prov.model_sha256} if prov.model_file else None,
            "created": prov.created}


def provenance_from_json(data) -> Provenance:
    """A :class:`Provenance` from the sidecar's ``provenance`` object (missing or malformed parts empty)."""
    data = data if isinstance(data, Mapping) else {}
    model = data.get("model_file")
    model = model if isinstance(model, Mapping) else {}
    inputs, options = data.get("inputs"), data.get("options")
    return Provenance(gaittool_version=str(data.get("gaittool_version") or ""),
                      inputs=dict(inputs) if isinstance(inputs, Mapping) else {},
                      options=dict(options) if isinstance(options, Mapping) else {},
                      model_file=model.get("path"), model_sha256=model.get("sha256"),
                      created=str(data.get("created") or ""))


def make_sidecar(*, subject: Mapping, inputs: Mapping[str, str], options: Mapping, model_file: str | None = None,
                 model_sha256: str | None = None, gait=None, kinematics=None, dynamics=None, muscles=None) -> dict:
    """The sidecar dict from the stage outputs (any of them may be None).

    Parameters
    ----------
    subject : dict with ``mass`` (kg), ``height`` (m), ``sex`` and other subject fields.
    inputs : dict path -> SHA-256 of every input file (trial, static trial, model file, session.toml).
    options : dict of the options the results depend on (JSON-ready values).
    model_file, model_sha256 : the subject model file and its hash.
    gait : GaitAnalysis; kinematics : Kinematics; dynamics : Dynamics; muscles : MuscleResult.

    Returns
    -------
    dict with ``events``, ``cycles``, ``parameters``, ``subject`` (JSON-ready), ``quality`` (a
    :class:`Quality`) and ``provenance`` (a :class:`Provenance`), for :func:`make_trial_results`.
    Quality: marker residuals (mm), bridged / missing frames per DOF, outliers, IK iterations,
    pelvis residuals (N, N·m, % body weight), reserve moments (N·m), event disagreements and notes.
    """
    quality: dict = {}
    if kinematics is not None:
        res = np.asarray(kinematics.marker_residuals, dtype=float) * 1000.0
        with np.errstate(invalid="ignore"):
            quality["marker_residuals_mm"] = {
                m: {"mean": _nanstat(np.nanmean, res[:, i]), "max": _nanstat(np.nanmax, res[:, i]),
                    "missing_frames": int(np.sum(~np.isfinite(res[:, i])))}
                for i, m in enumerate(kinematics.marker_labels)}
        quality["frame_rms_mm"] = {"mean": _nanstat(np.nanmean, kinematics.frame_rms * 1000.0),
                                   "max": _nanstat(np.nanmax, kinematics.frame_rms * 1000.0)}
        status = np.asarray(kinematics.dof_status)
        quality["bridged_frames"] = {d: int(np.sum(status[:, i] == 1)) for i, d in enumerate(DOF_NAMES)}
        quality["missing_frames"] = {d: int(np.sum(status[:, i] == 2)) for i, d in enumerate(DOF_NAMES)}
        quality["outliers"] = [list(o) for o in kinematics.outliers]
        if kinematics.iterations is not None:
            quality["ik_iterations"] = {"mean": float(np.mean(kinematics.iterations)),
                                        "max": int(np.max(kinematics.iterations))}
        quality["filter"] = {"cutoff_hz": kinematics.cutoff_hz, "mode": kinematics.filter_mode}
    if dynamics is not None:
        quality["pelvis_residuals"] = pelvis_residuals(dynamics.tau, dynamics.mass)
        quality["kinetics_valid_frames"] = {s: int(np.sum(v)) for s, v in dynamics.kinetics_valid.items()}
    if muscles is not None:
        quality["reserves_Nm"] = {
            side: {DOF_NAMES[d]: {"rms": _rms(muscles.reserve[side][:, k]),
                                  "max_abs": _nanstat(np.nanmax, np.abs(muscles.reserve[side][:, k]))}
                   for k, d in enumerate(muscles.muscle_dofs.get(side, ()))}
            for side in muscles.reserve}
    events, cycles, parameters = [], [], {}
    if gait is not None:
        events = [jsonable(e) for e in gait.events]
        cycles = [jsonable(c) for c in gait.cycles]
        parameters = {name: {s: jsonable(list(v)) for s, v in by_side.items()} for name, by_side in gait.parameters.items()}
        quality["event_disagreements"] = jsonable(gait.disagreements)
        quality["notes"] = list(gait.notes)
    provenance = Provenance(gaittool_version=__version__, inputs=dict(inputs), options=jsonable(options),
                            model_file=model_file, model_sha256=model_sha256 if model_file else None,
                            created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
    return {**jsonable({"events": events, "cycles": cycles, "parameters": parameters, "subject": dict(subject)}),
            "quality": quality_from_json(jsonable(quality)), "provenance": provenance}


def _rms(x) -> float | None:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if len(x) else None


def _nanstat(fn, x) -> float | None:
    x = np.asarray(x, dtype=float)
    return float(fn(x)) if np.isfinite(x).any() else None


# ----------------------------------------------------------------------------------------- writing

def _cycle_times(ch: Channel, cycles, chosen_by: dict) -> list | None:
    """[[start, end], ...] of the cycles a channel is normalised on (``chosen_by``: those already
    chosen, by kind and side; one list shared by the channels of a kind), or None when they do not
    match its rows."""
    if ch.cycles is None or not cycles:
        return None
    key = (ch.kind, ch.side)
    if key not in chosen_by:
        chosen_by[key] = [[c.start, c.end] for c in channel_cycles(ch.kind, ch.side, cycles)]
    chosen = chosen_by[key]
    return chosen if len(chosen) == len(ch.cycles) else None


def write_results(out_dir: str | PathLike, results: TrialResults) -> Path:
    """Write ``OUT_DIR/NAME.mox`` and ``OUT_DIR/NAME.gaittool.json`` as one atomic pair.

    Returns
    -------
    Path of the .mox. Raises InputError for a header value MoXie cannot hold.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    mox_path, side_path = result_paths(out_dir / f"{results.name}.mox")
    cycles = list(results.cycles)
    chosen_by: dict = {}
    times = {label: _cycle_times(ch, cycles, chosen_by) for label, ch in results.channels.items()}
    digest = hashlib.sha256()
    parts = mox_parts(results.header, results.channels, filename=mox_path.name,
                      cycle_times={k: v for k, v in times.items() if v is not None}, path=mox_path)

    def sidecar_text() -> bytes:   # after the .mox is written: it carries the .mox's SHA-256
        per_channel = {}
        for label, ch in results.channels.items():
            entry = {"rate": float(ch.rate), "kind": ch.kind, "missing": missing_runs(ch.data)}
            if ch.cycles is not None:
                entry["missing_cycles"] = missing_runs(ch.cycles)
                entry["n_cycles"] = int(len(ch.cycles))
                if times[label] is not None:
                    entry["cycle_times"] = times[label]
            per_channel[label] = entry
        sidecar = {"format": FORMAT, "schema_version": SCHEMA_VERSION,
                   "events": jsonable(list(results.events)), "cycles": jsonable(cycles)}
        sidecar.update(jsonable({k: v for k, v in results.sidecar.items() if k not in _OWN_KEYS}))
        prov = results.provenance
        sidecar["provenance"] = provenance_to_json(prov if prov.gaittool_version else
                                                   dataclasses.replace(prov, gaittool_version=__version__))
        sidecar["quality"] = quality_to_json(results.quality)
        sidecar["header"] = jsonable(results.header)
        sidecar["mox"] = {"file": mox_path.name, "sha256": digest.hexdigest(), "channels": per_channel}
        # one line per section: readable at the top level, and NumPy-free JSON's C encoder below it
        # (indent= falls back to the pure-Python encoder, 3x slower on a 60 s trial's 0.6 MB)
        lines = (f"{json.dumps(key)}: {json.dumps(value, allow_nan=False, ensure_ascii=False, separators=(',', ':'))}"
                 for key, value in sidecar.items())
        return ("{\n" + ",\n".join(lines) + "\n}\n").encode("utf-8")

    # the .mox is streamed (a 10-minute trial's is ~240 MB) and hashed as it is written
    atomic_write_files([(mox_path, parts, digest), (side_path, sidecar_text)])
    return mox_path


# ----------------------------------------------------------------------------------------- reading

def _load_sidecar(path: Path) -> dict:
    try:
        side = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, f"is not a readable gaittool sidecar ({exc})",
                         "delete it and re-run gaittool solve for this trial") from None
    if not isinstance(side, dict) or side.get("format") != FORMAT:
        raise InputError(path, "is JSON but not a gaittool results sidecar",
                         "delete it and re-run gaittool solve for this trial")
    return side


def read_results(path: str | PathLike) -> TrialResults:
    """Read a results pair (path = the .mox, its sidecar, or the stem) into a :class:`TrialResults`.

    Without a sidecar (a .mox from GRAIL or another tool) the channels are returned as stored and
    the sidecar is empty. With one, the exact rates, kinds and the NaN of missing samples are
    restored. Raises InputError when the .mox is absent or is not the one the sidecar was written with.
    """
    mox_path, side_path = result_paths(path)
    header, channels = read_mox(mox_path)
    header.pop("cycles", None)
    if not side_path.is_file():
        return TrialResults(name=mox_path.stem, header=header, channels=channels, sidecar={}, path=str(mox_path))
    side = _load_sidecar(side_path)
    mox_info = side.get("mox") or {}
    if mox_info.get("sha256") and mox_info["sha256"] != file_hash(mox_path):
        raise InputError(mox_path, f"is not the file its sidecar {side_path.name} was written with",
                         "re-run gaittool solve for this trial to write a consistent pair")
    info = mox_info.get("channels") or {}
    restored = {}
    for label, ch in channels.items():
        entry = info.get(label)
        if entry is None:
            restored[label] = ch
            continue
        data = restore_missing(ch.data, entry.get("missing", []))
        cycles = ch.cycles
        if cycles is not None:
            cycles = restore_missing(cycles, entry.get("missing_cycles", []))
        restored[label] = dataclasses.replace(ch, rate=float(entry.get("rate", ch.rate)), data=data, cycles=cycles,
                                              kind=entry.get("kind", ch.kind))
    header_out = side.get("header") or header
    sidecar = {k: v for k, v in side.items() if k not in _OWN_KEYS}
    return TrialResults(name=mox_path.stem, header=header_out, channels=restored, sidecar=sidecar, path=str(mox_path),
                        provenance=provenance_from_json(side.get("provenance")),
                        events=events_from_json(side.get("events")), cycles=cycles_from_json(side.get("cycles")),
                        quality=quality_from_json(side.get("quality")))


# -------------------------------------------------------------------------------------- staleness

def _norm_options(options) -> str:
    return json.dumps(jsonable(options), sort_keys=True)


def _first_difference(old, new, prefix="") -> str:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            if key not in old:
                return f"{prefix}{key} was added"
            if key not in new:
                return f"{prefix}{key} was removed"
            if old[key] != new[key]:
                return _first_difference(old[key], new[key], f"{prefix}{key}.")
        return ""
    return f"{prefix.rstrip('.')} changed from {json.dumps(old)} to {json.dumps(new)}"


def is_stale(results_path: str | PathLike, *, inputs: Mapping[str, str], options: Mapping) -> bool | str:
    """Whether a results pair must be recomputed.

    Parameters
    ----------
    results_path : the .mox, its sidecar or the stem.
    inputs : dict path -> SHA-256 of every input file the results are made from.
    options : the options the results depend on.

    Returns
    -------
    False when the pair exists, belongs together, was made by this gaittool version from inputs
    with the same contents and with the same options; else a sentence saying why it is stale.
    Inputs are matched by path; if the paths differ but the set of hashes is the same (the session
    folder was moved), the results are not stale.
    """
    mox_path, side_path = result_paths(results_path)
    if not mox_path.is_file():
        return f"{mox_path.name} does not exist"
    if not side_path.is_file():
        return f"{side_path.name} does not exist"
    try:
        side = _load_sidecar(side_path)
    except InputError as exc:
        return str(exc)
    recorded = (side.get("mox") or {}).get("sha256")
    if recorded != file_hash(mox_path):
        return f"{mox_path.name} is not the file its sidecar was written with"
    prov = provenance_from_json(side.get("provenance"))
    if prov.gaittool_version != __version__:
        return f"made by gaittool {prov.gaittool_version or None}, this is gaittool {__version__}"
    old_inputs = {os.path.normpath(k): v for k, v in prov.inputs.items()}
    new_inputs = {os.path.normpath(k): v for k, v in inputs.items()}
    moved = set(old_inputs) != set(new_inputs) and sorted(old_inputs.values()) == sorted(new_inputs.values())
    if old_inputs != new_inputs and not moved:
        for key in sorted(set(old_inputs) | set(new_inputs)):
            if key not in old_inputs:
                return f"input {key} is new"
            if key not in new_inputs:
                return f"input {key} is no longer used"
            if old_inputs[key] != new_inputs[key]:
                return f"input {key} has changed"
    old_opts = json.loads(_norm_options(prov.options))
    new_opts = json.loads(_norm_options(options))
    if old_opts != new_opts:
        return "option " + _first_difference(old_opts, new_opts)
    return False
