"""The ``Trial``: one motion-capture recording in gaittool's canonical form.

Conventions (DESIGN.md §3): SI units; markers label -> (T, 3) float64 in metres
in the canonical lab frame (Z up, X the direction of progression, Y to the
left); missing samples are NaN, never 0. Axis 0 is always the frame.
Readers (``io/c3d.py``, ``io/trc.py``, ``io/dflow.py``) build a Trial; nothing
after them sees a vendor structure.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from gaittool.errors import InputError


@dataclass(frozen=True)
class ForcePlate:
    """One force plate: geometry, raw analog channels and their calibration.

    Attributes
    ----------
    type : int
        C3D FORCE_PLATFORM:TYPE (2: Fx Fy Fz Mx My Mz; 3: 8-channel Kistler;
        4: 6 channels through a 6x6 calibration matrix; 0: already in
        lab-frame force, COP and free moment, as D-Flow and OpenSim .mot give them).
    corners : (4, 3) float64, m
        Plate corners in the canonical lab frame, in the C3D order (+x+y, -x+y, -x-y, +x-y of the plate).
    origin : (3,) float64, m
        C3D FORCE_PLATFORM:ORIGIN in plate coordinates, with ezc3d's sign convention (z <= 0):
        the transducer origin seen from the top-surface centre is -origin, so the moment about
        the surface centre is M_c = M_o + F x origin (type 3: the Kistler sensor offsets a, b, az0).
    channels : (Ta, k) float64
        The plate's analog samples after ANALOG scale/offset (volts or N / N·m
        as the file states), at ``analog_rate``.
    cal_matrix : (k, k) float64 or None
        FORCE_PLATFORM:CAL_MATRIX (type 4); None where absent or all zeros.
    zero : (2,) int
        FORCE_PLATFORM:ZERO frame range for baseline removal (1-based, inclusive); (0, 0) if none.
    analog_rate : float, Hz
    units : tuple of str
        Units of each channel as stored (e.g. ``("N", "N", "N", "Nmm", "Nmm", "Nmm")``).
    cop_poly : (12,) float64 or None
        Type 3 (Kistler) FORCE_PLATFORM:FPCOPPOLY in metres: the COP in plate coordinates is
        corrected by Δx = (c0 y⁴ + c1 y² + c2) x³ + (c3 y⁴ + c4 y² + c5) x,
        Δy = (c6 x⁴ + c7 x² + c8) y³ + (c9 x⁴ + c10 x² + c11) y, COP <- COP - Δ (Kistler's
        COP correction, as ezc3d applies it); None where the file has none.
    lab_forces : dict or None
        For type 0 only: ``{"force": (Ta,3) N, "cop": (Ta,3) m, "free_moment": (Ta,3) N·m}``
        already in the canonical lab frame.
    """

    type: int
    corners: np.ndarray
    origin: np.ndarray
    channels: np.ndarray
    analog_rate: float
    cal_matrix: np.ndarray | None = None
    zero: tuple[int, int] = (0, 0)
    units: tuple[str, ...] = ()
    lab_forces: dict | None = None
    name: str = ""
    cop_poly: np.ndarray | None = None

    def __post_init__(self):
        if np.shape(self.corners) != (4, 3):
            raise InputError(None, f"force plate {self.name or '?'} has corners of shape {np.shape(self.corners)}, not (4, 3)",
                             "check the FORCE_PLATFORM:CORNERS parameter")


@dataclass(frozen=True)
class Event:
    """A gait event: ``label`` is ``"Foot Strike"`` or ``"Foot Off"`` (or another label
    found in the file), ``side`` is ``"L"``, ``"R"`` or ``""``, ``time`` in seconds
    from the trial's first frame, ``method`` says where it came from
    (``"file"``, ``"plate"``, ``"zeni"``, ``"velocity"``, ``"simulated"``)."""

    label: str
    side: str
    time: float
    method: str = "file"


@dataclass(frozen=True)
class Trial:
    """One recording in canonical form.

    Attributes
    ----------
    markers : dict[str, (T, 3) float64], m
        Canonical-frame marker trajectories keyed by HBM-Gait name where the label map
        knows the label, else by the file's label (prefix stripped). NaN where missing.
    rate : float, Hz
        Marker sampling rate.
    timestamps : (T,) float64 or None, s
        Per-frame times where the file has them (D-Flow); else frames are ``i / rate``.
    analogs : dict[str, (Ta,) float64]
        Analog channels not belonging to a force plate, at ``analog_rate``.
    analog_rate : float, Hz
    force_plates : tuple[ForcePlate, ...]
    events : tuple[Event, ...]
        Events stored in the file.
    belt_speeds : dict[str, (T,) float64], m/s
        ``{"left": ..., "right": ...}`` (or ``"belt"`` for a single belt), at the marker rate.
    subject : dict[str, float | str]
        Subject parameters found in the file: ``mass`` kg, ``height`` m, ``left_knee_width``,
        ``right_knee_width``, ``left_ankle_width``, ``right_ankle_width``, ``left_leg_length``,
        ``right_leg_length``, ``marker_diameter`` (m), ``name``, ``sex``.
    rotation : (3, 3) float64
        Rotation from the file's lab frame to the canonical frame: ``x_canon = rotation @ x_file``.
    source : str
        Path of the file read.
    source_hash : str
        SHA-256 of the file's bytes.
    original_labels : dict[str, str]
        Canonical name -> label in the file, for every marker that was renamed.
    """

    markers: dict[str, np.ndarray]
    rate: float
    timestamps: np.ndarray | None = None
    analogs: dict[str, np.ndarray] = field(default_factory=dict)
    analog_rate: float = 0.0
    force_plates: tuple[ForcePlate, ...] = ()
    events: tuple[Event, ...] = ()
    belt_speeds: dict[str, np.ndarray] = field(default_factory=dict)
    subject: dict = field(default_factory=dict)
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    source: str = ""
    source_hash: str = ""
    original_labels: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if not self.rate or self.rate <= 0:
            raise InputError(self.source or None, f"has a marker rate of {self.rate} Hz",
                             "check the file's POINT:RATE or header")
        n = None
        for label, xyz in self.markers.items():
            if xyz.ndim != 2 or xyz.shape[1] != 3:
                raise InputError(self.source or None, f"marker {label} has shape {xyz.shape}, not (T, 3)",
                                 "re-export the trial")
            if n is None:
                n = xyz.shape[0]
            elif xyz.shape[0] != n:
                raise InputError(self.source or None, f"marker {label} has {xyz.shape[0]} frames, others {n}",
                                 "re-export the trial")
        if self.timestamps is not None and n is not None and len(self.timestamps) != n:
            raise InputError(self.source or None, "has a timestamp count that differs from the frame count",
                             "re-export the trial")

    @property
    def n_frames(self) -> int:
        """Number of marker frames T."""
        if self.markers:
            return next(iter(self.markers.values())).shape[0]
        return 0

    @property
    def time(self) -> np.ndarray:
        """(T,) frame times in s from the first frame (frame-based; DESIGN §3)."""
        return np.arange(self.n_frames) / self.rate

    @property
    def name(self) -> str:
        """The trial's name: the source file's stem."""
        return Path(self.source).stem if self.source else "trial"

    def marker_array(self, labels: list[str]) -> np.ndarray:
        """Stack markers into (T, M, 3); an absent label gives a NaN column."""
        out = np.full((self.n_frames, len(labels), 3), np.nan)
        for i, lab in enumerate(labels):
            if lab in self.markers:
                out[:, i] = self.markers[lab]
        return out

    def with_markers(self, markers: dict[str, np.ndarray]) -> "Trial":
        """A copy with other marker trajectories."""
        return replace(self, markers=markers)


def file_hash(path: str | Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
