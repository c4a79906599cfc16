"""Standing height from a static trial, for sessions that do not give it.

Two estimates, the first that the markers allow:

1. **Vertex marker** (``Top.Head`` in the OpenSim tutorial set; ``VERTEX``, ``HEAD_TOP``): stature is
   the marker's height above the floor plus the marker radius, the floor being the lowest foot
   marker (HEE, MT2, MT5, toe) less its radius. A direct measurement.
2. **Lower-limb length**: in Drillis & Contini's (1966) body-segment proportions, as Winter (2009,
   *Biomechanics and Motor Control of Human Movement*, 4th ed., Fig. 4.1) gives them, the hip
   (greater trochanter) stands at 0.530 H, the knee at 0.285 H and the ankle at 0.039 H, so thigh +
   shank = (0.530 - 0.039) H = 0.491 H. H = (thigh + shank) / 0.491, with the thigh and shank
   lengths of the static calibration (hip centre to knee centre, knee centre to ankle centre),
   averaged over both legs.

On the real recordings in ``../shared/data`` the lower-limb estimate is 1.4 % (Vicon, Qualisys)
to 5.9 % (Fukuchi WBDS01) below the stated height; the vertex marker of the OpenSim tutorial gives
its 1.803 m to within 2 % (``docs/decisions.md``). Either way the result is an estimate, and the
session says so in its warnings.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from gaittool.errors import GaitWarning, InputError
from gaittool.io.labels import strip_prefix
from gaittool.io.trial import Trial
from gaittool.model.calibrate import calibrate_static, static_pose

#: Drillis & Contini (1966) via Winter (2009) Fig. 4.1: hip height 0.530 H less ankle height 0.039 H.
LOWER_LIMB_FRACTION = 0.530 - 0.039

VERTEX_LABELS = ("TOP.HEAD", "TOPHEAD", "TOP_HEAD", "HEAD_TOP", "HEADTOP", "VERTEX")
"""Labels of a marker on the top of the head (case-insensitive)."""

FOOT_MARKERS = ("LHEE", "RHEE", "LMT2", "RMT2", "LMT5", "RMT5")

#: Plausible adult and child stature, m; an estimate outside it is not used.
PLAUSIBLE = (0.8, 2.3)


@dataclass(frozen=True)
class StatureEstimate:
    """An estimated standing height (m) and how it was found (a clause for the warning)."""

    height: float
    method: str


def estimate_stature(trial: Trial, subject: dict) -> StatureEstimate | None:
    """Estimate the standing height from a static trial (module docstring); None when the markers do not allow it.

    ``subject`` supplies what static calibration needs besides the height (knee/ankle widths where the
    medial markers are absent, marker diameter); its mass and height are not used.
    """
    pos, _ = static_pose(trial)
    radius = 0.5 * float(subject.get("marker_diameter") or 0.014)
    vertex = next((n for n in pos if strip_prefix(n).upper() in VERTEX_LABELS), None)
    feet = [pos[n][2] for n in pos if n in FOOT_MARKERS or "TOE" in n.upper()]
    if vertex is not None and feet:
        floor = min(feet) - radius
        h = float(pos[vertex][2] + radius - floor)
        if PLAUSIBLE[0] < h < PLAUSIBLE[1]:
            return StatureEstimate(h, f"from the height of the head-top marker {vertex} above the lowest foot marker")
    provisional = dict(subject, height=1.7, mass=float(subject.get("mass") or 70.0))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GaitWarning)
            model = calibrate_static(trial, provisional)
    except InputError:
        return None
    g = model.geometry
    legs = np.mean([g.thigh_length[s] + g.shank_length[s] for s in "RL"])
    h = float(legs / LOWER_LIMB_FRACTION)
    if not PLAUSIBLE[0] < h < PLAUSIBLE[1]:
        return None
    return StatureEstimate(h, f"from the thigh + shank length {legs * 1000:.0f} mm of the static trial "
                              f"(= {LOWER_LIMB_FRACTION:.3f} x height, Drillis & Contini 1966)")
