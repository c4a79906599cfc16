"""Measurement effects applied to the true marker and plate signals, each switchable.

* placement offsets: every marker displaced once in its segment frame (N(0, 3 mm) per axis);
* marker noise: white N(0, 0.5 mm) per coordinate and frame (typical optical systems);
* soft-tissue artefact: markers move in their segment frame with the adjacent joint angles,
  d_m = sum_j a_mj (q_j - q_j,static), a few millimetres per 10 deg (Leardini et al. 2005,
  Gait Posture 21:212-225 report 10-30 mm on the thigh in large motions; we use less);
* dropouts and gaps: a few single-frame dropouts and 1-3 gaps of 5-40 frames per trial (NaN);
* medial knee and ankle markers removed after the static trial (manual §2);
* force-plate noise N(0, 0.5 N / 0.05 N·m) and a constant channel offset N(0, 3 N / 0.5 N·m),
  with the zero window (FORCE_PLATFORM:ZERO) over the first 10 unloaded frames.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from gaittool.dofs import DOF

MEDIAL = ("LMEK", "RMEK", "LMM", "RMM")

#: DOFs whose angle moves each segment's skin markers (soft-tissue artefact)
STA_DRIVERS = {
    "Pelvis": ("RHipFlex", "LHipFlex"),
    "RFemur": ("RHipFlex", "RKneeFlex"), "LFemur": ("LHipFlex", "LKneeFlex"),
    "RShank": ("RKneeFlex", "RAnkleFlex"), "LShank": ("LKneeFlex", "LAnkleFlex"),
    "RFoot": ("RAnkleFlex",), "LFoot": ("LAnkleFlex",),
    "Thorax": ("TrunkTilt", "TrunkRot"),
}


@dataclass(frozen=True)
class Effects:
    """Which measurement effects to apply (all on by default; :meth:`none` for clean data)."""

    placement: bool = True
    """Marker placement offsets (constant per marker)."""
    noise: bool = True
    """White marker noise."""
    soft_tissue: bool = True
    """Soft-tissue artefact driven by the joint angles."""
    gaps: bool = True
    """Dropouts and gaps in the walking and functional trials."""
    remove_medial: bool = True
    """Medial knee and ankle markers only in the static trial."""
    plate_noise: bool = True
    """Force-plate channel noise."""
    plate_offset: bool = True
    """Force-plate channel offsets (removed by the zero window where the plate is unloaded)."""
    noise_sd: float = 0.0005
    """Marker noise, m (per coordinate)."""
    placement_sd: float = 0.003
    """Placement offset, m (per axis)."""
    sta_mm_per_rad: float = 8.0
    """Soft-tissue artefact gain, mm per rad of the driving joint angle."""

    @classmethod
    def none(cls) -> "Effects":
        """No effect at all: the written signals are the truth."""
        return cls(**{f.name: False for f in fields(cls) if f.type in ("bool", bool)})

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def soft_tissue_gains(marker_names, marker_segment_names, rng: np.random.Generator, *, mm_per_rad: float) -> dict:
    """Per marker, a (k, 3) gain (m/rad) in its segment frame for each driving DOF."""
    gains = {}
    for name, seg in zip(marker_names, marker_segment_names):
        drivers = STA_DRIVERS.get(seg, ())
        if not drivers:
            continue
        g = rng.normal(0.0, 1.0, (len(drivers), 3))
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        gains[name] = (tuple(DOF[d] for d in drivers), g * mm_per_rad / 1000.0)
    return gains


def apply_soft_tissue(markers: dict, q: np.ndarray, q_static: np.ndarray, R_seg: dict, gains: dict) -> dict:
    """Markers (T, 3) moved by the artefact: x += R_seg (sum_j g_j (q_j - q_j,static))."""
    out = dict(markers)
    for name, (dofs, g) in gains.items():
        if name not in out:
            continue
        dq = q[:, list(dofs)] - q_static[list(dofs)]
        local = dq @ g
        out[name] = out[name] + np.einsum("tij,tj->ti", R_seg[name], local)
    return out


def add_noise(markers: dict, rng: np.random.Generator, *, sd: float) -> dict:
    """White noise N(0, sd) on every coordinate (NaN stays NaN)."""
    return {k: v + rng.normal(0.0, sd, v.shape) for k, v in markers.items()}


def add_gaps(markers: dict, rng: np.random.Generator, *, n_gaps: int = 2, n_dropouts: int = 4) -> dict:
    """NaN gaps of 5-40 frames and single-frame dropouts on random markers (never the first/last 5 frames)."""
    out = {k: v.copy() for k, v in markers.items()}
    names = sorted(out)
    T = next(iter(out.values())).shape[0]
    if T < 60:
        return out
    for _ in range(n_gaps):
        name = names[rng.integers(len(names))]
        length = int(rng.integers(5, 41))
        start = int(rng.integers(5, T - length - 5))
        out[name][start:start + length] = np.nan
    for _ in range(n_dropouts):
        name = names[rng.integers(len(names))]
        out[name][int(rng.integers(5, T - 5))] = np.nan
    return out


def plate_noise(channels: np.ndarray, rng: np.random.Generator, *, noise: bool, offset: bool) -> np.ndarray:
    """Channels (Ta, 6) [N, N·m] with noise and/or a constant offset per channel."""
    out = channels.copy()
    scale = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    if offset:
        out += rng.normal(0.0, 3.0, 6) * scale
    if noise:
        out += rng.normal(0.0, 0.5, channels.shape) * scale
    return out
