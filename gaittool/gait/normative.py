"""Normative (reference) gait data: the data model, the gaittool file format, the default set, and
building a lab's own reference set from healthy sessions.

A :class:`Normative` holds, per channel (a base name such as ``"KneeFlex"`` and a kind such as
``"angle"``), the mean and SD over the gait cycle at 101 points (0..100 %), optionally the
individual normal cycles (needed for the Gait Deviation Index), and per spatio-temporal parameter
a mean, SD and normal range. The file format is JSON and is documented in
``docs/normative-format.md``; clinical sign conventions are those of ``docs/conventions.md``.

The importers of published forms (pyCGM2, Vicon ``.gcd``, Winter) are in ``gait/normative_import.py``.
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.gait.parameters import PARAMETERS as _GAIT_PARAMETERS
from gaittool.io.atomic import atomic_write_text

FORMAT = "gaittool-normative"
FORMAT_VERSION = 1
N_POINTS = 101
#: (101,) percent of the gait cycle of every normative curve.
PERCENT = np.linspace(0.0, 100.0, N_POINTS)
KINDS = ("angle", "moment", "power", "activation", "grf", "force", "other")
UNITS = {"angle": "deg", "moment": "Nm/kg", "power": "W/kg", "activation": "", "grf": "%BW",
         "force": "N", "other": ""}
#: Standard gravity (m/s^2): N/kg -> % body weight.
G = 9.80665


@dataclass(frozen=True)
class NormCurve:
    """Reference curve of one channel over the gait cycle.

    Attributes
    ----------
    mean, sd : (101,) float64
        Mean and standard deviation at 0, 1, ..., 100 % of the gait cycle, in ``unit``.
    unit : str
    n : int
        Number of cycles (or subjects) behind the curve; 0 when the source does not say.
    cycles : (k, 101) float64 or None
        The individual normal cycles, where the source has them (``build_normative`` keeps them).
    """

    mean: np.ndarray
    sd: np.ndarray
    unit: str = ""
    n: int = 0
    cycles: np.ndarray | None = None

    def __post_init__(self):
        for name in ("mean", "sd"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (N_POINTS,):
                raise InputError(None, f"normative curve field '{name}' has shape {arr.shape}, not (101,)",
                                 "give 101 values from 0 to 100 % of the gait cycle")
            object.__setattr__(self, name, arr)
        if self.cycles is not None:
            cyc = np.asarray(self.cycles, dtype=float)
            if cyc.ndim != 2 or cyc.shape[1] != N_POINTS:
                raise InputError(None, f"normative cycles have shape {cyc.shape}, not (k, 101)",
                                 "give one row of 101 values per cycle")
            object.__setattr__(self, "cycles", cyc)


@dataclass(frozen=True)
class NormRange:
    """Reference value of one spatio-temporal parameter (SI units, % for phase percentages).

    ``low``/``high`` are the normal range; where a source gives only mean and SD the range is
    mean +- 1 SD (Schwartz 2008, gaittool's own builds), where it gives only a range the mean is its
    midpoint and the SD is NaN.
    """

    mean: float
    sd: float
    low: float
    high: float
    unit: str = ""


@dataclass(frozen=True)
class Normative:
    """A normative data set: reference curves by ``"kind:Base"`` key and parameter ranges by name.

    Attributes
    ----------
    name : str
    source : str
        Citation or provenance of the data.
    curves : dict[str, NormCurve]
        Keyed ``f"{kind}:{base}"``, e.g. ``"angle:KneeFlex"``, ``"moment:AnkleFlex"``.
    parameters : dict[str, NormRange]
        Keyed by spatio-temporal parameter name (``gait/parameters.py``'s names).
    notes : tuple[str, ...]
        What the importer mapped approximately or dropped.
    licence : str
        Terms of use and attribution of the data, where the source states them.
    """

    name: str
    source: str = ""
    curves: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    notes: tuple = ()
    licence: str = ""

    def curve(self, kind: str, base: str) -> NormCurve | None:
        """The reference curve of ``base`` (``"KneeFlex"``) of ``kind`` (``"angle"``), or None."""
        return self.curves.get(f"{kind}:{base}")

    def has_cycles(self, kind: str, base: str) -> bool:
        """Whether the individual normal cycles of a channel are available (GDI needs them)."""
        c = self.curve(kind, base)
        return c is not None and c.cycles is not None and len(c.cycles) > 1


# --------------------------------------------------------------------------- gaittool JSON format

def _finite_list(a: np.ndarray, digits: int = 6) -> list:
    return [None if not math.isfinite(v) else round(float(v), digits) for v in np.asarray(a, dtype=float).ravel()]


def normative_to_dict(norm: Normative) -> dict:
    """JSON-ready dict of ``norm`` in the documented file format (``docs/normative-format.md``)."""
    curves = {}
    for key, c in norm.curves.items():
        entry = {"unit": c.unit, "n": int(c.n), "mean": _finite_list(c.mean), "sd": _finite_list(c.sd)}
        if c.cycles is not None:
            entry["cycles"] = [_finite_list(row) for row in c.cycles]
        curves[key] = entry
    params = {k: {"unit": r.unit, "mean": _finite_list([r.mean])[0], "sd": _finite_list([r.sd])[0],
                  "low": _finite_list([r.low])[0], "high": _finite_list([r.high])[0]}
              for k, r in norm.parameters.items()}
    out = {"format": FORMAT, "version": FORMAT_VERSION, "name": norm.name, "source": norm.source}
    if norm.licence:
        out["licence"] = norm.licence
    return out | {"notes": list(norm.notes), "curves": curves, "parameters": params}


def _num(v) -> float:
    return float("nan") if v is None else float(v)


def normative_from_dict(data: dict, *, path: str | Path | None = None) -> Normative:
    """Parse the documented JSON structure; raise InputError naming the first bad field."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(path, f"is not a gaittool normative file (no \"format\": \"{FORMAT}\")",
                         "convert published data with `gaittool normative import FILE -o OUT.json`")
    if int(data.get("version", 0)) > FORMAT_VERSION:
        raise InputError(path, f"has normative format version {data.get('version')}, newer than {FORMAT_VERSION}",
                         "update gaittool")
    curves = {}
    for key, entry in (data.get("curves") or {}).items():
        kind, _, base = key.partition(":")
        if kind not in KINDS or not base:
            raise InputError(path, f"curve key '{key}' is not 'kind:Base' with kind one of {', '.join(KINDS)}",
                             "rename it, e.g. 'angle:KneeFlex'")
        try:
            curves[key] = NormCurve(mean=[_num(v) for v in entry["mean"]], sd=[_num(v) for v in entry["sd"]],
                                    unit=str(entry.get("unit", UNITS[kind])), n=int(entry.get("n", 0)),
                                    cycles=None if entry.get("cycles") is None else
                                    [[_num(v) for v in row] for row in entry["cycles"]])
        except KeyError as exc:
            raise InputError(path, f"curve '{key}' has no field {exc}", "give 'mean' and 'sd' lists of 101 values") from None
        except InputError as exc:
            raise InputError(path, f"curve '{key}': {exc.problem}", exc.fix) from None
    params = {}
    for name, entry in (data.get("parameters") or {}).items():
        mean, sd = _num(entry.get("mean")), _num(entry.get("sd"))
        low = _num(entry.get("low", mean - sd if math.isfinite(sd) else None))
        high = _num(entry.get("high", mean + sd if math.isfinite(sd) else None))
        if not math.isfinite(mean) and math.isfinite(low) and math.isfinite(high):
            mean = 0.5 * (low + high)
        params[name] = NormRange(mean=mean, sd=sd, low=low, high=high, unit=str(entry.get("unit", "")))
    return Normative(name=str(data.get("name", Path(path).stem if path else "normative")),
                     source=str(data.get("source", "")), curves=curves, parameters=params,
                     notes=tuple(data.get("notes", ())), licence=str(data.get("licence", "")))


def read_normative(path: str | Path) -> Normative:
    """Read a gaittool normative JSON file (``--normative FILE``)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "does not exist", "give the path of a normative JSON file")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, f"is not valid JSON ({exc})",
                         "give a gaittool normative file or import the published file with `gaittool normative import`") from None
    return normative_from_dict(data, path=path)


def write_normative(norm: Normative, path: str | Path) -> Path:
    """Write ``norm`` atomically as gaittool normative JSON; returns the path."""
    path = Path(path)
    atomic_write_text(path, json.dumps(normative_to_dict(norm)) + "\n")
    return path


#: Units inside gaittool of the spatio-temporal parameters (names and units of ``gait/parameters.py``;
#: ``foot_off_pct`` is an extra that published normal sets give).
PARAMETER_UNITS = {name: spec[1] for name, spec in _GAIT_PARAMETERS.items()} | {"foot_off_pct": "%"}


#: The normative set shipped with gaittool (made by ``tools/make_default_normative.py``; its licence and
#: attribution are in ``LICENCE.txt`` beside it).
DEFAULT_FILE = Path(__file__).resolve().parent / "normative_data" / "schwartz2008_free.json"


@functools.lru_cache(maxsize=1)
def load_default() -> Normative:
    """The default normative set: Schwartz, Rozumalski & Trost 2008, typically developing children at free
    speed (pyCGM2's copy, CC BY-SA 4.0). Reports use it unless told otherwise (``--normative``)."""
    return read_normative(DEFAULT_FILE)


def merge_normative(*parts: Normative, name: str | None = None) -> Normative:
    """Combine normative sets (e.g. curves from one file, parameter ranges from another); later wins."""
    curves, params, notes = {}, {}, []
    for p in parts:
        curves.update(p.curves)
        params.update(p.parameters)
        notes.extend(p.notes)
    return Normative(name=name or " + ".join(p.name for p in parts),
                     source="; ".join(dict.fromkeys(p.source for p in parts if p.source)), curves=curves,
                     parameters=params, notes=tuple(dict.fromkeys(notes)),
                     licence="; ".join(dict.fromkeys(p.licence for p in parts if p.licence)))


# --------------------------------------------------------------------------- building from sessions

def build_normative(results: list, *, name: str = "lab normative", source: str = "") -> Normative:
    """A lab's own reference set from the results of healthy subjects' trials.

    Every per-side cycle-normalised channel (angles, moments, powers, muscle activations and forces)
    contributes its cycles under ``f"{kind}:{base}"`` (both sides pooled: the clinical conventions of
    ``docs/conventions.md`` make left and right comparable). Mean and SD (ddof=1) are over all cycles,
    NaN samples ignored; the cycles are kept, trial by trial and left before right, so that row i
    of every kinematic curve is the same stride (the GDI needs that). Left cycles of the
    :data:`MIRRORED_ON_LEFT` DOFs are sign-flipped first (:func:`side_sign`). Parameters pool the per-trial side means
    of the sidecar: mean and SD over trials and sides, range mean +- 1 SD.

    Parameters
    ----------
    results : list of :class:`gaittool.data.TrialResults`
    """
    if not results:
        raise InputError(None, "no results to build normative data from", "give at least one healthy session")
    pooled: dict[str, dict[tuple[int, str], np.ndarray]] = {}
    units: dict[str, str] = {}
    for t, tr in enumerate(results):
        for ch in tr.channels.values():
            if ch.cycles is None or len(ch.cycles) == 0 or not ch.side:
                continue
            parsed = channel_key(ch)
            if parsed is None:
                continue
            key = f"{parsed[0]}:{parsed[1]}"
            sign = side_sign(parsed[0], parsed[1], ch.side)
            pooled.setdefault(key, {})[(t, ch.side)] = sign * np.asarray(ch.cycles, dtype=float)
            units[key] = ch.unit
    curves = {}
    for key, blocks in pooled.items():
        # trial by trial, left then right: row i of every kinematic channel is the same stride
        cyc = np.vstack([blocks[k] for k in sorted(blocks)])
        finite = np.isfinite(cyc).any(axis=1)
        if not finite.any():
            continue
        with np.errstate(invalid="ignore"):
            mean = np.nanmean(cyc[finite], axis=0)
            sd = np.nanstd(cyc[finite], axis=0, ddof=1) if finite.sum() > 1 else np.zeros(N_POINTS)
        curves[key] = NormCurve(mean=mean, sd=sd, unit=units[key], n=int(finite.sum()), cycles=cyc)
    values: dict[str, list[float]] = {}
    for tr in results:
        for pname, per_side in (tr.sidecar.get("parameters") or {}).items():
            for side, triple in per_side.items():
                if triple and triple[0] is not None and math.isfinite(float(triple[0])):
                    values.setdefault(pname, []).append(float(triple[0]))
    params = {}
    for pname, vals in values.items():
        v = np.array(vals)
        m = float(v.mean())
        sd = float(v.std(ddof=1)) if len(v) > 1 else 0.0
        params[pname] = NormRange(mean=m, sd=sd, low=m - sd, high=m + sd, unit=PARAMETER_UNITS.get(pname, ""))
    return Normative(name=name, source=source or f"built from {len(results)} trial(s)", curves=curves,
                     parameters=params)


#: Side-less DOFs whose sign is mirrored on the left gait cycles for reports, normative data and indices,
#: so that each side's curve reads "this side up / forward" as Plug-in Gait and CGM report them and the
#: two sides overlap in normal gait: pelvic obliquity and rotation, trunk lateral lean and rotation.
MIRRORED_ON_LEFT = frozenset({"PelvicObl", "PelvicRot", "TrunkFlex", "TrunkRot"})


def side_sign(kind: str, base: str, side: str) -> float:
    """-1 for the left cycles of a :data:`MIRRORED_ON_LEFT` angle or moment and of the medio-lateral
    ground reaction, else +1.

    The results store these DOFs once, in the model's whole-body convention (docs/conventions.md:
    obliquity "right side up +", rotation "turn to the left +"); per side the report shows
    sign x value, i.e. "own side up +" and "own side forward +". The feet's medio-lateral ground
    reaction is stored along the lab's Y (to the left): per side it reads "medial +".
    """
    if side != "L":
        return 1.0
    if kind == "grf":
        return -1.0 if base == "MedioLateral" else 1.0
    return -1.0 if base in MIRRORED_ON_LEFT and kind in ("angle", "moment") else 1.0


def channel_key(ch) -> tuple[str, str] | None:
    """(kind, base name) of a results channel, e.g. ``("angle", "KneeFlex")`` for ``"Rotation LKneeFlex"``,
    ``("angle", "PelvicTilt")`` for ``"L.Rotation PelvicTil"``, ``("angle", "FootProgress")`` for
    ``"RProgression"``, ``("activation", "soleus")`` for ``"Activation soleus_r"``; None for other channels.

    Label table: ``gaittool/io/channel_labels.py``.
    """
    from gaittool.io import channel_labels as L

    label = ch.label[2:] if ch.label[:2] in ("L.", "R.") else ch.label
    dof = L.dof_of(label)
    if dof is not None and ch.kind in ("angle", "moment", "power"):
        return ch.kind, (dof[1:] if dof[0] in "LR" and dof[1:4] in ("Hip", "Kne", "Ank") else dof)
    if label in (L.progression_label("L"), L.progression_label("R")):
        return "angle", "FootProgress"
    quantity, _, rest = label.partition(" ")
    if quantity in ("Activation", "Force") and rest[-2:] in ("_l", "_r"):
        return quantity.lower(), rest[:-2]
    return None
