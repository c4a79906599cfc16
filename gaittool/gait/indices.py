"""Gait indices against normative data: Gait Variable Scores and the Movement Analysis Profile, the
Gait Profile Score (Baker et al. 2009) and the Gait Deviation Index (Schwartz & Rozumalski 2008).

Both use the 9 kinematic variables of Baker 2009 / Schwartz 2008 (``GPS_VARIABLES``): pelvic tilt,
obliquity and rotation, hip flexion, ab/adduction and rotation, knee flexion, ankle dorsiflexion and
foot progression, each time-normalised and sampled every 2 % of the gait cycle (51 points; the
101-point cycles are decimated by 2). Angles in degrees, clinical conventions (docs/conventions.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gaittool.gait.normative import Normative

#: The 9 kinematic variables (base names, kind "angle") of the GPS/MAP and of the GDI.
GPS_VARIABLES: tuple[str, ...] = ("PelvicTilt", "PelvicObl", "PelvicRot", "HipFlex", "HipAbAd", "HipRot",
                                  "KneeFlex", "AnkleFlex", "FootProgress")
PELVIS_VARIABLES = GPS_VARIABLES[:3]
#: Number of GDI features (Schwartz & Rozumalski 2008 keep 15, reconstructing 98 % of the variance).
GDI_FEATURES = 15


def gait_variable_score(cycles: np.ndarray, ref_mean: np.ndarray) -> np.ndarray:
    """Gait Variable Score of each cycle: RMS difference from the reference mean over the cycle.

    GVS = sqrt( (1/T) sum_t (x_t - xref_t)^2 ), t = 0, 2, ..., 100 % (T = 51)   (Baker et al. 2009, eq. 1).

    Parameters
    ----------
    cycles : (n, 101) or (101,) float64, deg
    ref_mean : (101,) float64, deg

    Returns
    -------
    (n,) float64, deg (a scalar array for one cycle). NaN samples are left out of the mean;
    a cycle with no finite sample gives NaN.
    """
    x = np.atleast_2d(np.asarray(cycles, dtype=float))[:, ::2]
    r = np.asarray(ref_mean, dtype=float)[::2]
    with np.errstate(invalid="ignore"):
        sq = (x - r) ** 2
        n = np.isfinite(sq).sum(axis=1)
        gvs = np.sqrt(np.nansum(sq, axis=1) / np.where(n > 0, n, 1))
    gvs[n == 0] = np.nan
    return gvs if np.ndim(cycles) == 2 else gvs[0]


@dataclass(frozen=True)
class GaitProfile:
    """Movement Analysis Profile and Gait Profile Score of one trial or session.

    Attributes
    ----------
    gvs : dict[str, dict[str, float]]
        ``gvs[side][variable]``, deg: the GVS averaged over that side's cycles (the MAP bars).
    gps : dict[str, float]
        ``"L"``, ``"R"`` (RMS of the side's 9 GVS) and ``"overall"``, deg.
    n_cycles : dict[str, int]
    missing : tuple[str, ...]
        Variables that could not be scored (no data or no normative curve), as ``"L HipRot"``.
    """

    gvs: dict
    gps: dict
    n_cycles: dict
    missing: tuple = ()


def gait_profile(cycles: dict, normative: Normative) -> GaitProfile:
    """MAP and GPS from per-side cycles of the 9 variables.

    GPS_side = sqrt( (1/9) sum_i GVS_i^2 ) over the side's 9 variables; the overall GPS is the RMS
    of 15 GVS: the 6 hip/knee/ankle/foot GVS of both sides and the 3 pelvic GVS once, from the left
    side (Baker et al. 2009, Gait Posture 30:265; the pelvis is not side-specific). Each GVS is the
    mean over the side's cycles of the per-cycle GVS.

    Parameters
    ----------
    cycles : dict[str, dict[str, (n, 101) ndarray]]
        ``cycles[side][variable]`` in degrees, side ``"L"``/``"R"``, variables of ``GPS_VARIABLES``.
    normative : Normative
        Needs ``angle:<variable>`` curves.

    Notes
    -----
    A variable without data or reference is listed in ``missing`` and left out of the RMS (the
    GPS is then over fewer variables); a side with none gives NaN.
    """
    gvs: dict[str, dict[str, float]] = {}
    n_cycles: dict[str, int] = {}
    missing = []
    for side in ("L", "R"):
        gvs[side] = {}
        n_cycles[side] = 0
        for var in GPS_VARIABLES:
            c = cycles.get(side, {}).get(var)
            ref = normative.curve("angle", var)
            if c is None or ref is None or len(c) == 0:
                missing.append(f"{side} {var}")
                continue
            scores = gait_variable_score(np.asarray(c), ref.mean)
            if not np.isfinite(scores).any():
                missing.append(f"{side} {var}")
                continue
            gvs[side][var] = float(np.nanmean(scores))
            n_cycles[side] = max(n_cycles[side], int(np.isfinite(scores).sum()))

    def rms(values):
        v = np.asarray(list(values), dtype=float)
        return float(np.sqrt(np.mean(v ** 2))) if len(v) else float("nan")

    overall = [g for side in ("L", "R") for var, g in gvs[side].items()
               if var not in PELVIS_VARIABLES or side == "L"]
    if not any(v in gvs["L"] for v in PELVIS_VARIABLES):  # no left pelvis: use the right one
        overall += [gvs["R"][v] for v in PELVIS_VARIABLES if v in gvs["R"]]
    gps = {"L": rms(gvs["L"].values()), "R": rms(gvs["R"].values()), "overall": rms(overall)}
    return GaitProfile(gvs=gvs, gps=gps, n_cycles=n_cycles, missing=tuple(missing))


# --------------------------------------------------------------------------- Gait Deviation Index

@dataclass(frozen=True)
class GDIModel:
    """Feature basis and control statistics of the GDI (Schwartz & Rozumalski 2008).

    Attributes
    ----------
    basis : (459, m) float64
        First m left singular vectors of the (459, k) matrix of normal cycles (9 variables x 51 points).
    control_mean_features : (m,) float64
    ln_d_mean, ln_d_sd : float
        Mean and SD of ln(distance) of the control cycles to their mean, in feature space.
    n_controls : int
    """

    basis: np.ndarray
    control_mean_features: np.ndarray
    ln_d_mean: float
    ln_d_sd: float
    n_controls: int
    notes: tuple = field(default=())


def gdi_feature_vector(per_var: dict) -> np.ndarray:
    """(n, 459) feature vectors of n cycles: the 9 variables' 51-point cycles concatenated."""
    return np.hstack([np.atleast_2d(np.asarray(per_var[v], dtype=float))[:, ::2] for v in GPS_VARIABLES])


def gdi_model(normative: Normative, *, n_features: int = GDI_FEATURES) -> GDIModel | None:
    """Build the GDI feature basis from the normative set's individual cycles, or None if it can't.

    g = [x_1 .. x_k] (459 x k, the normal cycles); g = U S V^T; features of a cycle a = U_m^T x;
    d = ||a - mean(a_controls)||; GDI = 100 - 10 (ln d - mean ln d_c) / sd(ln d_c)
    (Schwartz & Rozumalski 2008, Gait Posture 28:351, eqs. 1-4).

    Notes
    -----
    Schwartz's basis came from 6702 strides of patients and controls; here only the normal cycles
    are available, so m = min(15, k - 1) features span the normal variability. It needs all 9
    angle curves with the same number (>= 3) of individual cycles (``build_normative`` keeps them,
    cycle i of every variable coming from the same stride); otherwise None is returned and the
    report says the GDI cannot be computed.
    """
    curves = [normative.curve("angle", v) for v in GPS_VARIABLES]
    if any(c is None or c.cycles is None for c in curves):
        return None
    counts = {len(c.cycles) for c in curves}
    if len(counts) != 1 or counts.pop() < 3:
        return None
    g = gdi_feature_vector({v: c.cycles for v, c in zip(GPS_VARIABLES, curves)})
    g = g[np.isfinite(g).all(axis=1)]
    k = len(g)
    if k < 3:
        return None
    m = min(n_features, k - 1)
    u, _, _ = np.linalg.svd(g.T, full_matrices=False)
    basis = u[:, :m]
    a = g @ basis
    a_mean = a.mean(axis=0)
    ln_d = np.log(np.linalg.norm(a - a_mean, axis=1))
    notes = () if m == n_features else (f"GDI uses {m} features (only {k} normal cycles)",)
    return GDIModel(basis=basis, control_mean_features=a_mean, ln_d_mean=float(ln_d.mean()),
                    ln_d_sd=float(ln_d.std(ddof=1)), n_controls=k,
                    notes=notes + ("GDI basis from the normal cycles only (Schwartz 2008 used patients and controls)",))


def gait_deviation_index(per_var: dict, model: GDIModel) -> np.ndarray:
    """GDI of each cycle (100 = control mean, 10 points = 1 control SD of ln distance).

    Parameters
    ----------
    per_var : dict[str, (n, 101) ndarray]
        The 9 variables' cycles of one side, deg (cycle i of each variable from the same stride).
    model : GDIModel

    Returns
    -------
    (n,) float64; NaN for a cycle with a missing sample.
    """
    x = gdi_feature_vector(per_var)
    a = x @ model.basis
    d = np.linalg.norm(a - model.control_mean_features, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        gdi = 100.0 - 10.0 * (np.log(d) - model.ln_d_mean) / model.ln_d_sd
    return gdi
