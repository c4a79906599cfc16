"""The per-cycle feature table: one row per gait cycle, for statistics over whole archives.

Row = one cycle of one side of one trial (schema in ``docs/features.md``):

* identification: subject, session, trial, side, cycle (index among the side's cycles, from 0),
  valid_kinematics, valid_kinetics, reason, start_s, end_s, foot_off_s;
* the cycle's spatio-temporal parameters and stability measures, in the units of their columns;
* for each time-series channel of the row's side (and the side-less pelvis and trunk angles; not
  the per-plate channels, whose loads belong to whichever foot stood on the plate):
  min, max, mean, sd and range over the cycle, over stance (heel strike to foot off) and over swing
  (foot off to the next heel strike), and the value at heel strike and at foot off.

Column names carry their unit, ``"<name> [<unit>] <phase> <stat>"`` (``"Rotation KneeFlex [deg]
stance max"``), so one header row gives numbers in pandas. Kinetic channels (moments, powers,
ground reactions) of a cycle without valid kinetics are left empty (NaN), never filled with
unmeasured loads; so are the kinematics of a cycle without valid kinematics.
"""
from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.io.atomic import atomic_write_bytes
from gaittool.io import channel_labels as L
from gaittool.data import TrialResults

#: Channel kinds summarised by default; muscle activations are added on request (43 per side).
DEFAULT_KINDS = ("angle", "moment", "power", "grf")
PHASES = ("cycle", "stance", "swing")
STATS = ("min", "max", "mean", "sd", "range")
ID_COLUMNS = ("subject", "session", "trial", "side", "cycle", "valid_kinematics", "valid_kinetics", "reason",
              "start_s", "end_s", "foot_off_s")
#: Per-cycle parameters: sidecar name -> (column, factor SI -> the column's unit).
PARAMETER_COLUMNS: dict[str, tuple[str, float]] = {
    "walking_speed": ("walking_speed [m/s]", 1.0), "cadence": ("cadence [steps/min]", 1.0),
    "stride_time": ("stride_time [s]", 1.0), "step_time": ("step_time [s]", 1.0),
    "stride_length": ("stride_length [m]", 1.0), "step_length": ("step_length [m]", 1.0),
    "step_width": ("step_width [m]", 1.0), "stance_time": ("stance_time [s]", 1.0),
    "swing_time": ("swing_time [s]", 1.0), "stance_pct": ("stance [%]", 1.0), "swing_pct": ("swing [%]", 1.0),
    "single_support_time": ("single_support_time [s]", 1.0), "single_support_pct": ("single_support [%]", 1.0),
    "double_support_time": ("double_support_time [s]", 1.0), "double_support_pct": ("double_support [%]", 1.0),
    "foot_progression": ("foot_progression [deg]", 180.0 / math.pi),
}
STABILITY_COLUMNS: dict[str, tuple[str, float]] = {
    "mos_ap_hs": ("mos_ap_heel_strike [mm]", 1000.0), "mos_ml_hs": ("mos_ml_heel_strike [mm]", 1000.0),
    "mtc": ("min_toe_clearance [mm]", 1000.0), "mtc_pct": ("min_toe_clearance_time [%]", 1.0),
}


def channel_base(label: str, side: str) -> str | None:
    """The side-free name of a channel of ``side`` (``"Rotation RKneeFlex"`` -> ``"Rotation KneeFlex"``,
    ``"R.GRF.Z"`` -> ``"GRF.Z"``, ``"RProgression"`` -> ``"Progression"``), or None if it is the other side's."""
    quantity, _, name = label.partition(" ")
    if name and name[:1] in ("L", "R") and name[1:2].isupper():
        return f"{quantity} {name[1:]}" if name[0] == side else None
    if label[:2] in ("L.", "R."):
        return label[2:] if label[0] == side else None
    if label in ("LProgression", "RProgression"):
        return label[1:] if label[0] == side else None
    return label


def _stats(x: np.ndarray) -> list[float]:
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return [math.nan] * len(STATS)
    return [float(x.min()), float(x.max()), float(x.mean()),
            float(x.std(ddof=1)) if len(x) > 1 else math.nan, float(x.max() - x.min())]


def cycle_rows(results: TrialResults, *, subject: str = "", session: str = "",
               kinds: Sequence[str] = DEFAULT_KINDS) -> list[dict]:
    """The feature rows (dicts, columns in order) of one trial's results (module docstring)."""
    side_car = results.sidecar
    cycles = sorted(results.cycles, key=lambda c: (c.side, c.start))
    per = side_car.get("per_cycle", {})
    stab = {(r["side"], round(float(r["start"]), 6)): r for r in side_car.get("stability", {}).get("per_cycle", [])}
    series = [(lab, ch, np.asarray(ch.data, float), np.arange(len(ch.data)) / ch.rate)   # (label, channel, x, t)
              for lab, ch in results.channels.items()   # a DOF not tracked is exactly constant
              if ch.rate > 0 and ch.kind in kinds and len(ch.data) > 1 and not lab.startswith("FP")
              and np.isfinite(ch.data).any() and np.nanmax(ch.data) > np.nanmin(ch.data)]
    rows = []
    index = {"L": 0, "R": 0}
    for c in cycles:
        s, t0, t1, fo = c.side, c.start, c.end, c.foot_off
        row = {"subject": subject, "session": session, "trial": results.name, "side": s, "cycle": index[s],
               "valid_kinematics": c.valid_kinematics, "valid_kinetics": c.valid_kinetics,
               "reason": c.reason, "start_s": t0, "end_s": t1, "foot_off_s": fo}
        index[s] += 1
        starts = per.get("cycle_start", {}).get(s, [])
        k = next((i for i, v in enumerate(starts) if v is not None and abs(v - t0) < 1e-6), None)
        for name, (column, factor) in PARAMETER_COLUMNS.items():
            v = per.get(name, {}).get(s, [])
            row[column] = float(v[k]) * factor if k is not None and k < len(v) and v[k] is not None else math.nan
        st = stab.get((s, round(t0, 6)), {})
        for name, (column, factor) in STABILITY_COLUMNS.items():
            v = st.get(name)
            row[column] = float(v) * factor if v is not None else math.nan
        windows = {"cycle": (t0, t1), "stance": (t0, fo), "swing": (fo, t1)}
        for label, ch, x, t in series:
            base = channel_base(label, s)
            if base is None:
                continue
            valid = c.valid_kinetics if ch.kind in L.KINETIC_KINDS else c.valid_kinematics
            name = f"{base} [{ch.unit}]"
            for phase in PHASES:
                a, b = windows[phase]
                inside = x[:0]                  # the samples at a - 1e-9 <= t <= b + 1e-9 (t is sorted)
                if valid and np.isfinite(a) and np.isfinite(b):
                    inside = x[np.searchsorted(t, a - 1e-9, "left"):np.searchsorted(t, b + 1e-9, "right")]
                for stat, value in zip(STATS, _stats(inside)):
                    row[f"{name} {phase} {stat}"] = value
            for event, when in (("heel strike", t0), ("foot off", fo)):
                row[f"{name} at {event}"] = (float(np.interp(when, t, x, left=math.nan, right=math.nan))
                                             if valid and np.isfinite(when) else math.nan)
        rows.append(row)
    return rows


def columns_of(rows: Iterable[dict]) -> list[str]:
    """Union of the rows' columns in first-seen order (trials of different marker sets differ)."""
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    return list(seen)


def write_table(rows: list[dict], path: str | Path) -> Path:
    """Write the rows atomically as CSV (one header row, empty cell for NaN) or, for a ``.parquet``
    path, as Parquet (needs pyarrow)."""
    path = Path(path)
    columns = columns_of(rows)
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:
            raise InputError(path, "needs pyarrow to be written as Parquet",
                             "pip install pyarrow, or give a .csv file name") from exc
        table = pa.table({c: [r.get(c) for r in rows] for c in columns})
        buffer = pa.BufferOutputStream()
        pq.write_table(table, buffer)
        atomic_write_bytes(path, buffer.getvalue().to_pybytes())
        return path
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        writer.writerow(["" if isinstance(v, float) and math.isnan(v) else
                         (repr(v) if isinstance(v, float) else v) for v in (r.get(c, math.nan) for c in columns)])
    atomic_write_bytes(path, text.getvalue().encode("utf-8"))
    return path
