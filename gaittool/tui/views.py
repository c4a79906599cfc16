"""What the browser's panes show, computed from one trial's results as plain rows and arrays.

Nothing here imports textual: the app fills its tables and plot from these functions, and tests
check them directly. Curves are over the gait cycle (101 points, 0..100 %) where a channel has
time-normalised cycles, and over time otherwise. Normative reference data come from a
:class:`gaittool.gait.normative.Normative` (curves keyed ``kind:Base``, parameter ranges by name).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Mapping

import numpy as np

from gaittool.data import TrialResults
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
        The individual cycles (empty in time mode), with the left sign flip of a mirrored group.
    foot_off_pct : float
        Mean foot off of this side's valid cycles, % of the cycle (NaN when unknown).
    cycle_times : tuple of (start s, end s)
        When each cycle of ``cycles`` was (empty where the sidecar does not say).
    """

    label: str
    side: str
    mean: np.ndarray
    sd: np.ndarray
    cycles: np.ndarray
    foot_off_pct: float = math.nan
    cycle_times: tuple = ()


@dataclass(frozen=True)
class Curve:
    """The content of the curve pane: one channel group, both sides, the normative band.

    Attributes
    ----------
    key, name : str
        Group key (``"angle:KneeFlex"``) and clinical name (``"Knee flexion"``).
    unit : str
    mode : str
        ``"cycle"`` (x = % gait cycle) or ``"time"`` (x = s).
    x : (N,) float64
    sides : tuple of SideCurve
    normative : tuple of two (101,) arrays (mean, sd) or None
    normative_name : str
    ylabel : str
        What negative / positive mean (``"Ext / Flex"``).
    note : str
        Why nothing is drawn (``"not tracked: ..."``), "" when there is data.
    mirrored : bool
        The left side is shown with the sign flipped (own side up / forward +).
    trial : str
        Name of the trial the curve is from.
    """

    key: str
    name: str
    unit: str
    mode: str
    x: np.ndarray
    sides: tuple[SideCurve, ...]
    normative: tuple[np.ndarray, np.ndarray] | None = None
    normative_name: str = ""
    ylabel: str = ""
    note: str = ""
    mirrored: bool = False
    trial: str = ""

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


#: What the plot says for a DOF the model did not solve.
NOT_TRACKED = "not tracked: the subject model did not solve this DOF (no markers for it), so there are no data"


def foot_off_percent(results: TrialResults, side: str) -> float:
    """Mean foot off of the side's kinematically valid cycles, % of the cycle (NaN when unknown)."""
    values = []
    for c in results.cycles:
        if c.side != side or not c.valid_kinematics:
            continue
        start, end, off = c.start, c.end, c.foot_off
        if end > start and math.isfinite(off):
            values.append(100.0 * (off - start) / (end - start))
    return float(np.mean(values)) if values else math.nan


def _cycle_times(results: TrialResults, label: str, n: int) -> tuple:
    """(start, end) s of the ``n`` stored cycles of a channel, from the sidecar's ``mox`` section."""
    info = ((results.sidecar.get("mox") or {}).get("channels") or {}).get(label) or {}
    times = info.get("cycle_times") if isinstance(info, dict) else None
    if not isinstance(times, list) or len(times) != n:
        return ()
    return tuple((_float(t[0]), _float(t[1])) for t in times if isinstance(t, (list, tuple)) and len(t) == 2)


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

    A group that is not tracked has no sides and a ``note``. The left cycles of a mirrored group
    (``group.mirror_left``) are multiplied by -1, as the report and the normative data show them.
    """
    channels = results.channels
    use_cycles = group.has_cycles(channels) if mode == "auto" else mode == "cycle"
    common = dict(key=group.key, name=group.name, unit=group.unit, mode="cycle" if use_cycles else "time",
                  ylabel=group.ylabel, trial=results.name)
    if not group.tracked:
        return Curve(x=PERCENT, sides=(), note=NOT_TRACKED, **common)
    sides = []
    x = PERCENT
    mirrored = False
    for side, label in group.labels.items():
        ch = channels[label]
        if use_cycles:
            if ch.cycles is None or len(ch.cycles) == 0:
                continue
            sign = -1.0 if side == "L" and group.mirror_left else 1.0
            mirrored |= sign < 0
            cycles = sign * np.asarray(ch.cycles, dtype=float)
            sides.append(SideCurve(label=label, side=side, mean=sign * ch.cycles_mean, sd=ch.cycles_sd, cycles=cycles,
                                   foot_off_pct=foot_off_percent(results, side) if side else math.nan,
                                   cycle_times=_cycle_times(results, label, len(cycles))))
        else:
            data = np.asarray(ch.data, dtype=float)
            if data.size < 2 or not np.isfinite(data).any():  # normalised-only copies have no series
                continue
            rate = ch.rate if ch.rate and ch.rate > 0 else 1.0
            x = np.arange(len(data)) / rate
            sides.append(SideCurve(label=label, side=side, mean=data, sd=np.zeros_like(data),
                                   cycles=np.empty((0, 101))))
    band, band_name = None, ""
    if use_cycles and normative is not None:
        ref = normative_curve(normative, group)
        if ref is not None:
            band, band_name = (np.asarray(ref.mean, float), np.asarray(ref.sd, float)), getattr(normative, "name", "")
    return Curve(x=x, sides=tuple(sides), normative=band, normative_name=band_name, mirrored=mirrored, **common)


def normative_curve(normative: Any, group: ChannelGroup):
    """The reference curve (``NormCurve``) of a group in ``normative``, or None.

    Looked up by the group key (``"angle:KneeFlex"`` -> ``normative.curve("angle", "KneeFlex")``),
    also under the GRAIL spelling of pelvic tilt (``PelvicTil``).
    """
    kind, sep, base = group.key.partition(":")
    if not sep:
        return None
    for name in dict.fromkeys((base, "PelvicTil" if base == "PelvicTilt" else base)):
        ref = normative.curve(kind, name)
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
    """One spatio-temporal parameter as the table shows it.

    ``side_flags`` maps a side (``"L"``, ``"R"``, ``""`` for both) to ``"↑"`` / ``"↓"`` where its
    mean is above / below the normal range.
    """

    name: str
    unit: str
    left: str
    right: str
    both: str
    normal: str
    flags: str
    side_flags: tuple = ()

    def cells(self) -> tuple[str, ...]:
        """Cells of the wide table (:data:`PARAMETER_COLUMNS`): parameter (unit), L, R, both, normal, flags."""
        name = f"{self.name} ({self.unit})" if self.unit else self.name
        return (name, self.left, self.right, self.both, self.normal, self.flags)

    def stacked(self, width: int = 18) -> list[tuple[str, str, str]]:
        """Three rows of the narrow table (:data:`STACKED_COLUMNS`), one per side (Left, Right, Both).

        The first column holds the name with its unit, then the normal range (``"norm 0.08-0.16"``),
        wrapped at ``width`` characters over the three rows; a value outside the normal range ends
        with its arrow (``"0.31 ± 0.01 (10) ↑"``).
        """
        import textwrap

        name = f"{self.name} ({self.unit})" if self.unit else self.name
        lines = textwrap.wrap(name, width) or [""]
        if self.normal and self.normal != "-":
            lines += textwrap.wrap(f"norm {self.normal}", width)
        lines = lines[:2] + [" ".join(lines[2:])] if len(lines) > 3 else lines + [""] * (3 - len(lines))
        flags = dict(self.side_flags)
        rows = []
        for i, (side, word, value) in enumerate((("L", "Left", self.left), ("R", "Right", self.right),
                                                 ("", "Both", self.both))):
            mark = flags.get(side, "")
            rows.append((lines[i], word, f"{value} {mark}" if mark else value))
        return rows


PARAMETER_COLUMNS = ("Parameter", "Left", "Right", "Both", "Normal", "Flag")
#: Columns of the parameters table below :data:`STACK_BELOW` columns: L, R and Both stacked, the normal
#: range under the name.
STACKED_COLUMNS = ("Parameter (unit), norm", "Side", "Mean ± SD (n)")
#: Below this width of the table (characters) the parameters are stacked side by side.
STACK_BELOW = 96


def parameter_table(rows: list[ParameterRow], width: int) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    """(columns, cell rows) of the parameters table for a table ``width`` in characters: one row
    per parameter with L, R, Both, normal and flag columns when it fits (:data:`STACK_BELOW`),
    else three stacked rows per parameter (Left, Right, Both), so that no value is cut."""
    if width >= STACK_BELOW:
        return PARAMETER_COLUMNS, [r.cells() for r in rows]
    return STACKED_COLUMNS, [cells for r in rows for cells in r.stacked()]


def parameter_display(name: str) -> tuple[str, str, float]:
    """(name as shown, clinical unit, factor from the sidecar's SI value) of a parameter.

    From ``gait/parameters.py``'s table (``"foot_progression"`` -> ``("Foot progression angle",
    "deg", 57.3)``), else the results label table, else the normative unit table.
    """
    from gaittool.gait.normative import PARAMETER_UNITS  # lazy: gait/ imports scipy.signal (~0.9 s)
    from gaittool.gait.parameters import PARAMETERS as GAIT_PARAMETERS
    from gaittool.io.channel_labels import PARAMETER_SCALE, PARAMETERS as LABEL_PARAMETERS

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
        if ref is not None and factor != 1.0:  # normative ranges are SI (gait/normative.py), like the sidecar
            ref = SimpleNamespace(low=_float(ref.low) * factor, high=_float(ref.high) * factor)
        flags, side_flags = [], []
        for side, tag in (("L", "L"), ("R", "R"), ("", "LR")):
            flag = parameter_flag(per_side.get(side), ref)
            if flag:
                flags.append(tag + ("↑" if flag == "high" else "↓"))
                side_flags.append((side, "↑" if flag == "high" else "↓"))
        normal = "-" if ref is None else f"{_fmt(_float(ref.low))}-{_fmt(_float(ref.high))}"
        rows.append(ParameterRow(name=text, unit=unit, left=format_stat(per_side.get("L")),
                                 right=format_stat(per_side.get("R")), both=format_stat(per_side.get("")),
                                 normal=normal, flags=" ".join(flags), side_flags=tuple(side_flags)))
    return rows


EVENT_COLUMNS = ("Time (s)", "Side", "Event", "Method")


def event_rows(results: TrialResults) -> list[tuple[float, str, str, str]]:
    """(time s, side, label, method) of every event, in time order."""
    rows = []
    for e in results.events:
        rows.append((float(e.time), e.side, e.label, e.method or "-"))
    return sorted(rows, key=lambda r: (r[0] if math.isfinite(r[0]) else math.inf, r[1]))


CYCLE_COLUMNS = ("Side", "Start", "End", "Off %", "Kin", "Kinet", "Reason")


def cycle_rows(results: TrialResults) -> list[tuple[str, ...]]:
    """One row per gait cycle: side, start s, end s, foot off %, kinematics/kinetics valid, reason."""
    rows = []
    for c in results.cycles:
        start, end, off = c.start, c.end, c.foot_off
        pct = 100.0 * (off - start) / (end - start) if end > start and math.isfinite(off) else math.nan
        rows.append((c.side, f"{start:.2f}", f"{end:.2f}", _fmt(pct), "yes" if c.valid_kinematics else "NO",
                     "yes" if c.valid_kinetics else "NO", c.reason or "-"))
    return rows


def excluded_cycles(results: TrialResults) -> list[str]:
    """``"L 1.23-2.34 s: reason"`` for every cycle excluded from kinematics or kinetics."""
    out = []
    for c in results.cycles:
        if c.valid_kinematics and c.valid_kinetics:
            continue
        what = "kinematics+kinetics" if not c.valid_kinematics else "kinetics"
        out.append(f"{c.side} {c.start:.2f}-{c.end:.2f} s ({what}): {c.reason or 'no reason given'}")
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


def _dof_words(dof: str) -> str:
    """``"LKneeFlex"`` -> ``"L knee flexion"``, ``"TrunkTilt"`` -> ``"trunk tilt"``, ``"PelvisX"`` -> ``"pelvis X"``."""
    from gaittool.tui.channels import DOF_TITLES

    side = dof[0] if dof[:1] in ("L", "R") and dof[1:4] in ("Hip", "Kne", "Ank") else ""
    base = dof[1:] if side else dof
    words = DOF_TITLES.get(base, f"pelvis {base[-1]}" if base.startswith("Pelvis") else base).lower()
    return f"{side} {words}" if side else words


def _counts(value: Mapping) -> str:
    """``{dof: frames}`` -> ``"34 frames: R knee flexion 20, L knee flexion 14"`` (non-zero entries only)."""
    items = [(k, v) for k, v in value.items() if isinstance(v, (int, float)) and v]
    total = sum(v for _, v in items)
    if not items:
        return "none"
    items.sort(key=lambda kv: -kv[1])
    return f"{_fmt(float(total), 6)} frames: " + ", ".join(f"{_dof_words(k)} {_fmt(float(v), 6)}"
                                                           for k, v in items[:5]) + (" ..." if len(items) > 5 else "")


def _calibration_only(name: str) -> bool:
    """Whether a marker is used at calibration only (the HBM medial markers, IK weight 0, manual §2)."""
    from gaittool.model.markerset import HBM

    spec = HBM.get(name)
    return spec is not None and spec.weight == 0.0


def _markers(value: Mapping, n_frames: int) -> list[tuple[str, str]]:
    """Worst markers by maximum residual, markers with missing frames, and the calibration-only
    markers (medial), which walking trials leave out by design: not gaps."""
    stats = [(m, _float(v.get("max")), _float(v.get("mean")), int(v.get("missing_frames") or 0))
             for m, v in value.items() if isinstance(v, Mapping)]
    design = [s for s in stats if _calibration_only(s[0])]
    stats = [s for s in stats if not _calibration_only(s[0])]
    rows = []
    worst = sorted((s for s in stats if math.isfinite(s[1])), key=lambda s: -s[1])[:3]
    if worst:
        rows.append(("worst markers (mm)", ", ".join(f"{m} max {_fmt(mx)}, mean {_fmt(mn)}" for m, mx, mn, _ in worst)))
    gaps = sorted((s for s in stats if s[3]), key=lambda s: -s[3])

    def gap(m: str, n: int) -> str:
        if n_frames and n >= n_frames:
            return f"{m} absent (all {n} frames)"
        return f"{m} {n} frame{'s' if n != 1 else ''}"

    rows.append(("marker gaps", ", ".join(gap(m, n) for m, _, _, n in gaps[:6]) +
                 (" ..." if len(gaps) > 6 else "") if gaps else "none"))
    absent = [m for m, _, _, n in design if n]
    if absent:
        rows.append(("calibration-only markers", f"{', '.join(absent)}: used in the static trial only, "
                                                 "not expected in walking trials"))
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
            parts.append(f"{side} max {_fmt(best[1])} N·m ({_dof_words(best[0])})")
    return ", ".join(parts) or "none"


def _pelvis(pelvis: Mapping, where: str) -> list[tuple[str, str]]:
    """Pelvis residual force and moment rows (``results/store.py`` keys) for ``where`` ("all frames" ...)."""
    pct = _float(pelvis.get("force_rms_percent_bw"))
    force = (f"RMS {_fmt(_float(pelvis.get('force_rms_N')))} N" + (f" ({_fmt(pct, 2)} % BW)" if math.isfinite(pct) else "")
             + f", max {_fmt(_float(pelvis.get('force_max_N')))} N")
    moment = f"RMS {_fmt(_float(pelvis.get('moment_rms_Nm')))} N·m, max {_fmt(_float(pelvis.get('moment_max_Nm')))} N·m"
    return [(f"pelvis residual force{where}", force), (f"pelvis residual moment{where}", moment)]


#: Unit suffixes of quality keys -> the unit as shown.
_KEY_UNITS = {"N": "N", "Nm": "N·m", "mm": "mm", "m": "m", "s": "s", "deg": "deg", "pct": "%", "percent": "%",
              "bw": "% BW", "hz": "Hz", "Hz": "Hz"}
#: Quality keys (results/store.py, pipeline.py) -> row names.
QUALITY_NAMES = {
    "ik_iterations": "IK iterations per frame", "filter": "filter", "kinetics_valid_frames": "frames with valid kinetics",
    "calibration_warnings": "calibration warning", "outliers": "outliers (down-weighted)",
    "event_disagreements": "event disagreements", "notes": "note",
}


def quality_label(key: str) -> str:
    """A readable name for a quality key: ``"force_rms_percent_bw"`` -> ``"force RMS (% BW)"``,
    ``"moment_max_Nm"`` -> ``"moment max (N·m)"``."""
    if key in QUALITY_NAMES:
        return QUALITY_NAMES[key]
    words = key.split("_")
    unit = ""
    if len(words) > 1 and words[-1] in _KEY_UNITS:
        unit = _KEY_UNITS[words.pop()]
        if unit == "% BW" and words[-1:] == ["percent"]:
            words.pop()
    text = " ".join(w.upper() if w in ("rms", "ik", "grf", "cop", "bw") else w for w in words)
    return f"{text} ({unit})" if unit else text


def quality_rows(results: TrialResults) -> list[tuple[str, str]]:
    """(item, value) rows of the quality figures, then the excluded cycles and why.

    The store's figures (``results/store.py``: marker residuals, frame RMS, bridged and missing
    frames per DOF, outliers, pelvis residuals, reserves, event disagreements, notes) are
    summarised one line each, with readable names (:func:`quality_label`); calibration-only
    markers absent from the trial are named as such, not as gaps.
    """
    rows: list[tuple[str, str]] = []
    quality = dict(results.quality.sections())
    samples = _float((results.header or {}).get("nr_of_samples"))
    n_frames = int(samples) if math.isfinite(samples) else 0

    def walk(prefix: str, value: Any, depth: int) -> None:
        if isinstance(value, Mapping) and depth < 2 and value:
            for k, v in value.items():
                walk(f"{prefix}, {quality_label(str(k))}" if prefix else quality_label(str(k)), v, depth + 1)
        else:
            rows.append((prefix, _quality_value(value)))

    frame = quality.pop("frame_rms_mm", None)
    if isinstance(frame, Mapping):
        rows.append(("marker RMS residual", f"mean {_fmt(_float(frame.get('mean')))} mm, "
                                            f"max {_fmt(_float(frame.get('max')))} mm"))
    markers = quality.pop("marker_residuals_mm", None)
    if isinstance(markers, Mapping):
        rows.extend(_markers(markers, n_frames))
    for key, name in (("bridged_frames", "bridged frames (short gaps)"), ("missing_frames", "missing frames (long gaps)")):
        value = quality.pop(key, None)
        if isinstance(value, Mapping):
            rows.append((name, _counts(value)))
        elif value is not None:
            rows.append((name, _quality_value(value)))
    iterations = quality.pop("ik_iterations", None)
    if isinstance(iterations, Mapping):
        rows.append((QUALITY_NAMES["ik_iterations"], f"mean {_fmt(_float(iterations.get('mean')), 2)}, "
                                                     f"max {_fmt(_float(iterations.get('max')))}"))
    filt = quality.pop("filter", None)
    if isinstance(filt, Mapping):
        rows.append(("filter", f"{_fmt(_float(filt.get('cutoff_hz')))} Hz low-pass, {filt.get('mode', '')}".rstrip(", ")))
    pelvis = quality.pop("pelvis_residuals", None)
    if isinstance(pelvis, Mapping) and "force_rms_N" in pelvis:
        rows.extend(_pelvis(pelvis, ""))
    elif pelvis is not None:
        walk("pelvis residuals", pelvis, 1)
    measured = quality.pop("pelvis_residuals_measured_frames", None)
    if isinstance(measured, Mapping) and "force_rms_N" in measured:
        n = measured.get("frames")
        rows.extend(_pelvis(measured, f", measured loads ({_fmt(_float(n))} frames)" if n is not None
                            else ", measured loads"))
    elif measured is not None:
        walk("pelvis residuals, measured loads", measured, 1)
    valid = quality.pop("kinetics_valid_frames", None)
    if isinstance(valid, Mapping):
        rows.append((QUALITY_NAMES["kinetics_valid_frames"],
                     ", ".join(f"{s} {_fmt(_float(v), 6)}" for s, v in sorted(valid.items())) +
                     (f" of {n_frames}" if n_frames else "")))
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
    warnings = quality.pop("calibration_warnings", None)
    notes = quality.pop("notes", None) or []
    if quality:
        walk("", quality, 0)
    if isinstance(warnings, (list, tuple)):
        rows.extend(("calibration warning", str(w)) for w in warnings)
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
    cycles = results.cycles
    n = {s: sum(1 for c in cycles if c.side == s) for s in ("L", "R")}
    ok = {s: sum(1 for c in cycles if c.side == s and c.valid_kinematics) for s in ("L", "R")}
    lines = [f"{results.name}: {len(results.channels)} channels, cycles L {ok['L']}/{n['L']} R {ok['R']}/{n['R']}"]
    parts = [f"{k} {_quality_value(v)}" for k, v in subject.items() if k in ("mass", "height", "sex")]
    if parts:
        lines.append("subject " + ", ".join(parts))
    if results.provenance.gaittool_version:
        lines.append(f"gaittool {results.provenance.gaittool_version}")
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
    The DOFs the subject model did not solve come from the model file next to the results
    (:func:`gaittool.tui.channels.untracked_dofs`).
    """
    from pathlib import Path

    from gaittool.tui.channels import group_channels, untracked_dofs

    folder = Path(results.path).parent if results.path else None
    return TrialView(groups=group_channels(results.channels, untracked=untracked_dofs(results, folder)),
                     parameters=parameter_rows(results, normative=normative) if parameters else None,
                     events=event_rows(results), cycles=cycle_rows(results), quality=quality_rows(results),
                     summary=summary_lines(results))
