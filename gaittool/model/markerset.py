"""The HBM-Gait marker set (manual §2, Table 1): segment, role and IK weight of each marker.

Roles: ``anatomical`` markers define joint centres and frames at calibration (bold in
Table 1); ``technical`` markers add redundancy; ``medial`` markers (LMEK, RMEK, LMM, RMM)
are used at calibration only (IK weight 0, they may be removed after it); ``trunk``
markers are optional and needed only for trunk kinematics.
"""
from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class MarkerSpec:
    """One marker of the HBM-Gait set."""

    name: str
    segment: str
    role: str          # "anatomical", "technical", "medial" or "trunk"
    weight: float      # IK weight in equation 6 (0: calibration only)


def _leg(side: str) -> list[MarkerSpec]:
    s = side
    return [
        MarkerSpec(f"{s}LTHI", f"{s}Femur", "technical", 1.0),
        MarkerSpec(f"{s}LEK", f"{s}Femur", "anatomical", 1.0),
        MarkerSpec(f"{s}MEK", f"{s}Femur", "medial", 0.0),
        MarkerSpec(f"{s}LSHA", f"{s}Shank", "technical", 1.0),
        MarkerSpec(f"{s}LM", f"{s}Shank", "anatomical", 1.0),
        MarkerSpec(f"{s}MM", f"{s}Shank", "medial", 0.0),
        MarkerSpec(f"{s}HEE", f"{s}Foot", "anatomical", 1.0),
        MarkerSpec(f"{s}MT2", f"{s}Foot", "anatomical", 1.0),
        MarkerSpec(f"{s}MT5", f"{s}Foot", "anatomical", 1.0),
    ]


HBM_MARKERS: tuple[MarkerSpec, ...] = tuple(
    [
        MarkerSpec("C7", "Thorax", "trunk", 1.0),
        MarkerSpec("T10", "Thorax", "trunk", 1.0),
        MarkerSpec("XIPH", "Thorax", "trunk", 1.0),
        MarkerSpec("JN", "Thorax", "trunk", 1.0),
        MarkerSpec("LASIS", "Pelvis", "anatomical", 1.0),
        MarkerSpec("RASIS", "Pelvis", "anatomical", 1.0),
        MarkerSpec("LPSIS", "Pelvis", "anatomical", 1.0),
        MarkerSpec("RPSIS", "Pelvis", "anatomical", 1.0),
    ]
    + _leg("L")
    + _leg("R")
)
HBM = {m.name: m for m in HBM_MARKERS}
TRUNK_MARKERS = ("C7", "T10", "XIPH", "JN")
PELVIS_MARKERS = ("LASIS", "RASIS", "LPSIS", "RPSIS")
REQUIRED_STATIC = ("LASIS", "RASIS", "LPSIS", "RPSIS", "LLEK", "RLEK", "LLM", "RLM", "LHEE", "RHEE", "LMT2", "RMT2")

#: IK weight of an extra (non-HBM) tracking marker assigned to a segment at calibration.
EXTRA_MARKER_WEIGHT = 1.0

#: Labels of head and upper-limb markers (Plug-in Gait / CGM full body, OpenSim tutorial set):
#: never assigned automatically, since hanging wrists sit beside the thighs in a static pose and
#: the arms move on their own in walking. A session.toml [segments] entry still assigns them.
UPPER_BODY_LABEL = re.compile(
    r"(HD|HEAD|TEMPLE|SHO|ACROM|UPA|BICEP|ELB|ELBOW|FRA|FRM|WR[AB]|WRIST|FIN|FINGER|HAND|THUMB)",
    re.IGNORECASE)

#: Plug-in Gait's virtual bone points (segment origin O, anterior A, lateral L, proximal P, e.g.
#: PELO, LFEA, RTIL, TRXP) that Nexus stores beside the markers: model outputs, never tracked.
PIG_VIRTUAL_POINT = re.compile(r"^(PEL|HED|TRX|CSP|[LR](FE|TI|FO|TO|CL|HU|RA|HN))[OALP]$")
