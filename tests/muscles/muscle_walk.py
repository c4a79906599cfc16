"""A simulated normal walk for the muscle tests: published-shape joint angles and internal moments.

Key points (percent of the gait cycle -> value) are read off the adult normal curves of Winter (2009,
Biomechanics and Motor Control of Human Movement, 4th ed., figures 4.23-4.26 and chapter 5 moment curves)
and Perry & Burnfield (2010) for the frontal/transverse planes, then joined by a periodic cubic spline.
Clinical signs (docs/conventions.md): flexion, adduction, internal rotation, knee flexion, dorsiflexion,
pronation positive; moments are internal, extension/abduction/external rotation/plantar flexion/pronation
positive, N·m/kg.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from gaittool.dofs import DOF, N_DOF

ANGLES_DEG = {
    "HipFlex": [(0, 30), (10, 28), (30, 10), (50, -10), (60, 0), (75, 25), (87, 33), (100, 30)],
    "HipAbAd": [(0, 0), (15, 7), (30, 4), (50, 2), (65, -6), (80, -3), (100, 0)],
    "HipRot": [(0, 2), (20, 5), (50, -2), (70, -5), (90, 0), (100, 2)],
    "KneeFlex": [(0, 5), (15, 18), (40, 5), (60, 40), (72, 62), (85, 30), (97, 3), (100, 5)],
    "AnkleFlex": [(0, 0), (7, -7), (15, 0), (45, 12), (62, -18), (75, -5), (90, 2), (100, 0)],
    "AnklePron": [(0, -3), (15, 5), (40, 3), (60, -5), (80, -2), (100, -3)],
}
MOMENTS_NM_PER_KG = {
    "HipFlex": [(0, 0.2), (5, 0.9), (15, 0.6), (30, 0.0), (50, -0.8), (60, -0.5), (70, -0.1), (85, 0.1),
                (95, 0.3), (100, 0.2)],
    "HipAbAd": [(0, 0.0), (10, 0.9), (25, 0.7), (45, 0.9), (58, 0.2), (65, 0.0), (80, 0.05), (100, 0.0)],
    "HipRot": [(0, 0.0), (10, 0.1), (30, 0.0), (50, -0.1), (60, 0.0), (100, 0.0)],
    "KneeFlex": [(0, -0.1), (5, -0.2), (12, 0.6), (25, 0.1), (40, -0.2), (50, 0.0), (55, 0.1), (62, 0.0),
                 (80, 0.0), (92, -0.25), (100, -0.1)],
    "AnkleFlex": [(0, -0.05), (5, -0.15), (15, 0.2), (30, 0.7), (48, 1.5), (55, 1.0), (62, 0.1), (65, 0.0),
                  (100, -0.05)],
    "AnklePron": [(0, 0.0), (10, -0.05), (40, -0.1), (55, -0.15), (62, 0.0), (100, 0.0)],
}
ANGLE_SIGN = {"HipFlex": -1, "HipAbAd": 1, "HipRot": 1, "KneeFlex": 1, "AnkleFlex": -1, "AnklePron": -1}
ANGLE_OFFSET = {"AnkleFlex": 90.0}
MOMENT_SIGN = {"HipFlex": 1, "HipAbAd": -1, "HipRot": -1, "KneeFlex": -1, "AnkleFlex": 1, "AnklePron": -1}


def _curve(points, phase):
    x, y = np.array(points, dtype=float).T
    return CubicSpline(x, y, bc_type="periodic")(phase % 100.0)


def simulated_walk(*, n_frames: int = 101, cycles: float = 1.0, mass: float = 75.0):
    """q and tau (T, 21), model convention, of a symmetric normal walk (left leg 50 % out of phase).

    Returns
    -------
    q : (T, 21) rad, tau : (T, 21) N·m, phase : (T,) percent of the right gait cycle (0 = right heel strike).
    """
    phase = np.linspace(0.0, 100.0 * cycles, n_frames, endpoint=False)
    q = np.zeros((n_frames, N_DOF))
    tau = np.zeros((n_frames, N_DOF))
    for side, shift in (("R", 0.0), ("L", 50.0)):
        for dof in ANGLES_DEG:
            clinical = _curve(ANGLES_DEG[dof], phase - shift)
            q[:, DOF[side + dof]] = np.radians((clinical - ANGLE_OFFSET.get(dof, 0.0)) / ANGLE_SIGN[dof])
            tau[:, DOF[side + dof]] = MOMENT_SIGN[dof] * _curve(MOMENTS_NM_PER_KG[dof], phase - shift) * mass
    return q, tau, phase
