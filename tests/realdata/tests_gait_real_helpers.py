"""Test-only helper: Fukuchi treadmill plate loads as GroundReactions (until dynamics.forceplates provides them).

ezc3d computes the type-4 plates' lab-frame force (with the CAL_MATRIX); it is rotated into the
trial's canonical frame and brought to the marker times by a centred (1/4, 1/2, 1/4) average of the 300 Hz samples. On the
dual-belt treadmill each belt carries one foot: the belt whose centre is nearer the left heel
is the left one. The forces are not re-zeroed: the file's FORCE_PLATFORM:ZERO is [0, 0] and the
stored events were evidently found on these same un-zeroed forces (the right belt reads about
-33 N unloaded).
"""
from __future__ import annotations

import numpy as np

from gaittool.results.data import GroundReactions


def fukuchi_grf(trial, path) -> GroundReactions:
    import ezc3d

    c = ezc3d.c3d(str(path), extract_forceplat_data=True)
    T = trial.n_frames
    plates = c["data"]["platform"]
    force = np.zeros((T, len(plates), 3))
    centre_y = []
    for p, pl in enumerate(plates):
        f = (trial.rotation @ np.asarray(pl["force"])).T          # (Ta, 3) N, canonical frame
        k = f.shape[0] // T
        pad = np.concatenate([f[:1], f, f[-1:]])               # centred triangular average: no lag, less aliasing
        i = np.arange(T) * k + 1
        force[:, p] = 0.5 * pad[i] + 0.25 * (pad[i - 1] + pad[i + 1])
        centre_y.append((trial.rotation @ np.mean(pl["corners"], axis=1))[1] / 1000.0)
    left_y = np.nanmean(trial.markers["LHEE"][:, 1])
    left_plate = int(np.argmin(np.abs(np.array(centre_y) - left_y)))
    assign = np.full((T, len(plates)), -1, np.int8)
    for p in range(len(plates)):
        assign[force[:, p, 2] > 20.0, p] = 1 if p == left_plate else 0
    return GroundReactions(force=force, cop=np.full((T, len(plates), 3), np.nan),
                           free_moment=np.zeros((T, len(plates), 3)),
                           plate_names=tuple(f"FP{p + 1}" for p in range(len(plates))), foot_assignment=assign)
