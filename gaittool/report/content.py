"""What a report shows, gathered from one or more trials' results: per-side cycles of a channel, toe-off
timing, pooled spatio-temporal parameters, gait indices, events, excluded cycles and quality figures.

Input: a list of :class:`gaittool.results.data.TrialResults` (one per walking trial of the session).
Cycles are (n, 101) arrays over 0..100 % of the gait cycle; parameters are in SI units (the
sidecar's), converted for display only by :func:`format_value`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaittool.gait.indices import GPS_VARIABLES, GaitProfile, gait_deviation_index, gait_profile, gdi_model
from gaittool.gait.normative import PARAMETER_UNITS, Normative, channel_base

SIDES = ("L", "R")

#: Display of spatio-temporal parameters: name -> (label, display unit, scale from SI, decimals).
PARAMETER_DISPLAY: dict[str, tuple[str, str, float, int]] = {
    "walking_speed": ("Walking speed", "m/s", 1.0, 2),
    "belt_speed": ("Belt speed", "m/s", 1.0, 2),
    "cadence": ("Cadence", "steps/min", 1.0, 1),
    "stride_time": ("Stride time", "s", 1.0, 3),
    "step_time": ("Step time", "s", 1.0, 3),
    "stride_length": ("Stride length", "m", 1.0, 3),
    "step_length": ("Step length", "m", 1.0, 3),
    "step_width": ("Step width", "m", 1.0, 3),
    "stance_time": ("Stance time", "s", 1.0, 3),
    "swing_time": ("Swing time", "s", 1.0, 3),
    "stance_pct": ("Stance", "% cycle", 1.0, 1),
    "swing_pct": ("Swing", "% cycle", 1.0, 1),
    "single_support_pct": ("Single support", "% cycle", 1.0, 1),
    "double_support_pct": ("Double support", "% cycle", 1.0, 1),
    "single_support_time": ("Single support time", "s", 1.0, 3),
    "double_support_time": ("Double support time", "s", 1.0, 3),
    "foot_off_pct": ("Foot off", "% cycle", 1.0, 1),
    "foot_progression_angle": ("Foot progression angle", "deg", 1.0, 1),
}
_UNIT_DECIMALS = {"m/s": 2, "m": 3, "s": 3, "%": 1, "deg": 1, "steps/min": 1}


def parameter_display(name: str) -> tuple[str, str, float, int]:
    """(label, unit, scale, decimals) of a parameter; unknown names get a readable default."""
    if name in PARAMETER_DISPLAY:
        return PARAMETER_DISPLAY[name]
    unit = PARAMETER_UNITS.get(name, "")
    return (name.replace("_", " ").replace(".", " ").strip().capitalize(), unit, 1.0, _UNIT_DECIMALS.get(unit, 3))


def format_value(value: float, decimals: int) -> str:
    """Fixed-point text of a value, or an en dash when it is missing (None/NaN)."""
    if value is None or not math.isfinite(float(value)):
        return "\u2013"
    return f"{float(value):.{decimals}f}"


# --------------------------------------------------------------------------- channels and cycles

@dataclass(frozen=True)
class SideCurves:
    """A channel's cycles on one side pooled over trials."""

    cycles: np.ndarray          # (n, 101)
    unit: str
    n_excluded: int = 0         # cycles left out (invalid kinematics or kinetics)

    @property
    def mean(self) -> np.ndarray:
        return np.nanmean(self.cycles, axis=0)

    @property
    def sd(self) -> np.ndarray:
        return np.nanstd(self.cycles, axis=0, ddof=1) if len(self.cycles) > 1 else np.zeros(self.cycles.shape[1])


def _sidecar_cycles(tr, side: str) -> list[dict]:
    return [c for c in tr.sidecar.get("cycles", ()) if c.get("side") == side]


def _valid_mask(tr, side: str, kind: str, n: int) -> np.ndarray:
    """Which of a channel's n cycles to use: valid kinematics (angles) or valid kinetics (moments, powers).

    The channel's rows are taken to be the side's sidecar cycles in order when the counts agree;
    when they do not (the writer already kept only valid cycles), every row is used.
    """
    cyc = _sidecar_cycles(tr, side)
    if len(cyc) != n:
        return np.ones(n, dtype=bool)
    key = "valid_kinetics" if kind in ("moment", "power") else "valid_kinematics"
    return np.array([bool(c.get(key, True)) for c in cyc], dtype=bool)


def find_channel(tr, kind: str, base: str, side: str):
    """The Channel of ``kind`` and base name ``base`` for ``side`` in one trial, or None.

    A side-specific channel is preferred; a channel without side (pelvis, trunk in some writers)
    is returned for either side.
    """
    fallback = None
    for ch in tr.channels.values():
        if ch.kind != kind or channel_base(ch) != base:
            continue
        if ch.side == side:
            return ch
        if ch.side == "":
            fallback = ch
    return fallback


def side_curves(results: list, kind: str, base: str, side: str) -> SideCurves | None:
    """Pooled valid cycles of one channel and side over trials (None when no trial has it)."""
    blocks, unit, excluded = [], "", 0
    for tr in results:
        ch = find_channel(tr, kind, base, side)
        if ch is None or ch.cycles is None or len(ch.cycles) == 0:
            continue
        cyc = np.asarray(ch.cycles, dtype=float)
        if ch.side == side:
            keep = _valid_mask(tr, side, kind, len(cyc))
            excluded += int((~keep).sum())
            cyc = cyc[keep]
        blocks.append(cyc)
        unit = ch.unit
    if not blocks:
        return None
    cyc = np.vstack(blocks)
    cyc = cyc[np.isfinite(cyc).any(axis=1)]
    if len(cyc) == 0:
        return None
    return SideCurves(cycles=cyc, unit=unit, n_excluded=excluded)


def foot_off_percent(results: list, side: str) -> float:
    """Mean foot off, % of the gait cycle, over the side's valid cycles with a detected foot off (NaN if none)."""
    vals = []
    for tr in results:
        for c in _sidecar_cycles(tr, side):
            start, end, fo = (float(c.get(k, np.nan)) for k in ("start", "end", "foot_off"))
            if c.get("valid_kinematics", True) and math.isfinite(fo) and end > start:
                vals.append(100.0 * (fo - start) / (end - start))
    return float(np.mean(vals)) if vals else float("nan")


# --------------------------------------------------------------------------- parameters

def pooled_parameters(results: list) -> dict[str, dict[str, tuple[float, float, int]]]:
    """Spatio-temporal parameters pooled over trials: ``{name: {side: (mean, sd, n)}}``, SI units.

    Trials are combined as groups of n_i values with mean m_i and SD s_i:
    m = sum n_i m_i / N, s^2 = (sum (n_i - 1) s_i^2 + sum n_i (m_i - m)^2) / (N - 1)  (N = sum n_i).
    With one trial the sidecar's values are returned unchanged.
    """
    groups: dict[str, dict[str, list[tuple[float, float, int]]]] = {}
    for tr in results:
        for name, per_side in (tr.sidecar.get("parameters") or {}).items():
            for side, triple in per_side.items():
                if triple is None:
                    continue
                m, s, n = (list(triple) + [None, None, None])[:3]
                m = float("nan") if m is None else float(m)
                s = float("nan") if s is None else float(s)
                n = 1 if n is None else int(n)
                groups.setdefault(name, {}).setdefault(side, []).append((m, s, n))
    out: dict[str, dict[str, tuple[float, float, int]]] = {}
    for name, per_side in groups.items():
        out[name] = {}
        for side, items in per_side.items():
            items = [it for it in items if math.isfinite(it[0]) and it[2] > 0]
            if not items:
                out[name][side] = (float("nan"), float("nan"), 0)
                continue
            if len(items) == 1:
                out[name][side] = items[0]
                continue
            n = np.array([it[2] for it in items], dtype=float)
            m = np.array([it[0] for it in items])
            s = np.nan_to_num(np.array([it[1] for it in items]))
            total = n.sum()
            mean = float((n * m).sum() / total)
            var = ((n - 1) * s ** 2).sum() + (n * (m - mean) ** 2).sum()
            out[name][side] = (mean, float(math.sqrt(var / (total - 1))) if total > 1 else 0.0, int(total))
    return out


def outside_range(value: float, low: float, high: float) -> bool:
    """Whether a value lies outside the normal range [low, high] (False when either is unknown)."""
    if not all(math.isfinite(float(v)) for v in (value, low, high)):
        return False
    return value < low or value > high


# --------------------------------------------------------------------------- indices

def gps_cycles(results: list) -> dict[str, dict[str, np.ndarray]]:
    """Valid cycles of the 9 GPS variables per side (deg)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for side in SIDES:
        out[side] = {}
        for var in GPS_VARIABLES:
            sc = side_curves(results, "angle", var, side)
            if sc is not None:
                out[side][var] = sc.cycles
    return out


@dataclass(frozen=True)
class Indices:
    """GPS/MAP and GDI of a session; ``gdi`` is None with ``gdi_note`` saying why."""

    profile: GaitProfile
    gdi: dict | None
    gdi_note: str


def gait_indices(results: list, normative: Normative) -> Indices:
    """GPS, MAP and (when the normative set has individual normal cycles) the GDI per side."""
    cyc = gps_cycles(results)
    profile = gait_profile(cyc, normative)
    model = gdi_model(normative)
    if model is None:
        return Indices(profile, None, "GDI not computed: the normative data have no individual normal cycles "
                                      "of the 9 kinematic variables (build them with `gaittool normative build`)")
    gdi = {}
    for side in SIDES:
        per_var = cyc[side]
        counts = {len(v) for v in per_var.values()}
        if len(per_var) != len(GPS_VARIABLES) or len(counts) != 1:
            continue
        vals = gait_deviation_index(per_var, model)
        vals = vals[np.isfinite(vals)]
        if len(vals):
            gdi[side] = (float(vals.mean()), float(vals.std(ddof=1)) if len(vals) > 1 else 0.0, len(vals))
    note = "; ".join(model.notes)
    if not gdi:
        note = "GDI not computed: the 9 kinematic variables are not all available on either side"
    return Indices(profile, gdi or None, note)


# --------------------------------------------------------------------------- events, cycles, quality

def events(results: list) -> list[tuple[str, str, str, float, str]]:
    """(trial, side, label, time s, method) of every event, by trial then time."""
    out = []
    for tr in results:
        for ev in sorted(tr.sidecar.get("events", ()), key=lambda e: float(e.get("time", 0.0))):
            out.append((tr.name, ev.get("side", ""), ev.get("label", ""), float(ev.get("time", np.nan)),
                        ev.get("method", "")))
    return out


def excluded_cycles(results: list) -> list[tuple[str, str, float, float, str]]:
    """(trial, side, start s, end s, reason) of every cycle excluded from kinematics or kinetics."""
    out = []
    for tr in results:
        for c in tr.sidecar.get("cycles", ()):
            if not (c.get("valid_kinematics", True) and c.get("valid_kinetics", True)):
                out.append((tr.name, c.get("side", ""), float(c.get("start", np.nan)), float(c.get("end", np.nan)),
                            c.get("reason", "") or "not stated"))
    return out


def cycle_counts(results: list) -> dict[str, tuple[int, int, int]]:
    """Per side: (cycles, valid for kinematics, valid for kinetics)."""
    out = {}
    for side in SIDES:
        cyc = [c for tr in results for c in _sidecar_cycles(tr, side)]
        out[side] = (len(cyc), sum(bool(c.get("valid_kinematics", True)) for c in cyc),
                     sum(bool(c.get("valid_kinetics", True)) for c in cyc))
    return out


def _scalar_text(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return format_value(v, 4 if abs(v) < 1 else 2)
    return str(v)


def quality_rows(results: list) -> list[tuple[str, str, str]]:
    """(trial, item, value) rows summarising each trial's sidecar ``quality`` section.

    Scalars are printed as they are; a dict of scalars becomes one row per entry; a list becomes
    a count (and its items when short); per-marker residual dicts are summarised by their worst entry.
    """
    rows = []
    for tr in results:
        q = tr.sidecar.get("quality") or {}
        for key, val in q.items():
            item = key.replace("_", " ")
            if isinstance(val, dict):
                scalars = {k: v for k, v in val.items() if isinstance(v, (int, float, str, bool, np.number))}
                if len(scalars) > 8 and all(isinstance(v, (int, float, np.number)) for v in scalars.values()):
                    finite = {k: float(v) for k, v in scalars.items() if math.isfinite(float(v))}
                    if finite:
                        worst = max(finite, key=finite.get)
                        rows.append((tr.name, item, f"{len(finite)} entries, largest {worst} {_scalar_text(finite[worst])}"))
                    continue
                for k, v in scalars.items():
                    rows.append((tr.name, f"{item}: {k}", _scalar_text(v)))
                for k, v in val.items():
                    if k not in scalars:
                        rows.append((tr.name, f"{item}: {k}", _short(v)))
            elif isinstance(val, (list, tuple)):
                rows.append((tr.name, item, _short(val)))
            else:
                rows.append((tr.name, item, _scalar_text(val)))
    return rows


def _short(v) -> str:
    if isinstance(v, (list, tuple)):
        if not v:
            return "none"
        if len(v) <= 3:
            return "; ".join(_short(x) for x in v)
        return f"{len(v)} entries"
    if isinstance(v, dict):
        return ", ".join(f"{k} {_short(x)}" for k, x in list(v.items())[:4]) + (" ..." if len(v) > 4 else "")
    return _scalar_text(v)


def marker_residuals(results: list) -> dict[str, float]:
    """RMS residual per marker, mm, pooled over trials, from the ``residual`` channels or the quality section."""
    sums: dict[str, list[float]] = {}
    for tr in results:
        found = False
        for ch in tr.channels.values():
            if ch.kind == "residual" and "rms" not in ch.label.lower():
                d = np.asarray(ch.data, dtype=float)
                d = d[np.isfinite(d)]
                if len(d):
                    scale = 1000.0 if ch.unit == "m" else 1.0
                    sums.setdefault(ch.label.split(" ", 1)[-1], []).append(float(np.sqrt(np.mean((d * scale) ** 2))))
                    found = True
        if not found:
            per_marker = (tr.sidecar.get("quality") or {}).get("marker_residuals")
            if isinstance(per_marker, dict):
                for k, v in per_marker.items():
                    if isinstance(v, (int, float)) and math.isfinite(float(v)):
                        sums.setdefault(k, []).append(float(v) * (1000.0 if float(v) < 0.5 else 1.0))
    return {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in sums.items()}
