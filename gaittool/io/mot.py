"""OpenSim ``.mot`` ground reaction forces as type-0 force plates.

An OpenSim GRF file (``subject01_walk1_grf.mot``) is a header ending in
``endheader``, one line of column names, then rows of numbers. Each foot's load
is a column triplet family with a common prefix: ``<prefix>force_v{x,y,z}`` (N),
``<prefix>force_p{x,y,z}`` (point of application, m) and ``<prefix>torque_{x,y,z}``
(free moment about that point, N·m), all in the ground frame (OpenSim: Y up).
Prefixes seen in the OpenSim example data: ``ground_`` / ``1_ground_`` and
``right_foot_`` / ``left_foot_``.

The plates are :class:`~gaittool.io.trial.ForcePlate` of type 0 with
``lab_forces`` in the frame the caller rotates them into (:func:`rotate_plate`);
a .mot has no plate geometry, so the corners are the bounding rectangle of the
loaded centre-of-pressure path (:func:`lab_force_plate`).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.io.frame import rotate
from gaittool.io.plausibility import check_vertical_force, first_non_number
from gaittool.io.trial import ForcePlate

COP_LOAD = 20.0
"""Vertical force (N) above which a sample's COP counts for the plate outline."""

_COL = re.compile(r"^(?P<pre>.*?)(?P<kind>force_v|force_p|torque_)(?P<ax>[xyz])$")


def lab_force_plate(force: np.ndarray, cop: np.ndarray, free_moment: np.ndarray, *, analog_rate: float,
                    name: str, up_axis: int = 2) -> ForcePlate:
    """A type-0 ForcePlate from lab-frame force (N), COP (m) and free moment (N·m), each (Ta, 3).

    NaN COP samples (unloaded) are kept as NaN. The corners are the bounding
    rectangle (5 cm margin) of the COP where the vertical force along ``up_axis``
    exceeds 20 N, at the median COP height, in C3D corner order with the plate z
    axis pointing down; a plate that is never loaded gets a 1 m square at the origin.
    """
    force = np.asarray(force, dtype=float)
    cop = np.asarray(cop, dtype=float)
    free_moment = np.asarray(free_moment, dtype=float)
    h = [i for i in range(3) if i != up_axis]
    loaded = (np.abs(force[:, up_axis]) > COP_LOAD) & np.isfinite(cop).all(axis=1)
    if loaded.any():
        lo = cop[loaded][:, h].min(axis=0) - 0.05
        hi = cop[loaded][:, h].max(axis=0) + 0.05
        height = float(np.median(cop[loaded][:, up_axis]))
    else:
        lo, hi, height = np.array([-0.5, -0.5]), np.array([0.5, 0.5]), 0.0
    corners = np.zeros((4, 3))
    # plate x = +h0, plate y = -h1 (so that x × y points down when h0, h1, up are right-handed)
    for k, (a, b) in enumerate(((hi[0], lo[1]), (lo[0], lo[1]), (lo[0], hi[1]), (hi[0], hi[1]))):
        corners[k, h[0]], corners[k, h[1]], corners[k, up_axis] = a, b, height
    if up_axis == 1:  # (z, x) horizontal order flips the handedness: mirror the corner order
        corners = corners[[3, 2, 1, 0]]
    channels = np.concatenate([force, cop, free_moment], axis=1)
    return ForcePlate(type=0, corners=corners, origin=np.zeros(3), channels=channels, analog_rate=float(analog_rate),
                      units=("N",) * 3 + ("m",) * 3 + ("N.m",) * 3, name=name,
                      lab_forces={"force": force, "cop": cop, "free_moment": free_moment})


def rotate_plate(plate: ForcePlate, R: np.ndarray) -> ForcePlate:
    """The plate with corners and (type 0) lab forces rotated by ``x' = R @ x``; corners rebuilt around the COP."""
    if plate.type != 0 or plate.lab_forces is None:
        return ForcePlate(type=plate.type, corners=rotate(R, plate.corners), origin=plate.origin,
                          channels=plate.channels, analog_rate=plate.analog_rate, cal_matrix=plate.cal_matrix,
                          zero=plate.zero, units=plate.units, name=plate.name)
    lf = plate.lab_forces
    return lab_force_plate(rotate(R, lf["force"]), rotate(R, lf["cop"]), rotate(R, lf["free_moment"]),
                           analog_rate=plate.analog_rate, name=plate.name, up_axis=2)


_ROWS = re.compile(r"^\s*(?:datarows|nrows)\s*[=\s]\s*(\d+)\s*$", re.IGNORECASE)


def _declared_rows(header: list[str]) -> int | None:
    """The row count an OpenSim header declares (``nRows=N`` or ``datarows N``), or None."""
    for line in header:
        if (m := _ROWS.match(line)):
            return int(m.group(1))
    return None


def _read_table(path: Path) -> tuple[list[str], np.ndarray]:
    if not path.is_file():
        raise InputError(path, "does not exist", "check the file name and folder")
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None or end + 1 >= len(lines):
        raise InputError(path, "has no 'endheader' line followed by column names",
                         "export the ground reaction forces from OpenSim or write an OpenSim .mot header")
    names = lines[end + 1].split()
    rows = [ln.split() for ln in lines[end + 2:] if ln.strip()]
    if not rows:
        raise InputError(path, "has no data rows", "export the ground reaction forces again")
    declared = _declared_rows(lines[:end])
    if declared is not None and len(rows) < declared:
        raise InputError(path, f"has {len(rows)} data rows where its header says {declared}, so it looks truncated",
                         "copy the file again or export the ground reaction forces again")
    bad = next((i for i, r in enumerate(rows) if len(r) != len(names)), None)
    if bad is not None:
        raise InputError(path, f"has {len(rows[bad])} values on data row {bad + 1} but {len(names)} column names",
                         "repair or re-export the .mot file")
    try:
        data = np.array(rows, dtype=float)
    except ValueError:
        raise InputError(path, f"has {first_non_number(rows)}, which is not a number",
                         "repair or re-export the .mot file") from None
    return names, data


def read_storage(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of an OpenSim storage file (.mot / .sto: header, ``endheader``, names, rows): name -> (N,)."""
    names, data = _read_table(Path(path))
    return {name: data[:, k] for k, name in enumerate(names)}


def read_grf_mot(path: str | Path) -> tuple[ForcePlate, ...]:
    """Read an OpenSim GRF .mot into type-0 ForcePlates in the file's frame (OpenSim: Y up); see :func:`read_grf_mot_timed`."""
    return read_grf_mot_timed(path)[0]


def read_grf_mot_timed(path: str | Path) -> tuple[tuple[ForcePlate, ...], float]:
    """Read an OpenSim GRF .mot into type-0 ForcePlates in the file's frame, with the time of its first row.

    Returns
    -------
    plates : tuple of ForcePlate
        One per prefix (in column order), named by the prefix (``"ground"``,
        ``"1_ground"``, ``"right_foot"``); ``analog_rate`` from the time column;
        ``lab_forces`` force N, cop m, free_moment N·m, (Ta, 3) each, in the file frame.
    t0 : float, s
        Time of the first row. The rate is (rows − 1) / (last − first time), snapped to whole Hz
        within 0.5 % (OpenSim writes the time with 4 decimals).

    Raises
    ------
    InputError
        Missing file, no header, ragged rows, no force columns, or a family missing a component.
    """
    path = Path(path)
    names, data = _read_table(path)
    if "time" not in names:
        raise InputError(path, "has no 'time' column", "export the ground reaction forces from OpenSim")
    t = data[:, names.index("time")]
    dt = np.diff(t)
    if len(dt) == 0 or not np.all(dt > 0):
        raise InputError(path, "has a time column that does not increase", "repair or re-export the .mot file")
    rate = float((len(t) - 1) / (t[-1] - t[0]))
    if abs(rate - round(rate)) < 0.005 * rate:  # rounded time column: snap to the whole-Hz rate
        rate = float(round(rate))
    groups: dict[str, dict[str, int]] = {}
    for j, n in enumerate(names):
        m = _COL.match(n)
        if m:
            groups.setdefault(m.group("pre"), {})[m.group("kind") + m.group("ax")] = j
    if not groups:
        raise InputError(path, "has no <prefix>force_vx/force_px/torque_x columns",
                         "export the ground reaction forces in OpenSim's ExternalLoads format")
    plates = []
    for pre, cols in groups.items():
        need = [f"{k}{a}" for k in ("force_v", "force_p", "torque_") for a in "xyz"]
        missing = [pre + k for k in need if k not in cols]
        if missing:
            raise InputError(path, f"lacks the column {missing[0]}", "export all force, point and torque columns")
        f = data[:, [cols[f"force_v{a}"] for a in "xyz"]]
        p = data[:, [cols[f"force_p{a}"] for a in "xyz"]]
        tq = data[:, [cols[f"torque_{a}"] for a in "xyz"]]
        if np.nanmedian(np.abs(p)) > 20.0:  # points written in mm
            p = p / 1000.0
        name = pre.rstrip("_") or f"plate{len(plates) + 1}"
        check_vertical_force(f[:, 1], path, plate_names=[name])  # OpenSim: Y up
        plates.append(lab_force_plate(f, p, tq, analog_rate=rate, name=name, up_axis=1))
    return tuple(plates), float(t[0])
