"""What the browser's panes show, computed from one trial's results as plain rows and arrays.

Nothing here imports textual: the app fills its tables and plot from these functions, and tests
check them directly. Curves are over the gait cycle (101 points, 0..100 %) where a channel has
time-normalised cycles, and over time otherwise. Normative reference data come from a
:class:`gaittool.gait.normative.Normative` (curves keyed ``kind:Base``, parameter ranges by name).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from gaittool.results.data import Channel, TrialResults
from gaittool.tui.channels import ChannelGroup

#: Percent of the gait cycle of the 101 normalised samples.
PERCENT = np.linspace(0.0, 100.0, 101)


@dataclass(frozen=True)
class SideCurve:
    """One side's curve as plotted.

    Attributes
    ----------
    label : str
        The channel label (``"Rotation LKneeFlex"``).
    side : str
    mean, sd : (N,) float64
        Mean and SD over the cycles (N = 101) or, in time mode, the time series and zeros.
    cycles : (n, 101) float64
        The individual cycles (empty in time mode).
    foot_off_pct : float
        Mean foot off of this side's valid cycles, % of the cycle (NaN when unknown).
    """

    label: str
    side: str
    mean: np.ndarray
    sd: np.ndarray
    cycles: np.ndarray
    foot_off_pct: float = math.nan


@dataclass(frozen=True)
class Curve:
    """The content of the curve pane: one channel group, both sides, the normative band.

    Attributes
    ----------
    name : str
        Group name (``"Rotation KneeFlex"``).
    unit : str
    mode : str
        ``"cycle"`` (x = % gait cycle) or ``"time"`` (x = s).
    x : (N,) float64
    sides : tuple of SideCurve
    normative : tuple of two (101,) arrays (mean, sd) or None
    normative_name : str
    """

    name: str
    unit: str
    mode: str
    x: np.ndarray
    sides: tuple[SideCurve, ...]
    normative: tuple[np.ndarray, np.ndarray] | None = None
    normative_name: str = ""

    @property
    def labels(self) -> tuple[str, ...]:
        """The plotted channel labels, left first."""
        return tuple(s.label for s in self.sides)

    def side(self, label_or_side: str) -> SideCurve | None:
        """The curve of a channel label or of a side letter."""
        for s in self.sides:
            if label_or_side in (s.label, s.side):
                return s
        return None


def foot_off_percent(results: TrialResults, side: str) -> float:
    """Mean foot off of the side's kinematically valid cycles, % of the cycle (NaN when unknown)."""
    values = []
    for c in results.sidecar.get("cycles") or ():
        if c.get("side") != side or not c.get("valid_kinematics", True):
            continue
        start, end, off = (_float(c.get(k)) for k in ("start", "end", "foot_off"))
        if end > start and math.isfinite(off):
            values.append(100.0 * (off - start) / (end - start))
    return float(np.mean(values)) if values else math.nan


def build_curve(results: TrialResults, group: ChannelGroup, *, normative: Any = None,
                mode: str = "auto") -> Curve:
    """The curve pane content of ``group`` in ``results``.

    Parameters
    ----------
    results : TrialResults
    group : ChannelGroup
    normative : gaittool.gait.normative.Normative or None
        Reference set; its ``curve(kind, base)`` gives the band (mean +- 1 SD).
    mode : {"auto", "cycle", "time"}
        ``"auto"`` plots over the gait cycle where the group has cycles, else over time.
    """
    channels = results.channels
    use_cycles = group.has_cycles(channels) if mode == "auto" else mode == "cycle"
    sides = []
    x = PERCENT
    for side, label in group.labels.items():
        ch = channels[label]
        if use_cycles:
            if ch.cycles is None or len(ch.cycles) == 0:
                continue
            cycles = np.asarray(ch.cycles, dtype=float)
            sides.append(SideCurve(label=label, side=side, mean=ch.cycles_mean, sd=ch.cycles_sd, cycles=cycles,
                                   foot_off_pct=foot_off_percent(results, side) if side else math.nan))
        else:
            data = np.asarray(ch.data, dtype=float)
            if data.size < 2 or not np.isfinite(data).any():  # normalised-only copies have no series
                continue
            rate = ch.rate if ch.rate and ch.rate > 0 else 1.0
            x = np.arange(len(data)) / rate
            sides.append(SideCurve(label=label, side=side, mean=data, sd=np.zeros_like(data),
                                   cycles=np.empty((0, 101))))
    band, band_name = None, ""
    if use_cycles and normative is not None and group.labels:
        ref = normative_curve(normative, channels[next(iter(group.labels.values()))])
        if ref is not None:
            band, band_name = (ref.mean, ref.sd), getattr(normative, "name", "")
    return Curve(name=group.name, unit=group.unit, mode="cycle" if use_cycles else "time", x=x,
                 sides=tuple(sides), normative=band, normative_name=band_name)


def normative_keys(channel: Channel) -> list[str]:
    """Bases under which a channel's reference curve may be stored, most specific first.

    ``"Rotation LKneeFlex"`` -> ``["KneeFlex"]``; ``"L.Rotation PelvicTil"`` -> ``["PelvicTilt",
    "PelvicTil"]`` (the DOF name of the HBM manual, then the GRAIL spelling of the label).
    """
    from gaittool.results.labels import dof_of

    label = channel.label[2:] if channel.label[:2] in ("L.", "R.") else channel.label
    keys = []
    dof = dof_of(label)
    if dof is not None:
        keys.append(dof[1:] if dof[0] in "LR" and dof[1:4] in ("Hip", "Kne", "Ank") else dof)
    base = label.split(" ", 1)[-1]
    if channel.side and base.startswith(channel.side) and len(base) > 1 and base[1].isupper():
        base = base[1:]
    keys.append(base)
    return list(dict.fromkeys(keys))


def normative_curve(normative: Any, channel: Channel):
    """The reference curve (``NormCurve``) of a channel in ``normative``, or None."""
    for base in normative_keys(channel):
        ref = normative.curve(channel.kind, base)
        if ref is not None:
            return ref
    return None


def _float(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _fmt(value: float, digits: int = 3) -> str:
    if not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}" if abs(value) < 1000 else f"{value:.0f}"


def format_stat(triple) -> str:
    """``[mean, sd, n]`` -> ``"1.23 ± 0.04 (5)"``; ``"-"`` when absent."""
    if not triple:
        return "-"
    mean = _float(triple[0])
    sd = _float(triple[1]) if len(triple) > 1 else math.nan
    n = triple[2] if len(triple) > 2 else None
    if not math.isfinite(mean):
        return "-"
    text = _fmt(mean) + (f" ± {_fmt(sd, 2)}" if math.isfinite(sd) else "")
    return text + (f" ({int(n)})" if isinstance(n, (int, float)) and math.isfinite(n) else "")


def parameter_flag(triple, ref) -> str:
    """``"high"``/``"low"`` when the mean is outside the reference range ``[low, high]``, else ``""``."""
    if not triple or ref is None:
        return ""
    mean = _float(triple[0])
    low, high = _float(getattr(ref, "low", math.nan)), _float(getattr(ref, "high", math.nan))
    if not math.isfinite(mean):
        return ""
    if math.isfinite(high) and mean > high:
        return "high"
    if math.isfinite(low) and mean < low:
        return "low"
    return ""


@dataclass(frozen=True)
class ParameterRow:
    """One spatio-temporal parameter as the table shows it."""

    name: str
    unit: str
    left: str
    right: str
    both: str
    normal: str
    flags: str

    def cells(self) -> tuple[str, ...]:
        """Table cells: parameter (unit), flags, L, R, both, normal range (flags first: visible at 80 columns)."""
        name = f"{self.name} ({self.unit})" if self.unit else self.name
        return (name, self.flags, self.left, self.right, self.both, self.normal)


PARAMETER_COLUMNS = ("Parameter", "Flag", "Left", "Right", "Both", "Normal")


def parameter_display(name: str) -> tuple[str, str, float]:
    """(name as shown, clinical unit, factor from the sidecar's SI value) of a parameter.

    From ``gait/parameters.py``'s table (``"foot_progression"`` -> ``("Foot progression angle",
    "deg", 57.3)``), else the results label table, else the normative unit table.
    """
    from gaittool.gait.normative import PARAMETER_UNITS  # lazy: gait/ imports scipy.signal (~0.9 s)
    from gaittool.gait.parameters import PARAMETERS as GAIT_PARAMETERS
    from gaittool.results.labels import PARAMETER_SCALE, PARAMETERS as LABEL_PARAMETERS

    if name in GAIT_PARAMETERS:
        text, _si, unit, factor = GAIT_PARAMETERS[name]
        return text, unit, float(factor)
    if name in LABEL_PARAMETERS:
        return name.replace("_", " "), LABEL_PARAMETERS[name][1], PARAMETER_SCALE.get(name, 1.0)
    return name.replace("_", " "), PARAMETER_UNITS.get(name, ""), 1.0


def _reference(refs: Mapping, name: str):
    """The normative range of a parameter, allowing ``_percent`` / ``_pct`` spellings."""
    for key in (name, name.replace("_percent", "_pct"), name.replace("_pct", "_percent")):
        if key in refs:
            return refs[key]
    return None


def _scaled(triple, factor: float):
    if not triple or factor == 1.0:
        return triple
    out = list(triple)
    out[0] = _float(out[0]) * factor
    if len(out) > 1:
        out[1] = _float(out[1]) * abs(factor)
    return out


def parameter_rows(results: TrialResults, *, normative: Any = None) -> list[ParameterRow]:
    """Rows of the spatio-temporal table, in the sidecar's order, in clinical units.

    Flags name each side whose mean is outside the normative range ``[low, high]``: ``"L↑"`` (left
    above), ``"R↓"`` (right below), ``"LR↓"`` (the side-less value below).
    """
    refs = getattr(normative, "parameters", {}) if normative is not None else {}
    rows = []
    for name, per_side in (results.sidecar.get("parameters") or {}).items():
        text, unit, factor = parameter_display(name)
        per_side = {side: _scaled(v, factor) for side, v in (per_side or {}).items()}
        ref = _reference(refs, name)
        flags = []
        for side, tag in (("L", "L"), ("R", "R"), ("", "LR")):
            flag = parameter_flag(per_side.get(side), ref)
            if flag:
                flags.append(tag + ("↑" if flag == "high" else "↓"))
        normal = "-" if ref is None else f"{_fmt(_float(ref.low))}-{_fmt(_float(ref.high))}"
        rows.append(ParameterRow(name=text, unit=unit, left=format_stat(per_side.get("L")),
                                 right=format_stat(per_side.get("R")), both=format_stat(per_side.get("")),
                                 normal=normal, flags=" ".join(flags)))
    return rows


EVENT_COLUMNS = ("Time (s)", "Side", "Event", "Method")


def event_rows(results: TrialResults) -> list[tuple[float, str, str, str]]:
    """(time s, side, label, method) of every event, in time order."""
    rows = []
    for e in results.sidecar.get("events") or ():
        rows.append((_float(e.get("time")), str(e.get("side", "")), str(e.get("label", "")),
                     str(e.get("method", "")) or "-"))
    return sorted(rows, key=lambda r: (r[0] if math.isfinite(r[0]) else math.inf, r[1]))


CYCLE_COLUMNS = ("Side", "Start", "End", "Off %", "Kin", "Kinet", "Reason")


def cycle_rows(results: TrialResults) -> list[tuple[str, ...]]:
    """One row per gait cycle: side, start s, end s, foot off %, kinematics/kinetics valid, reason."""
    rows = []
    for c in results.sidecar.get("cycles") or ():
        start, end, off = (_float(c.get(k)) for k in ("start", "end", "foot_off"))
        pct = 100.0 * (off - start) / (end - start) if end > start and math.isfinite(off) else math.nan
        rows.append((str(c.get("side", "")), f"{start:.2f}", f"{end:.2f}", _fmt(pct),
                     "yes" if c.get("valid_kinematics", True) else "NO",
                     "yes" if c.get("valid_kinetics", True) else "NO", str(c.get("reason", "")) or "-"))
    return rows


def excluded_cycles(results: TrialResults) -> list[str]:
    """``"L 1.23-2.34 s: reason"`` for every cycle excluded from kinematics or kinetics."""
    out = []
    for c in results.sidecar.get("cycles") or ():
        if c.get("valid_kinematics", True) and c.get("valid_kinetics", True):
            continue
        what = "kinematics+kinetics" if not c.get("valid_kinematics", True) else "kinetics"
        out.append(f"{c.get('side', '')} {_float(c.get('start')):.2f}-{_float(c.get('end')):.2f} s "
                   f"({what}): {c.get('reason', '') or 'no reason given'}")
    return out


def _quality_value(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        return _fmt(float(value), 4)
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        if not value:
            return "none"
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            arr = np.asarray(value, dtype=float)
            if len(arr) <= 4:
                return ", ".join(_fmt(v, 4) for v in arr)
            return f"{len(arr)} values, mean {_fmt(float(np.nanmean(arr)), 4)}, max {_fmt(float(np.nanmax(arr)), 4)}"
        return f"{len(value)}: " + "; ".join(_quality_value(v) for v in value[:3]) + (" ..." if len(value) > 3 else "")
    if isinstance(value, Mapping):
        return ", ".join(f"{k}={_quality_value(v)}" for k, v in list(value.items())[:4]) + \
            (" ..." if len(value) > 4 else "")
    return str(value)


def _counts(value: Mapping) -> str:
    """``{dof: frames}`` -> ``"34 frames: RKneeFlex 20, LKneeFlex 14"`` (non-zero entries only)."""
    items = [(k, v) for k, v in value.items() if isinstance(v, (int, float)) and v]
    total = sum(v for _, v in items)
    if not items:
        return "none"
    items.sort(key=lambda kv: -kv[1])
    return f"{_fmt(float(total), 6)} frames: " + ", ".join(f"{k} {_fmt(float(v), 6)}" for k, v in items[:5]) + \
        (" ..." if len(items) > 5 else "")


def _markers(value: Mapping) -> list[tuple[str, str]]:
    """Worst markers by maximum residual, and markers with missing frames."""
    stats = [(m, _float(v.get("max")), _float(v.get("mean")), int(v.get("missing_frames") or 0))
             for m, v in value.items() if isinstance(v, Mapping)]
    rows = []
    worst = sorted((s for s in stats if math.isfinite(s[1])), key=lambda s: -s[1])[:3]
    if worst:
        rows.append(("worst markers", ", ".join(f"{m} max {_fmt(mx)} mean {_fmt(mn)} mm" for m, mx, mn, _ in worst)))
    gaps = sorted((s for s in stats if s[3]), key=lambda s: -s[3])
    rows.append(("marker gaps", ", ".join(f"{m} {n} frames" for m, _, _, n in gaps[:6]) +
                 (" ..." if len(gaps) > 6 else "") if gaps else "none"))
    return rows


def _disagreements(items) -> str:
    """``[(side, label, time, (method, method), frames), ...]`` (gait/events.py) as one line."""
    if not items:
        return "none"
    parts = []
    for d in items[:3]:
        if isinstance(d, (list, tuple)) and len(d) >= 5:
            methods = " vs ".join(str(m) for m in d[3]) if isinstance(d[3], (list, tuple)) else str(d[3])
            parts.append(f"{d[0]} {d[1]} {_float(d[2]):.2f} s ({methods}, {_fmt(_float(d[4]))} frames)")
        else:
            parts.append(_quality_value(d))
    return f"{len(items)}: " + "; ".join(parts) + (" ..." if len(items) > 3 else "")


def _reserves(value: Mapping) -> str:
    """Largest reserve actuator moment per side."""
    parts = []
    for side, per_dof in value.items():
        if not isinstance(per_dof, Mapping):
            continue
        best = max(((d, _float((v or {}).get("max_abs"))) for d, v in per_dof.items()),
                   key=lambda dv: dv[1] if math.isfinite(dv[1]) else -1.0, default=None)
        if best is not None and math.isfinite(best[1]):
            parts.append(f"{side} max {_fmt(best[1])} N·m ({best[0]})")
    return ", ".join(parts) or "none"


def quality_rows(results: TrialResults) -> list[tuple[str, str]]:
    """(item, value) rows of the quality figures, then the excluded cycles and why.

    The store's figures (``results/store.py``: marker residuals, frame RMS, bridged and missing
    frames per DOF, outliers, pelvis residuals, reserves, event disagreements, notes) are
    summarised one line each; any other entry is listed with nested keys joined by ``/``.
    """
    rows: list[tuple[str, str]] = []
    quality = dict(results.sidecar.get("quality") or {})

    def walk(prefix: str, value: Any, depth: int) -> None:
        if isinstance(value, Mapping) and depth < 2 and value:
            for k, v in value.items():
                walk(f"{prefix}/{k}" if prefix else str(k), v, depth + 1)
        else:
            rows.append((prefix, _quality_value(value)))

    frame = quality.pop("frame_rms_mm", None)
    if isinstance(frame, Mapping):
        rows.append(("marker RMS residual", f"mean {_fmt(_float(frame.get('mean')))} mm, "
                                            f"max {_fmt(_float(frame.get('max')))} mm"))
    markers = quality.pop("marker_residuals_mm", None)
    if isinstance(markers, Mapping):
        rows.extend(_markers(markers))
    for key, name in (("bridged_frames", "bridged (short gaps)"), ("missing_frames", "missing (long gaps)")):
        value = quality.pop(key, None)
        if isinstance(value, Mapping):
            rows.append((name, _counts(value)))
        elif value is not None:
            rows.append((name, _quality_value(value)))
    pelvis = quality.pop("pelvis_residuals", None)
    if isinstance(pelvis, Mapping) and "force_rms_N" in pelvis:
        pct = _float(pelvis.get("force_rms_percent_bw"))
        rows.append(("pelvis residual force", f"RMS {_fmt(_float(pelvis.get('force_rms_N')))} N"
                     + (f" ({_fmt(pct, 2)} % BW)" if math.isfinite(pct) else "")
                     + f", max {_fmt(_float(pelvis.get('force_max_N')))} N"))
        rows.append(("pelvis residual moment", f"RMS {_fmt(_float(pelvis.get('moment_rms_Nm')))} N·m, "
                                               f"max {_fmt(_float(pelvis.get('moment_max_Nm')))} N·m"))
    elif pelvis is not None:
        walk("pelvis_residuals", pelvis, 1)
    reserves = quality.pop("reserves_Nm", None)
    if isinstance(reserves, Mapping):
        rows.append(("reserve moments", _reserves(reserves)))
    disagreements = quality.pop("event_disagreements", None)
    if isinstance(disagreements, (list, tuple)):
        rows.append(("event disagreements", _disagreements(disagreements)))
    elif disagreements is not None:
        rows.append(("event disagreements", _quality_value(disagreements)))
    outliers = quality.pop("outliers", None)
    if isinstance(outliers, (list, tuple)):
        runs = [f"{o[0]} frames {o[1]}-{o[2]}" for o in outliers if isinstance(o, (list, tuple)) and len(o) >= 3]
        rows.append(("outliers (down-weighted)", ", ".join(runs[:5]) + (" ..." if len(runs) > 5 else "") or "none"))
    notes = quality.pop("notes", None) or []
    if quality:
        walk("", quality, 0)
    for note in notes if isinstance(notes, (list, tuple)) else [notes]:
        rows.append(("note", str(note)))
    for line in excluded_cycles(results):
        rows.append(("excluded cycle", line))
    if not rows:
        rows.append(("quality", "the results file records no quality figures"))
    return rows


def summary_lines(results: TrialResults) -> list[str]:
    """A few lines about the trial: subject, cycles per side, channels, provenance."""
    sc = results.sidecar
    subject = sc.get("subject") or {}
    cycles = sc.get("cycles") or []
    n = {s: sum(1 for c in cycles if c.get("side") == s) for s in ("L", "R")}
    ok = {s: sum(1 for c in cycles if c.get("side") == s and c.get("valid_kinematics", True)) for s in ("L", "R")}
    lines = [f"{results.name}: {len(results.channels)} channels, cycles L {ok['L']}/{n['L']} R {ok['R']}/{n['R']}"]
    parts = [f"{k} {_quality_value(v)}" for k, v in subject.items() if k in ("mass", "height", "sex")]
    if parts:
        lines.append("subject " + ", ".join(parts))
    prov = sc.get("provenance") or {}
    if prov.get("gaittool_version") or prov.get("version"):
        lines.append(f"gaittool {prov.get('gaittool_version') or prov.get('version')}")
    return lines


@dataclass(frozen=True)
class TrialView:
    """Everything the panes show for one trial, computed off the UI thread from its results.

    Attributes
    ----------
    groups : list of ChannelGroup
        The channel list (left/right pairs), in writing order.
    parameters : list of ParameterRow, or None until computed
    events : list of (time s, side, label, method)
    cycles : list of cycle table rows
    quality : list of (item, value)
    summary : list of str
    """

    groups: list
    parameters: list
    events: list
    cycles: list
    quality: list
    summary: list


def make_trial_view(results: TrialResults, *, normative: Any = None, parameters: bool = True) -> TrialView:
    """The pane contents of ``results`` (run in the load worker).

    ``parameters=False`` leaves ``parameters`` None: their table needs ``gait/parameters.py``,
    whose first import (scipy.signal) takes about a second, so the app fills it in a second pass.
    """
    from gaittool.tui.channels import group_channels

    return TrialView(groups=group_channels(results.channels),
                     parameters=parameter_rows(results, normative=normative) if parameters else None,
                     events=event_rows(results), cycles=cycle_rows(results), quality=quality_rows(results),
                     summary=summary_lines(results))
