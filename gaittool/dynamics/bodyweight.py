"""Body mass from a static trial recorded standing on force plates.

Standing still, the vertical ground reaction balances body weight: m = mean(sum_plates F_z) / g over
the still frames. It is used only when every foot marker of both feet (HEE, MT2, MT5 where present)
lies over a plate outline in the static pose, so that no foot stands beside the plates, and only
over the frames where the total vertical force stays within 5 % of its median (shifting weight or
stepping off leaves them out). At least half of the trial must be still.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaittool.io.plates import has_outline, plate_loads
from gaittool.io.trial import Trial

G = 9.80665
"""Standard gravity, m/s² (ISO 80000-3)."""

STILL_BAND = 0.05
MIN_STILL_FRACTION = 0.5
PLAUSIBLE_KG = (10.0, 300.0)


@dataclass(frozen=True)
class MassEstimate:
    """Body mass (kg) from the plates, the number of still frames used, and how (a clause)."""

    mass: float
    frames: int
    method: str


def _inside(point: np.ndarray, corners: np.ndarray) -> bool:
    """Whether a point's horizontal projection lies inside a convex plate outline."""
    c = corners[:, :2]
    p = point[:2]
    signs = []
    for i in range(len(c)):
        a, b = c[i], c[(i + 1) % len(c)]
        signs.append((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]))
    signs = np.array(signs)
    return bool(np.all(signs >= 0) or np.all(signs <= 0))


def mass_from_plates(trial: Trial) -> MassEstimate | None:
    """Body mass from a static trial's plates (module docstring); None when the subject is not all on plates."""
    plates = [p for p in trial.force_plates if has_outline(p)]
    if not plates or trial.n_frames == 0:
        return None
    feet = {}
    for name in ("LHEE", "RHEE", "LMT2", "RMT2", "LMT5", "RMT5"):
        xyz = trial.markers.get(name)
        if xyz is not None and np.isfinite(xyz).all(axis=1).any():
            feet[name] = np.nanmedian(xyz, axis=0)
    if not all(any(f"{s}{n}" in feet for n in ("HEE", "MT2")) for s in "LR"):
        return None
    if not all(any(_inside(p, plate.corners) for plate in plates) for p in feet.values()):
        return None
    fz = None
    for plate in plates:
        f = plate_loads(plate, point_rate=trial.rate)["force"][:, 2]
        fz = f if fz is None else fz[: len(f)] + f[: len(fz)]
    fz = fz[np.isfinite(fz)]
    if fz.size == 0:
        return None
    med = float(np.median(fz))
    if med <= 0:
        return None
    still = np.abs(fz - med) <= STILL_BAND * med
    if still.mean() < MIN_STILL_FRACTION:
        return None
    mass = float(fz[still].mean() / G)
    if not PLAUSIBLE_KG[0] < mass < PLAUSIBLE_KG[1]:
        return None
    n_frames = int(round(still.sum() * trial.rate / trial.analog_rate)) if trial.analog_rate else int(still.sum())
    return MassEstimate(mass, n_frames, f"from the mean vertical force {fz[still].mean():.0f} N of the static trial's "
                                        f"plates over {n_frames} still frames (/ g)")
