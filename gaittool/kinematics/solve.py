"""The kinematics stage: markers -> IK -> gap bridging -> filter -> :class:`Kinematics`.

Manual §5.1: a global LM fit per frame (``ik.py``), then the 2nd-order state-variable
Butterworth low-pass (``signal/butterworth.py``) giving q, qd and qdd. DOFs that the markers
do not determine in a frame are bridged by the Kalman/RTS smoother across short gaps and left
NaN across long ones (``signal/gaps.py``).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from gaittool.errors import InputError, SolveError
from gaittool.io.trial import Trial
from gaittool.kinematics.ik import solve_ik
from gaittool.model.markerset import PELVIS_MARKERS
from gaittool.model.skeleton import Model
from gaittool.data import Kinematics
from gaittool.signal.butterworth import butter_lowpass
from gaittool.signal.gaps import bridge_gaps


def compute_kinematics(model: Model, trial: Trial, *, cutoff_hz: float = 6.0, filter_mode: str = "zero-lag",
                       max_gap_s: float = 0.5, progress: Callable[[float], None] | None = None) -> Kinematics:
    """Joint kinematics of one walking trial.

    Parameters
    ----------
    model : Model
        The calibrated subject.
    trial : Trial
        Walking trial in the canonical frame with HBM marker names.
    cutoff_hz : float, Hz
        Butterworth cut-off (manual default 6 Hz, at most 20 Hz).
    filter_mode : {"zero-lag", "causal"}
    max_gap_s : float, s
        Longest run of undetermined frames that the smoother bridges.

    Returns
    -------
    Kinematics
        NaN policy: DOFs undetermined over more than ``max_gap_s`` stay NaN (status 2).
    """
    present = [n for n in model.marker_names if n in trial.markers]
    if not any(n in trial.markers for n in PELVIS_MARKERS):
        raise InputError(trial.source, "has none of the pelvis markers LASIS, RASIS, LPSIS, RPSIS",
                         "check the label map in session.toml")
    if len(present) < 6:
        raise InputError(trial.source, f"has only {len(present)} of the model's markers",
                         "check the label map in session.toml or the trial's labels")
    x = trial.marker_array(list(model.marker_names))
    ik = solve_ik(model, x, progress=progress)
    q_raw = ik.q
    if not np.isfinite(q_raw[:, 0]).any():
        raise SolveError(trial.source, "has no frame with three or more pelvis markers",
                         "check the pelvis markers' labels and gaps")
    missing = ~np.isfinite(q_raw)
    q_filled, status = bridge_gaps(q_raw, missing, rate_hz=trial.rate, max_gap_s=max_gap_s)
    q, qd, qdd = butter_lowpass(q_filled, cutoff_hz=cutoff_hz, rate_hz=trial.rate, mode=filter_mode)
    w = ik.weights
    res = np.where(w > 0, ik.residuals, np.nan)
    n_fit = np.isfinite(res).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        frame_rms = np.sqrt(np.nansum(res**2, axis=1) / n_fit)
    return Kinematics(q=q, qd=qd, qdd=qdd, rate=trial.rate, time=trial.time, q_raw=q_raw,
                      marker_labels=tuple(model.marker_names), marker_residuals=ik.residuals, frame_rms=frame_rms,
                      dof_status=status.astype(np.int8), outliers=ik.outliers, iterations=ik.iterations,
                      cutoff_hz=cutoff_hz, filter_mode=filter_mode)
