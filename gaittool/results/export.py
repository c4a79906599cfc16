"""Exports of a results file for other tools: CSV, OpenSim .mot (coordinates) and .sto (moments).

* CSV: ``time`` + one column per time-series channel at the trial's rate; one header row whose
  names carry the unit in brackets (``time [s]``, ``Rotation RKneeFlex [deg]``), so that
  spreadsheets and ``pandas.read_csv`` read numbers; a missing sample is an empty field.
* ``.mot``: the clinical angles as gait2392 coordinates in degrees (``inDegrees=yes``), the pelvis
  translation in metres, in OpenSim's ground frame (X forward, Y up, Z right; gaittool's lab frame
  is X forward, Y left, Z up). The pelvis orientation is re-decomposed exactly into gait2392's
  tilt-list-rotation sequence; the joints map by sign (the sequences agree, the segment frames
  are the two models' own). The table is :data:`COORDINATES` and docs/mox.md.
  A frame with a missing value is left out of .mot and .sto (OpenSim's Storage cannot read NaN).
* ``.sto``: the joint moments in N·m as gait2392 generalised forces (``hip_flexion_r_moment``...),
  with the sign of the coordinate they act on, and the pelvis residual forces as
  ``pelvis_t?_force``; the residual moments keep gaittool's names (lab frame).
"""
from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from gaittool.errors import InputError
from gaittool.io.atomic import atomic_write_text
from gaittool.io.mox import channel_decimals, format_decimals
from gaittool.kinematics.angles import ANGLE_SIGNS, MOMENT_SIGNS, clinical_to_q
from gaittool.dofs import DOF
from gaittool.io import channel_labels as L
from gaittool.data import TrialResults

#: gait2392 coordinate -> (gaittool DOF, sign): coordinate_deg = sign * clinical angle (deg).
#: Signs checked in OpenSim 4.6 on gait2392 (docs/mox.md): knee_angle < 0 is flexion,
#: subtalar_angle > 0 is inversion, lumbar_extension > 0 is a backward lean.
COORDINATES: dict[str, tuple[str, float]] = {}
for _s, _side in (("r", "R"), ("l", "L")):
    COORDINATES.update({
        f"hip_flexion_{_s}": (f"{_side}HipFlex", 1.0), f"hip_adduction_{_s}": (f"{_side}HipAbAd", 1.0),
        f"hip_rotation_{_s}": (f"{_side}HipRot", 1.0), f"knee_angle_{_s}": (f"{_side}KneeFlex", -1.0),
        f"ankle_angle_{_s}": (f"{_side}AnkleFlex", 1.0), f"subtalar_angle_{_s}": (f"{_side}AnklePron", -1.0),
    })
COORDINATES.update({"lumbar_extension": ("TrunkTilt", -1.0), "lumbar_bending": ("TrunkFlex", 1.0),
                    "lumbar_rotation": ("TrunkRot", 1.0)})

#: gaittool lab frame -> OpenSim ground frame: x_osim = LAB_TO_OSIM @ x_lab.
LAB_TO_OSIM = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

_PELVIS = ("PelvicTilt", "PelvicObl", "PelvicRot")


def _key(dof: str) -> str:
    return dof[1:] if dof[0] in "LR" and dof[1:] in ANGLE_SIGNS else dof


def _time_base(results: TrialResults) -> tuple[float, int]:
    """(rate, frames) of the trial's time series: the most common among the channels."""
    counts: dict[tuple[float, int], int] = {}
    for ch in results.channels.values():
        if ch.rate > 0 and len(ch.data) > 1:
            counts[(ch.rate, len(ch.data))] = counts.get((ch.rate, len(ch.data)), 0) + 1
    if not counts:
        raise InputError(results.path or results.name, "has no time-series channels to export",
                         "run gaittool solve for this trial first")
    return max(counts, key=counts.get)


def _series(results: TrialResults, label: str, n: int) -> np.ndarray:
    ch = results.channels.get(label)
    if ch is None or len(ch.data) != n:
        return np.full(n, np.nan)
    return np.asarray(ch.data, dtype=float)


def _fmt_column(x: np.ndarray, decimals: int, missing: str) -> list[str]:
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    out = format_decimals(np.where(ok, x, 0.0), decimals).split(" ") if len(x) else []
    for i in np.flatnonzero(~ok):
        out[i] = missing
    return out


def export_csv(results: TrialResults, path: str | PathLike) -> Path:
    """Write every time-series channel at the trial rate as CSV: one ``label [unit]`` header row, then the data."""
    rate, n = _time_base(results)
    chosen = [ch for ch in results.channels.values() if ch.rate == rate and len(ch.data) == n]
    cols = [_fmt_column(np.arange(n) / rate, 4, "")]
    cols += [_fmt_column(ch.data, channel_decimals(ch.label), "") for ch in chosen]
    head = ",".join(_csv_field(csv_name(label, unit)) for label, unit in
                    [("time", "s")] + [(ch.label, ch.unit) for ch in chosen])
    body = "\n".join(",".join(row) for row in zip(*cols))
    path = Path(path)
    atomic_write_text(path, f"{head}\n{body}\n")
    return path


def csv_name(label: str, unit: str) -> str:
    """The CSV column name of a channel: ``"Rotation RKneeFlex [deg]"``, the bare label when it has no unit."""
    return f"{label} [{unit}]" if unit else label


def split_csv_name(name: str) -> tuple[str, str]:
    """(label, unit) of a CSV column name (inverse of :func:`csv_name`)."""
    if name.endswith("]") and " [" in name:
        label, _, unit = name[:-1].rpartition(" [")
        return label, unit
    return name, ""


def _csv_field(text: str) -> str:
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


def read_csv(path: str | PathLike) -> tuple[list[str], list[str], np.ndarray]:
    """Read an :func:`export_csv` file: (labels, units, (N, M) data with NaN for empty fields)."""
    import csv

    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise InputError(path, "is empty", "give a CSV written by gaittool export")
    labels, units = zip(*(split_csv_name(name) for name in rows[0])) if rows[0] else ((), ())
    data = np.array([[float(v) if v != "" else np.nan for v in r] for r in rows[1:]], dtype=float)
    return list(labels), list(units), data.reshape(-1, len(rows[0]))


def pelvis_to_osim(tilt_deg: np.ndarray, obl_deg: np.ndarray, rot_deg: np.ndarray) -> np.ndarray:
    """gait2392 (pelvis_tilt, pelvis_list, pelvis_rotation), deg, from gaittool's clinical pelvis angles.

    R_lab = Rz(q_rot) Rx(q_obl) Ry(q_tilt) (docs/conventions.md, q from ``clinical_to_q``);
    R_osim = C R_lab Cᵀ with C = :data:`LAB_TO_OSIM`; gait2392's ground_pelvis joint is the
    body-fixed sequence R_osim = Rz(tilt) Rx(list) Ry(rotation) (gait2392 .osim, CustomJoint).

    Returns (T, 3) deg; NaN rows where any input angle is NaN.
    """
    q = clinical_to_q({"PelvicTilt": tilt_deg, "PelvicObl": obl_deg, "PelvicRot": rot_deg})
    ang = np.stack([q[:, DOF["PelvicRot"]], q[:, DOF["PelvicObl"]], q[:, DOF["PelvicTilt"]]], axis=1)
    out = np.full((len(ang), 3), np.nan)
    ok = np.isfinite(ang).all(axis=1) & np.isfinite(np.c_[tilt_deg, obl_deg, rot_deg]).all(axis=1)
    if ok.any():
        R = Rotation.from_euler("ZXY", ang[ok]).as_matrix()
        R_os = LAB_TO_OSIM @ R @ LAB_TO_OSIM.T
        out[ok] = np.degrees(Rotation.from_matrix(R_os).as_euler("ZXY"))
    return out


def _opensim_text(title: str, names: list[str], data: np.ndarray, *, in_degrees: bool, note: str) -> str:
    """OpenSim text table; frames with a missing value are left out (OpenSim's Storage reads "NaN"
    as 0 and shifts the rest of the row, so a NaN cannot be written) and counted in the header."""
    keep = np.isfinite(data).all(axis=1)
    dropped = int(np.sum(~keep))
    data = data[keep]
    rows = "\n".join("\t".join(f"{v:.8f}" for v in r) for r in data.tolist())
    note += f"\nFrames left out because a value was missing: {dropped}."
    return (f"{title}\nversion=1\nnRows={data.shape[0]}\nnColumns={data.shape[1]}\n"
            f"inDegrees={'yes' if in_degrees else 'no'}\n\n{note}\n\nendheader\n" + "\t".join(names) + "\n" + rows + "\n")


def mot_columns(results: TrialResults) -> tuple[list[str], np.ndarray]:
    """(column names, (T, 1 + k) data) of the .mot: time, then gait2392 coordinates in deg / m."""
    rate, n = _time_base(results)
    names, cols = ["time"], [np.arange(n) / rate]
    if all(L.angle_label(d) in results.channels for d in _PELVIS):
        pelvis = [_series(results, L.angle_label(d), n) for d in _PELVIS]
        pel = pelvis_to_osim(*pelvis)
        names += ["pelvis_tilt", "pelvis_list", "pelvis_rotation"]
        cols += [pel[:, 0], pel[:, 1], pel[:, 2]]
    for coord, dof, sign in (("pelvis_tx", "PelvisX", 1.0), ("pelvis_ty", "PelvisZ", 1.0), ("pelvis_tz", "PelvisY", -1.0)):
        if L.position_label(dof) in results.channels:
            names.append(coord)
            cols.append(sign * _series(results, L.position_label(dof), n))
    for coord, (dof, sign) in COORDINATES.items():
        if L.angle_label(dof) in results.channels:
            names.append(coord)
            cols.append(sign * _series(results, L.angle_label(dof), n))
    return names, np.column_stack(cols)


def export_mot(results: TrialResults, path: str | PathLike) -> Path:
    """Write the coordinates as an OpenSim motion file (gait2392 names, degrees)."""
    names, data = mot_columns(results)
    if len(names) == 1:
        raise InputError(results.path or results.name, "has no joint angle channels", "run gaittool solve first")
    note = ("gaittool kinematics as gait2392 coordinates; OpenSim ground frame (X forward, Y up, Z right).\n"
            "Angles are in degrees; pelvis translation in m is gaittool's pelvis origin.")
    path = Path(path)
    atomic_write_text(path, _opensim_text(results.name, names, data, in_degrees=True, note=note))
    return path


def sto_columns(results: TrialResults) -> tuple[list[str], np.ndarray]:
    """(column names, (T, 1 + k) data) of the moments .sto, N and N·m.

    generalised force on coordinate c = s_c * s_q * clinical_moment * mass / s_m, where s_c is the
    :data:`COORDINATES` sign, s_q the q -> clinical angle sign and s_m the tau -> clinical moment
    sign of ``kinematics/angles.py`` (so that a positive value drives the coordinate positive).
    """
    mass = (results.sidecar.get("subject") or {}).get("mass")
    if not mass:
        raise InputError(results.path or results.name, "has no subject mass in its sidecar",
                         "re-run gaittool solve with the subject mass in session.toml")
    rate, n = _time_base(results)
    names, cols = ["time"], [np.arange(n) / rate]
    for coord, axis, sign in (("pelvis_tx_force", "X", 1.0), ("pelvis_ty_force", "Z", 1.0), ("pelvis_tz_force", "Y", -1.0)):
        label = L.pelvis_residual_label("Force", axis)
        if label in results.channels:
            names.append(coord)
            cols.append(sign * _series(results, label, n))
    for coord, (dof, sign) in COORDINATES.items():
        label = L.moment_label(dof)
        if label in results.channels:
            s = sign * ANGLE_SIGNS[_key(dof)][0] / MOMENT_SIGNS[_key(dof)]
            names.append(f"{coord}_moment")
            cols.append(s * _series(results, label, n) * float(mass))
    for a in "XYZ":
        label = L.pelvis_residual_label("Moment", a)
        if label in results.channels:
            names.append(label.replace(" ", "_"))
            cols.append(_series(results, label, n))
    return names, np.column_stack(cols)


def export_sto(results: TrialResults, path: str | PathLike) -> Path:
    """Write the joint moments (N·m) as an OpenSim storage file with gait2392 generalised-force names."""
    names, data = sto_columns(results)
    if len(names) == 1:
        raise InputError(results.path or results.name, "has no joint moment channels",
                         "run gaittool solve with force plates first")
    note = ("gaittool inverse dynamics as gait2392 generalised forces (N, N m); pelvis forces in OpenSim ground\n"
            "axes; Residual_Pelvis.Moment.* in gaittool's lab frame (X forward, Y left, Z up).")
    path = Path(path)
    atomic_write_text(path, _opensim_text("Inverse Dynamics", names, data, in_degrees=False, note=note))
    return path


def read_opensim_table(path: str | PathLike) -> tuple[dict, list[str], np.ndarray]:
    """Read an OpenSim .mot / .sto text table: (header key=value dict, column names, (N, M) data)."""
    path = Path(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    except StopIteration:
        raise InputError(path, "has no 'endheader' line", "give an OpenSim .mot or .sto file") from None
    meta = {"title": lines[0].strip() if end > 0 else ""}
    for line in lines[1:end]:
        if "=" in line:
            key, _, value = line.partition("=")
            meta[key.strip()] = value.strip()
    names = lines[end + 1].split("\t") if "\t" in lines[end + 1] else lines[end + 1].split()
    rows = [line.split() for line in lines[end + 2:] if line.strip()]
    data = np.array(rows, dtype=float).reshape(-1, len(names))
    return meta, [n.strip() for n in names], data


FORMATS = {"csv": (export_csv, ".csv"), "mot": (export_mot, ".mot"), "sto": (export_sto, ".sto")}


def export_results(results_path: str | PathLike, fmt: str, out: str | PathLike | None = None) -> Path:
    """Read a results pair and write it in ``fmt`` (csv, mot or sto); default OUT is TRIAL.<fmt> beside it."""
    from gaittool.results.store import read_results, result_paths

    fmt = fmt.lower().lstrip(".")
    if fmt not in FORMATS:
        raise InputError(None, f"export format '{fmt}' is not one of {', '.join(FORMATS)}",
                         "use --format csv, mot or sto")
    results = read_results(results_path)
    writer, suffix = FORMATS[fmt]
    target = Path(out) if out is not None else result_paths(results_path)[0].with_suffix(suffix)
    if target.is_dir():
        target = target / (results.name + suffix)
    return writer(results, target)
