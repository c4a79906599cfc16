"""Names and order of the HBM-Gait segments and degrees of freedom (DESIGN.md §3).

q (T, 21) follows ``DOF_NAMES``: pelvis translations in m, every other DOF in rad.
"""
from __future__ import annotations

DOF_NAMES: tuple[str, ...] = (
    "PelvisX", "PelvisY", "PelvisZ", "PelvicTilt", "PelvicObl", "PelvicRot",
    "TrunkTilt", "TrunkFlex", "TrunkRot",
    "RHipFlex", "LHipFlex", "RHipAbAd", "LHipAbAd", "RHipRot", "LHipRot",
    "RKneeFlex", "LKneeFlex", "RAnkleFlex", "LAnkleFlex", "RAnklePron", "LAnklePron",
)
DOF = {name: i for i, name in enumerate(DOF_NAMES)}
N_DOF = len(DOF_NAMES)

SEGMENT_NAMES: tuple[str, ...] = (
    "Pelvis", "Abdomen", "Thorax", "RFemur", "LFemur", "RShank", "LShank", "RFoot", "LFoot",
)
SEGMENT = {name: i for i, name in enumerate(SEGMENT_NAMES)}
SEGMENT_PARENT: tuple[int, ...] = (-1, 0, 1, 0, 0, 3, 4, 5, 6)

TRANSLATION_DOFS = (0, 1, 2)
PELVIS_DOFS = (0, 1, 2, 3, 4, 5)
TRUNK_DOFS = (6, 7, 8)


def side_dofs(side: str) -> dict[str, int]:
    """DOF indices of one leg: ``{"HipFlex": 9, ...}`` for side ``"R"`` or ``"L"``."""
    return {name[1:]: i for i, name in enumerate(DOF_NAMES) if name[0] == side and name[1:4] in ("Hip", "Kne", "Ank")}


# DOFs that the leg muscles act on (manual §5.3, muscles issue): hip (3), knee, ankle flexion, pronation.
MUSCLE_DOFS = {side: tuple(side_dofs(side).values()) for side in ("R", "L")}
