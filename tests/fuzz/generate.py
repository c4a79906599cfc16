"""Well-formed input files to corrupt: C3D through gaittool's writer, TRC / .mot / D-Flow text
written from the same simulated walk (sample_data/overground/walk01.c3d, made by gaittool.simulate)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gaittool.io.c3d import read_c3d, write_c3d

REPO = Path(__file__).resolve().parents[2]
WALK = REPO / "sample_data" / "overground" / "walk01.c3d"
FRAMES = 60
"""Frames kept from the walk: small files keep the sweep fast."""


def _walk():
    from dataclasses import replace

    t = read_c3d(WALK)
    r = int(round(t.analog_rate / t.rate)) if t.force_plates else 1
    plates = tuple(replace(p, channels=p.channels[100 * r:(100 + FRAMES) * r]) for p in t.force_plates)
    return replace(t, markers={k: v[100:100 + FRAMES] for k, v in t.markers.items()}, force_plates=plates,
                   analogs={}, belt_speeds={}, events=())


def write_c3d_file(path: Path) -> Path:
    """A 60-frame C3D with markers and force plates (float data, gaittool's writer)."""
    write_c3d(path, _walk(), mark_canonical=False)
    return path


def _y_up_mm(xyz: np.ndarray) -> np.ndarray:
    """Canonical (Z up, Y left) metres to an OpenSim-style Y-up file frame in mm: (x, z, -y)."""
    return np.stack([xyz[:, 0], xyz[:, 2], -xyz[:, 1]], axis=1) * 1000.0


def write_trc_file(path: Path) -> Path:
    """A TRC (mm, Y up) of the walk's markers."""
    t = _walk()
    names = list(t.markers)
    lines = [f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"{t.rate:.2f}\t{t.rate:.2f}\t{FRAMES}\t{len(names)}\tmm\t{t.rate:.2f}\t1\t{FRAMES}",
             "Frame#\tTime\t" + "\t\t\t".join(names) + "\t\t\t",
             "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(names))), ""]
    cols = np.concatenate([_y_up_mm(t.markers[n]) for n in names], axis=1)
    for f in range(FRAMES):
        vals = ["" if not np.isfinite(v) else f"{v:.4f}" for v in cols[f]]
        lines.append(f"{f + 1}\t{f / t.rate:.6f}\t" + "\t".join(vals))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_mot_file(path: Path, *, rate: float = 1000.0) -> Path:
    """An OpenSim GRF .mot beside a TRC: one stance of 700 N peak on plate 'ground' (Y up, m, N)."""
    n = int(FRAMES / 100.0 * rate)
    t = np.arange(n) / rate
    s = np.clip((t - 0.1) / 0.4, 0, 1)
    fy = np.where((s > 0) & (s < 1), 700.0 * np.sin(np.pi * s), 0.0)
    cols = ["time"] + [f"ground_{k}{a}" for k in ("force_v", "force_p", "torque_") for a in "xyz"]
    rows = [f"{ti:.4f}\t{0.05 * f:.4f}\t{f:.4f}\t0.0000\t{0.3 + 0.2 * si:.4f}\t0.0000\t0.1000\t0.0000\t0.0000\t0.0000"
            for ti, f, si in zip(t, fy, s)]
    head = [path.name, "version=1", f"nRows={n}", f"nColumns={len(cols)}", "inDegrees=yes", "endheader"]
    path.write_text("\n".join(head + ["\t".join(cols)] + rows) + "\n")
    return path


def write_dflow_file(path: Path) -> Path:
    """A D-Flow mocap-module TSV (m, Y up) of the walk's markers with one force plate."""
    t = _walk()
    names = list(t.markers)
    head = ["TimeStamp", "FrameNumber"] + [f"{n}.Pos{a}" for n in names for a in "XYZ"] + \
        [f"FP1.{k}{a}" for k in ("For", "Mom") for a in "XYZ"]
    cols = np.concatenate([_y_up_mm(t.markers[n]) / 1000.0 for n in names], axis=1)
    cols = np.nan_to_num(cols)  # D-Flow writes a missing marker as zeros
    lines = ["\t".join(head)]
    for f in range(FRAMES):
        fy = 700.0 * np.sin(np.pi * f / FRAMES)
        plate = [0.0, fy, 0.0, -0.1 * fy, 0.0, 0.4 * fy]
        lines.append(f"{10.0 + f / t.rate:.6f}\t{1000 + f}\t" + "\t".join(f"{v:.6f}" for v in list(cols[f]) + plate))
    path.write_text("\n".join(lines) + "\n")
    return path
