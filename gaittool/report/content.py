"""What a report shows, gathered from one or more trials' results: per-side cycles of a channel, toe-off
timing, pooled spatio-temporal parameters, gait indices, events, excluded cycles and quality figures.

Input: a list of :class:`gaittool.data.TrialResults` (one per walking trial of the session).
Cycles are (n, 101) arrays over 0..100 % of the gait cycle; parameters are in SI units (the
sidecar's), converted for display only by :func:`format_value`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaittool.gait.indices import GPS_VARIABLES, GaitProfile, gait_deviation_index, gait_profile, gdi_model
from gaittool.gait.normative import PARAMETER_UNITS, Normative, side_sign
from gaittool.gait.parameters import PARAMETERS as GAIT_PARAMETERS
from gaittool.dofs import DOF_NAMES
from gaittool.io import channel_labels as L

SIDES = ("L", "R")

#: Decimals printed per display unit.
_UNIT_DECIMALS = {"m/s": 2, "m": 3, "s": 3, "%": 1, "deg": 1, "steps/min": 1, "mm": 1}


def parameter_display(name: str) -> tuple[str, str, float, int]:
    """(label, display unit, factor from the stored SI value, decimals) of a spatio-temporal parameter.

    Labels, units and factors are those of ``gait/parameters.py`` (``PARAMETERS``); a name it does not
    know is printed as it is, unscaled.
    """
    if name in GAIT_PARAMETERS:
        label, _, unit, factor = GAIT_PARAMETERS[name]
        return label, "% cycle" if unit == "%" else unit, factor, _UNIT_DECIMALS.get(unit, 3)
    unit = PARAMETER_UNITS.get(name, "")
    return (name.replace("_", " ").strip().capitalize(), unit, 1.0, _UNIT_DECIMALS.get(unit, 3))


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


def _side_cycles(tr, side: str) -> list:
    return [c for c in tr.cycles if c.side == side]


#: Ground reaction base name -> axis of the foot's GRF channel (lab frame: X progression, Y left, Z up).
GRF_AXES = {"Vertical": "Z", "AnteriorPosterior": "X", "MedioLateral": "Y"}


def channel_label(kind: str, base: str, side: str) -> str:
    """Results label of a template channel (``io/channel_labels.py``): ``("angle", "KneeFlex", "L")`` ->
    ``"Rotation LKneeFlex"``; a side-less DOF gets its per-side cycle copy (``"L.Rotation PelvicTil"``);
    ``FootProgress`` -> ``"LProgression"``; muscles -> ``"Activation soleus_l"``; ground reactions
    ``("grf", "Vertical", "L")`` -> ``"L.GRF.Z"``."""
    if kind == "angle" and base == "FootProgress":
        return L.progression_label(side)
    if kind == "grf":
        return L.foot_grf_label(side, GRF_AXES[base])
    if kind in ("activation", "force"):
        return L.muscle_label(kind.capitalize(), base, side)
    make = {"angle": L.angle_label, "moment": L.moment_label, "power": L.power_label}[kind]
    if side + base in DOF_NAMES:
        return make(side + base)
    return L.cycle_label(make(base), side)


def find_channel(tr, kind: str, base: str, side: str):
    """The Channel of ``kind`` and base name ``base`` for ``side`` in one trial, or None."""
    return tr.channels.get(channel_label(kind, base, side))


def side_curves(results: list, kind: str, base: str, side: str) -> SideCurves | None:
    """Pooled cycles of one channel and side over trials (None when no trial has any).

    The results writer normalises each channel on the valid cycles only (``results/channels.py``:
    valid kinetics for moments, powers, forces and activations, valid kinematics otherwise), and
    blanks with NaN the rows of side-less channels that must not be used; all-NaN rows are dropped.
    Left cycles of pelvic obliquity/rotation and trunk lean/rotation are mirrored (:func:`side_sign`).
    """
    blocks, unit, excluded = [], "", 0
    flag = "valid_kinetics" if kind in L.KINETIC_KINDS else "valid_kinematics"
    for tr in results:
        ch = find_channel(tr, kind, base, side)
        if ch is None or ch.cycles is None or len(ch.cycles) == 0:
            continue
        blocks.append(side_sign(kind, base, side) * np.asarray(ch.cycles, dtype=float))
        unit = ch.unit
        excluded += sum(not getattr(c, flag) for c in _side_cycles(tr, side))
    if not blocks:
        return None
    cyc = np.vstack(blocks)
    cyc = cyc[np.isfinite(cyc).any(axis=1)]
    if len(cyc) == 0:
        return None
    return SideCurves(cycles=cyc, unit=unit, n_excluded=excluded)


def is_constant(sc: SideCurves) -> bool:
    """Whether every cycle holds one and the same value: a DOF the solver left fixed (not tracked)."""
    values = sc.cycles[np.isfinite(sc.cycles)]
    return len(values) > 0 and float(values.max() - values.min()) == 0.0


def foot_off_percent(results: list, side: str) -> float:
    """Mean foot off, % of the gait cycle, over the side's valid cycles with a detected foot off (NaN if none)."""
    vals = []
    for tr in results:
        for c in _side_cycles(tr, side):
            start, end, fo = c.start, c.end, c.foot_off
            if c.valid_kinematics and math.isfinite(fo) and end > start:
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
        for ev in sorted(tr.events, key=lambda e: e.time):
            out.append((tr.name, ev.side, ev.label, ev.time, ev.method))
    return out


def excluded_cycles(results: list) -> list[tuple[str, str, float, float, str]]:
    """(trial, side, start s, end s, reason) of every cycle excluded from kinematics or kinetics."""
    out = []
    for tr in results:
        for c in tr.cycles:
            if not (c.valid_kinematics and c.valid_kinetics):
                out.append((tr.name, c.side, c.start, c.end, c.reason or "not stated"))
    return out


def cycle_counts(results: list) -> dict[str, tuple[int, int, int]]:
    """Per side: (cycles, valid for kinematics, valid for kinetics)."""
    out = {}
    for side in SIDES:
        cyc = [c for tr in results for c in _side_cycles(tr, side)]
        out[side] = (len(cyc), sum(c.valid_kinematics for c in cyc), sum(c.valid_kinetics for c in cyc))
    return out


def _scalar_text(v) -> str:
    if v is None:
        return "\u2013"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return format_value(v, 2 if abs(v) < 10 else 1)
    return str(v)


def _nonzero(d: dict) -> str:
    items = [(k, int(v)) for k, v in d.items() if isinstance(v, (int, float)) and v]
    if not items:
        return "none"
    return f"{sum(v for _, v in items)} in total: " + ", ".join(f"{k} {v}" for k, v in items)


#: A marker is flagged when its largest residual exceeds this (mm) or its mean exceeds MEAN_RESIDUAL_FLAG_MM:
#: the upper ends of OpenSim's IK guidance ("maximum marker error generally less than 2-4 cm, RMS under
#: 2 cm"; OpenSim documentation, Simulation with OpenSim - Best Practices).
MAX_RESIDUAL_FLAG_MM = 40.0
MEAN_RESIDUAL_FLAG_MM = 20.0


def flagged_markers(results: list) -> list[tuple[str, float, float]]:
    """(marker, largest max mm, largest mean mm) of every marker over the limits, in any trial, by name."""
    worst: dict[str, list[float]] = {}
    for tr in results:
        for m, r in (tr.quality.marker_residuals_mm or {}).items():
            if not isinstance(r, dict):
                continue
            vals = [float(r[k]) if r.get(k) is not None else float("nan") for k in ("max", "mean")]
            old = worst.setdefault(m, [float("nan"), float("nan")])
            worst[m] = [float(np.fmax(o, v)) for o, v in zip(old, vals)]
    return [(m, mx, mean) for m, (mx, mean) in sorted(worst.items())
            if mx > MAX_RESIDUAL_FLAG_MM or mean > MEAN_RESIDUAL_FLAG_MM]


def _q_marker_residuals(v):
    means = {m: r.get("mean") for m, r in v.items() if isinstance(r, dict) and r.get("mean") is not None}
    maxes = {m: r.get("max") for m, r in v.items() if isinstance(r, dict) and r.get("max") is not None}
    missing = {m: r.get("missing_frames", 0) for m, r in v.items() if isinstance(r, dict)}
    rows = []
    if means:
        worst = max(means, key=means.get)
        rows.append(("marker residual, mean (mm)",
                     f"{np.mean(list(means.values())):.1f} over {len(means)} markers; largest {worst} {means[worst]:.1f}"))
    if maxes:
        worst = max(maxes, key=maxes.get)
        rows.append(("marker residual, max (mm)", f"{maxes[worst]:.1f} ({worst})"))
    big = [(m, maxes.get(m, float("nan")), means.get(m, float("nan"))) for m in sorted(set(maxes) | set(means))
           if (maxes.get(m) or 0.0) > MAX_RESIDUAL_FLAG_MM or (means.get(m) or 0.0) > MEAN_RESIDUAL_FLAG_MM]
    if big:
        rows.append((f"markers over {MAX_RESIDUAL_FLAG_MM:.0f} mm max or {MEAN_RESIDUAL_FLAG_MM:.0f} mm mean residual",
                     "CHECK: " + "; ".join(f"{m} max {mx:.1f} mm, mean {mn:.1f} mm" for m, mx, mn in big), True))
    untracked = sorted(m for m, r in v.items() if isinstance(r, dict) and r.get("mean") is None)
    if untracked:
        rows.append(("markers never seen", ", ".join(untracked)))
    rows.append(("marker gaps (missing frames)", _nonzero({m: n for m, n in missing.items() if m not in untracked})))
    return rows


def _q_reserves(v):
    rows = []
    for side, per_dof in v.items():
        peaks = {d: r.get("max_abs") for d, r in per_dof.items() if isinstance(r, dict) and r.get("max_abs") is not None}
        rms = {d: r.get("rms") for d, r in per_dof.items() if isinstance(r, dict) and r.get("rms") is not None}
        if peaks and max(peaks.values()) < 0.005:
            rows.append((f"reserve actuators {side} (N\u00b7m)", "not used (all below 0.005 N\u00b7m)"))
        elif peaks:
            worst = max(peaks, key=peaks.get)
            rows.append((f"reserve actuators {side} (N\u00b7m)",
                         f"largest |moment| {peaks[worst]:.2f} ({worst}); RMS " +
                         ", ".join(f"{d} {r:.2f}" for d, r in rms.items())))
    return rows


def _q_pelvis(v, frames: str):
    if not v:
        return [(f"pelvis residuals ({frames})", "not computed")]
    return [(f"pelvis residual force ({frames})", f"RMS {_scalar_text(v.get('force_rms_N'))} N "
             f"({_scalar_text(v.get('force_rms_percent_bw'))} % BW), max {_scalar_text(v.get('force_max_N'))} N"),
            (f"pelvis residual moment ({frames})", f"RMS {_scalar_text(v.get('moment_rms_Nm'))} N\u00b7m, "
             f"max {_scalar_text(v.get('moment_max_Nm'))} N\u00b7m")]


#: Unit suffixes of sidecar keys -> printed unit.
_KEY_UNITS = {"_percent_bw": "% BW", "_mm": "mm", "_Nm": "N\u00b7m", "_N": "N", "_deg": "deg", "_hz": "Hz",
              "_s": "s", "_m": "m", "_pct": "%"}


def human_key(key: str) -> str:
    """A sidecar key as a label with its unit: ``"force_rms_N"`` -> ``"force RMS (N)"``."""
    key, unit = str(key), ""
    for suffix, text in _KEY_UNITS.items():
        if key.endswith(suffix) and len(key) > len(suffix):
            key, unit = key[: -len(suffix)], text
            break
    words = [{"rms": "RMS", "max": "max", "bw": "BW", "ik": "IK", "grf": "GRF"}.get(w, w) for w in key.split("_") if w]
    return " ".join(words) + (f" ({unit})" if unit else "")


def _q_disagreements(v):
    if not v:
        return [("event disagreements", "none")]
    text = "; ".join(f"{d[0]} {d[1]} at {float(d[2]):.2f} s: {'/'.join(d[3])} differ by {d[4]} frames"
                     for d in v[:4] if isinstance(d, (list, tuple)) and len(d) >= 5)
    return [("event disagreements", f"{len(v)}" + (f": {text}" if text else "") + (" ..." if len(v) > 4 else ""))]


_QUALITY = {
    "marker_residuals_mm": _q_marker_residuals,
    "frame_rms_mm": lambda v: [("frame RMS residual (mm)", f"mean {_scalar_text(v.get('mean'))}, max {_scalar_text(v.get('max'))}")],
    "bridged_frames": lambda v: [("bridged frames per DOF (short gaps)", _nonzero(v))],
    "missing_frames": lambda v: [("missing frames per DOF (long gaps)", _nonzero(v))],
    "outliers": lambda v: [("marker outliers down-weighted", f"{len(v)}" + (": " + "; ".join(
        f"{o[0]} frames {o[1]}-{o[2]}" for o in v[:4]) if v else "") + (" ..." if len(v) > 4 else ""))],
    "ik_iterations": lambda v: [("IK iterations", f"mean {_scalar_text(v.get('mean'))}, max {_scalar_text(v.get('max'))}")],
    "filter": lambda v: [("filter", f"{_scalar_text(v.get('cutoff_hz'))} Hz, {v.get('mode', '')}")],
    "pelvis_residuals": lambda v: _q_pelvis(v, "all frames"),
    "pelvis_residuals_measured_frames": lambda v: _q_pelvis(v, "frames with measured loads"),
    "calibration_warnings": lambda v: [("calibration warning", str(w)) for w in v] or [("calibration warnings", "none")],
    "kinetics_valid_frames": lambda v: [("frames with valid kinetics", ", ".join(f"{k} {x}" for k, x in v.items()))],
    "reserves_Nm": _q_reserves,
    "event_disagreements": _q_disagreements,
    "notes": lambda v: [("note", str(n)) for n in v],
    "muscle_solver_paths": lambda v: [("muscle solver (share of frames)", ", ".join(
        f"{_SOLVER_PATHS.get(k, human_key(k))} {100 * float(x):.0f} %" for k, x in v.items()))],
}

_SOLVER_PATHS = {"active_set_certified": "active set, KKT-certified", "piqp": "PIQP"}



def quality_rows(results: list) -> list[tuple[str, str, str, bool]]:
    """(trial, item, value, flagged) rows summarising each trial's sidecar ``quality`` section.

    The sections written by ``results/store.py`` and the pipeline (marker residuals, gaps, bridged
    frames, outliers, pelvis residuals, reserve actuators, event disagreements, calibration warnings,
    notes) get a dedicated summary; any other entry is printed with :func:`human_key` labels (dicts one
    row per key, long lists as a count). ``flagged`` marks a value that needs checking (markers over
    the residual limits).
    """
    rows = []
    for tr in results:
        for key, val in tr.quality.sections():
            if key in _QUALITY and isinstance(val, (dict, list, tuple)):
                found = _QUALITY[key](val)
            elif isinstance(val, dict):
                found = [(f"{human_key(key)}: {human_key(k)}", _short(v)) for k, v in val.items()]
            elif isinstance(val, (list, tuple)):
                found = [(human_key(key), _short(val))]
            else:
                found = [(human_key(key), _scalar_text(val))]
            rows.extend((tr.name, r[0], r[1], bool(r[2]) if len(r) > 2 else False) for r in found)
    return rows


def _short(v) -> str:
    if isinstance(v, (list, tuple)):
        if not v:
            return "none"
        return f"{len(v)} entries" if len(v) > 3 else "; ".join(
            " ".join(_scalar_text(x) for x in item) if isinstance(item, (list, tuple)) else _scalar_text(item)
            for item in v)
    if isinstance(v, dict):
        return ", ".join(f"{k} {_scalar_text(x)}" for k, x in list(v.items())[:6]) + (" ..." if len(v) > 6 else "")
    return _scalar_text(v)


def marker_residuals(results: list) -> dict[str, float]:
    """Mean residual per marker, mm, averaged over trials (``Quality.marker_residuals_mm``)."""
    sums: dict[str, list[float]] = {}
    for tr in results:
        per_marker = tr.quality.marker_residuals_mm or {}
        for marker, r in per_marker.items():
            if isinstance(r, dict) and r.get("mean") is not None and math.isfinite(float(r["mean"])):
                sums.setdefault(marker, []).append(float(r["mean"]))
    return {k: float(np.mean(v)) for k, v in sums.items()}
