"""Synthetic stage outputs with known values for the results tests (no pipeline needed).

q is a set of sinusoids with known amplitudes, tau a set of known linear ramps, the feet carry
exactly body weight in stance, and the cycles are fixed: right 0.10-1.10-2.10 s, left
0.60-1.60-2.60 s; the second right cycle has invalid kinetics.
"""
from __future__ import annotations

import numpy as np

from gaittool.io.trial import Event
from gaittool.dofs import DOF, DOF_NAMES
from gaittool.data import Cycle, Dynamics, GaitAnalysis, GroundReactions, Kinematics, MuscleResult

MASS = 70.0
RATE = 100.0
G = 9.80665
MUSCLES = ("glut_med1", "soleus", "med_gas", "tib_ant", "rect_fem")


def make_stages(n_frames: int = 300, *, seed: int = 0, n_muscles: int | None = None):
    """(kinematics, dynamics, muscles, grf, gait) for ``n_frames`` at 100 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / RATE
    w = 2 * np.pi * 1.0
    amp = np.linspace(0.05, 0.5, len(DOF_NAMES))
    phase = rng.uniform(0, 2 * np.pi, len(DOF_NAMES))
    q = amp * np.sin(w * t[:, None] + phase)
    qd = amp * w * np.cos(w * t[:, None] + phase)
    qdd = -amp * w * w * np.sin(w * t[:, None] + phase)
    q[:, DOF["PelvisX"]] = 1.2 * t
    markers = ("LASIS", "RASIS", "LHEE", "RHEE")
    res = np.abs(rng.normal(0.004, 0.001, (n_frames, len(markers))))
    res[10:14, 2] = np.nan
    status = np.zeros((n_frames, len(DOF_NAMES)), np.int8)
    status[40:45, DOF["RKneeFlex"]] = 1
    kin = Kinematics(q=q, qd=qd, qdd=qdd, rate=RATE, time=t, q_raw=q.copy(), marker_labels=markers,
                     marker_residuals=res, frame_rms=np.sqrt(np.nanmean(res ** 2, axis=1)), dof_status=status,
                     iterations=np.full(n_frames, 3))
    tau = (np.arange(len(DOF_NAMES)) + 1.0) * (0.5 + t[:, None])
    stance = {"R": ((t % 1.0) >= 0.1) & ((t % 1.0) < 0.7), "L": (((t + 0.5) % 1.0) >= 0.1) & (((t + 0.5) % 1.0) < 0.7)}
    loads = {s: np.zeros((n_frames, 6)) for s in ("R", "L")}
    for s in ("R", "L"):
        loads[s][stance[s], 2] = MASS * G
        loads[s][:, 0] = 0.1 * MASS * G * np.sin(w * t)
    valid = {"R": np.ones(n_frames, bool), "L": np.ones(n_frames, bool)}
    valid["R"][110:210] = False
    dyn = Dynamics(tau=tau, power=tau * qd, foot_loads=loads, kinetics_valid=valid, mass=MASS)
    names = MUSCLES if n_muscles is None else tuple(f"m{k}" for k in range(n_muscles))
    k = len(names)
    force = {s: np.outer(np.abs(np.sin(w * t)), np.arange(1, k + 1) * 10.0) + (0 if s == "R" else 1.0) for s in ("R", "L")}
    act = {s: force[s] / 1000.0 for s in ("R", "L")}
    dofs = {s: tuple(i for i, n in enumerate(DOF_NAMES) if n[0] == s and n[1:4] in ("Hip", "Kne", "Ank")) for s in ("R", "L")}
    reserve = {s: np.full((n_frames, 6), 0.25) for s in ("R", "L")}
    mus = MuscleResult(names=names, force=force, activation=act, reserve=reserve, muscle_dofs=dofs)
    plate_force = np.zeros((n_frames, 2, 3))
    plate_force[:, 0, 2] = np.where(stance["R"], MASS * G, 0.0)
    plate_force[:, 1, 2] = np.where(stance["L"], MASS * G, 0.0)
    cop = np.where(plate_force[..., 2:3] > 20, 0.3, np.nan) * np.ones(3)
    assign = np.where(plate_force[..., 2] > 20, np.array([0, 1]), -1).astype(np.int8)
    grf = GroundReactions(force=plate_force, cop=cop, free_moment=np.zeros((n_frames, 2, 3)),
                          plate_names=("FP1", "FP2"), foot_assignment=assign)
    cycles = (Cycle("R", 0.10, 1.10, 0.70, True, True), Cycle("R", 1.10, 2.10, 1.70, True, False, "no clean plate contact"),
              Cycle("L", 0.60, 1.60, 1.20, True, True), Cycle("L", 1.60, 2.60, 2.20, False, False, "gap in LHEE"))
    events = tuple(Event("Foot Strike", c.side, c.start, "plate") for c in cycles) + \
        (Event("Foot Off", "R", 0.70, "zeni"),)
    params = {"step_length": {"L": (0.61, 0.01, 2), "R": (0.63, 0.02, 2), "": (0.62, 0.015, 4)},
              "step_width": {"": (0.12, 0.01, 4)}, "walking_speed": {"": (1.2, 0.0, 1)},
              "cadence": {"": (110.0, 1.0, 4)}, "foot_progression": {"L": (0.1, 0.01, 2)}}
    gait = GaitAnalysis(events=events, cycles=cycles, parameters=params, notes=("left cycle 2 excluded",))
    return kin, dyn, mus, grf, gait
