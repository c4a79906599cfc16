"""Clinical angles and moments from the model's q and tau: the one place for signs and offsets.

The table is ``docs/conventions.md``; the model convention is right-handed rotations about the
joint axes (left leg mirrored), the clinical one is that of the HBM-Gait manual §4 and §5.2.
q (T, 21) rad/m, tau (T, 21) N·m/N in DESIGN.md's DOF order.
"""
from __future__ import annotations

import numpy as np

from gaittool.dofs import DOF_NAMES

#: (sign, offset_deg) per rotational DOF: clinical_deg = sign * degrees(q) + offset_deg.
ANGLE_SIGNS: dict[str, tuple[float, float]] = {
    "PelvicTilt": (1.0, 0.0), "PelvicObl": (-1.0, 0.0), "PelvicRot": (1.0, 0.0),
    "TrunkTilt": (1.0, 0.0), "TrunkFlex": (1.0, 0.0), "TrunkRot": (1.0, 0.0),
    "HipFlex": (-1.0, 0.0), "HipAbAd": (1.0, 0.0), "HipRot": (1.0, 0.0),
    "KneeFlex": (1.0, 0.0), "AnkleFlex": (-1.0, 90.0), "AnklePron": (-1.0, 0.0),
}

#: sign per DOF: clinical internal moment = sign * tau (manual §5.2 list of moments).
MOMENT_SIGNS: dict[str, float] = {
    "TrunkTilt": 1.0, "TrunkFlex": 1.0, "TrunkRot": 1.0,
    "HipFlex": 1.0, "HipAbAd": -1.0, "HipRot": -1.0,
    "KneeFlex": -1.0, "AnkleFlex": 1.0, "AnklePron": -1.0,
}

def _key(dof: str) -> str:
    return dof[1:] if dof[0] in "LR" and dof[1:] in ANGLE_SIGNS else dof


def q_to_clinical(q: np.ndarray) -> dict[str, np.ndarray]:
    """Clinical joint angles in degrees, by DOF name, from q.

    Parameters
    ----------
    q : (T, 21) float64, rad (pelvis translations in m are ignored)

    Returns
    -------
    dict[str, (T,) float64], deg, for the 18 rotational DOFs (NaN propagates).
    """
    q = np.asarray(q, dtype=float)
    out = {}
    for i, name in enumerate(DOF_NAMES[3:], start=3):
        sign, offset = ANGLE_SIGNS[_key(name)]
        out[name] = sign * np.degrees(q[..., i]) + offset
    return out


def clinical_to_q(angles_deg: dict[str, np.ndarray], *, pelvis_xyz: np.ndarray | None = None) -> np.ndarray:
    """Inverse of :func:`q_to_clinical`: q (T, 21) from clinical degrees (missing DOFs are 0)."""
    n = len(next(iter(angles_deg.values())))
    q = np.zeros((n, len(DOF_NAMES)))
    if pelvis_xyz is not None:
        q[:, :3] = pelvis_xyz
    for i, name in enumerate(DOF_NAMES[3:], start=3):
        if name in angles_deg:
            sign, offset = ANGLE_SIGNS[_key(name)]
            q[:, i] = np.radians((np.asarray(angles_deg[name]) - offset) / sign)
    return q


def tau_to_clinical(tau: np.ndarray, *, mass: float) -> dict[str, np.ndarray]:
    """Clinical internal joint moments in N·m/kg, by DOF name, from tau.

    Parameters
    ----------
    tau : (T, 21) float64, N·m
    mass : float, kg (body mass)

    Returns
    -------
    dict[str, (T,) float64], N·m/kg, for the 15 joint DOFs (trunk and legs).
    """
    tau = np.asarray(tau, dtype=float)
    return {name: MOMENT_SIGNS[_key(name)] * tau[..., i] / mass
            for i, name in enumerate(DOF_NAMES) if i >= 6}


def power_per_kg(tau: np.ndarray, qd: np.ndarray, *, mass: float) -> dict[str, np.ndarray]:
    """Joint power per axis, W/kg: tau_i * qd_i / mass (sign-convention independent)."""
    p = np.asarray(tau) * np.asarray(qd) / mass
    return {name: p[..., i] for i, name in enumerate(DOF_NAMES) if i >= 6}
