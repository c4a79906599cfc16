"""A hand-made standing static trial (HBM markers, canonical frame) for model tests."""
from __future__ import annotations

import numpy as np

from gaittool.io.trial import Trial

#: (x anterior, y left, z up) in metres of a 1.75 m, 75 kg adult standing; right side, y mirrored for left.
_RIGHT = {
    "RASIS": (0.12, -0.125, 0.98), "RPSIS": (-0.06, -0.045, 1.02),
    "RLTHI": (0.01, -0.14, 0.72), "RLEK": (0.0, -0.12, 0.50), "RMEK": (0.0, -0.02, 0.50),
    "RLSHA": (0.01, -0.11, 0.28), "RLM": (-0.01, -0.11, 0.075), "RMM": (0.0, -0.04, 0.08),
    "RHEE": (-0.07, -0.08, 0.035), "RMT2": (0.13, -0.09, 0.035), "RMT5": (0.10, -0.13, 0.03),
}
_TRUNK = {"C7": (-0.08, 0.0, 1.45), "T10": (-0.13, 0.0, 1.25), "XIPH": (0.09, 0.0, 1.22), "JN": (0.05, 0.0, 1.43)}


def standing_markers(*, trunk: bool = True, medial: bool = True) -> dict[str, np.ndarray]:
    """Static marker positions (3,) by HBM name."""
    out = {}
    for name, (x, y, z) in _RIGHT.items():
        if not medial and name[1:] in ("MEK", "MM"):
            continue
        out[name] = np.array([x, y, z])
        out["L" + name[1:]] = np.array([x, -y, z])
    if trunk:
        out.update({k: np.array(v, float) for k, v in _TRUNK.items()})
    return out


def standing_trial(n: int = 50, *, trunk: bool = True, medial: bool = True, noise: float = 0.0,
                   rotation: np.ndarray | None = None, seed: int = 0) -> Trial:
    """A static Trial of n frames, optionally rotated about the vertical and with noise (m)."""
    rng = np.random.default_rng(seed)
    R = np.eye(3) if rotation is None else rotation
    markers = {k: np.tile(R @ v, (n, 1)) + noise * rng.standard_normal((n, 3))
               for k, v in standing_markers(trunk=trunk, medial=medial).items()}
    return Trial(markers=markers, rate=100.0, source="standing.c3d")


SUBJECT = {"mass": 75.0, "height": 1.75, "sex": "male", "marker_diameter": 0.014,
           "left_knee_width": 0.10, "right_knee_width": 0.10, "left_ankle_width": 0.07, "right_ankle_width": 0.07}
