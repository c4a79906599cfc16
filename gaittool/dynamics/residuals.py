"""Pelvis residuals: the force and moment inverse dynamics leaves at the free pelvis root.

With every external load measured, Newton-Euler on the whole body balances and the root's six
generalised forces (``tau[:, :6]``) are zero; what remains is marker, inertia and plate error
(Hicks et al. 2015, J Biomech Eng 137:020905, "Is my model good enough?": RMS residual force
under ~5 % of body weight). Overground, a foot beside the plates carries an unmeasured load that
appears as residual, so the headline figure is taken over :func:`measured_frames` only.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

G = 9.80665  # m/s², standard gravity for % body weight


def measured_frames(time: np.ndarray, cycles: Sequence) -> np.ndarray:
    """(T,) bool: frames whose every external load was measured, i.e. inside a gait cycle with valid
    kinetics on both sides (overground, a foot on the floor beside the plates is not measured)."""
    ok = {s: np.zeros(len(time), bool) for s in "RL"}
    for c in cycles:
        if c.valid_kinetics:
            ok[c.side] |= (time >= c.start) & (time <= c.end)
    return ok["R"] & ok["L"]


def pelvis_residuals(tau: np.ndarray, mass: float, frames: np.ndarray | None = None) -> dict:
    """RMS and peak of the pelvis residual force (N, % body weight) and moment (N·m).

    ``tau`` (T, 21) generalised forces, DESIGN DOF order (the first three the root force, the next
    three the root moment); ``mass`` kg; ``frames`` (T,) bool, the frames to summarise (all when
    None). NaN frames are left out; a figure with no finite frame is None. With ``frames`` the
    dict also holds their number, and a note instead of figures when there is none.
    """
    tau = np.asarray(tau, dtype=float)
    if frames is not None and not np.any(frames):
        return {"frames": 0, "note": "no frame has every external load measured (both feet on plates or in swing)"}
    rows = tau if frames is None else tau[np.asarray(frames, bool)]
    force = np.linalg.norm(rows[:, :3], axis=1)
    moment = np.linalg.norm(rows[:, 3:6], axis=1)
    force_rms = _rms(force)
    out = {} if frames is None else {"frames": int(np.sum(frames))}
    out.update({"force_rms_N": force_rms, "force_max_N": _max(force),
                "force_rms_percent_bw": None if force_rms is None else 100.0 * force_rms / (mass * G),
                "moment_rms_Nm": _rms(moment), "moment_max_Nm": _max(moment)})
    return out


def _rms(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if len(x) else None


def _max(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.max(x)) if len(x) else None
