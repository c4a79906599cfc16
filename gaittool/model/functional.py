"""Functional calibration: hip centres by sphere fit, knee axes by axis fit (manual §3.2, §3.3).

Hip: the thigh markers expressed in the pelvis frame move on spheres about the hip centre.
The centre comes from the bias-compensated least-squares estimate of Halvorsen (2003), built on
the linear sphere fit of Gamage & Lasenby (2002):
    c = 1/2 (sum_m (C_m - s2 I))^-1 sum_m (v_m - 2 s2 xbar_m),
with, per marker m, C_m = cov(x), v_m = cov(x, x^T x), xbar_m = mean(x), and the noise variance
s2 re-estimated from the radial residuals until c converges (s2 = 0 gives the plain fit).
Knee: the shank markers expressed in a thigh technical frame move on circles about the knee
axis; the axis direction is the eigenvector of the smallest eigenvalue of sum_m C_m (no motion
along the axis) and a point on it the minimum-norm solution of the same linear system
(Gamage & Lasenby 2002, §3).
Points are (N, K, 3): N frames, K markers, metres; NaN frames of a marker are ignored.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from gaittool.errors import GaitWarning, InputError
from gaittool.io.trial import Trial
from gaittool.model.calibrate import FunctionalCentres, harrington_hip, pelvis_frame
from gaittool.model.markerset import PELVIS_MARKERS
from gaittool.model.rotations import frame_from_axes

#: Minimum hip range of motion for a functional hip centre (manual §3.2; Kainz et al. 2015), deg.
MIN_HIP_FLEXION_RANGE = 60.0
MIN_HIP_ABDUCTION_RANGE = 30.0
#: Minimum knee flexion range for a functional knee axis, deg (manual §3.3 asks for ~0-90).
MIN_KNEE_RANGE = 60.0


@dataclass(frozen=True)
class SphereFit:
    """centre (3,) m; radii (K,) m; sigma: noise SD estimate (m); iterations."""

    centre: np.ndarray
    radii: np.ndarray
    sigma: float
    iterations: int


def _moments(points: np.ndarray):
    Cs, vs, means, ns = [], [], [], []
    for k in range(points.shape[1]):
        x = points[:, k]
        x = x[np.all(np.isfinite(x), axis=1)]
        if len(x) < 4:
            continue
        xbar = x.mean(axis=0)
        u = np.einsum("ni,ni->n", x, x)
        dx = x - xbar
        Cs.append(dx.T @ dx / len(x))
        vs.append(dx.T @ (u - u.mean()) / len(x))
        means.append(xbar)
        ns.append(len(x))
    if not Cs:
        raise InputError(None, "no marker has four or more valid frames for the sphere fit",
                         "check that the functional trial's markers are labelled")
    return np.array(Cs), np.array(vs), np.array(means)


def sphere_fit(points: np.ndarray, *, bias_compensated: bool = True, max_iter: int = 50,
               tol: float = 1e-9) -> SphereFit:
    """Centre of rotation of markers moving on concentric spheres (manual §3.2).

    Halvorsen's (2003) bias-compensated least-squares centre, built on the linear fit of Gamage &
    Lasenby (2002)::

        c = 1/2 (sum_m (C_m - s2 I))^-1 sum_m (v_m - 2 s2 xbar_m)

    with, per marker m, C_m = cov(x) (3, 3) m², v_m = cov(x, x^T x) (3,) m³, xbar_m = mean(x) (3,) m;
    the noise variance s2 (m²) is the mean over markers of the variance of their distances to c,
    re-estimated until c moves less than ``tol``. ``bias_compensated=False`` gives the plain linear
    fit (s2 = 0), biased inward by the noise.

    Parameters
    ----------
    points : (N, K, 3) float, m
        N frames of K markers in the frame that holds the centre fixed (e.g. the pelvis frame);
        a marker's NaN frames are ignored, a marker with fewer than 4 valid frames is left out.
    bias_compensated : bool
    max_iter : int;  tol : float, m
        Iterations of the s2 estimate, and the step of c below which it stops.

    Returns
    -------
    SphereFit
        ``centre`` (3,) m; ``radii`` (K,) m, each marker's mean distance to it; ``sigma`` m, the
        noise SD sqrt(s2); ``iterations``.

    Raises
    ------
    InputError
        When no marker has four valid frames.

    Source: Halvorsen K. (2003) Bias compensated least squares estimate of the center of rotation.
    J Biomech 36:999-1008; Gamage S.S.H.U., Lasenby J. (2002) New least squares solutions for
    estimating the average centre of rotation and the axis of rotation. J Biomech 35:87-93.
    """
    points = np.asarray(points, float)
    C, v, xbar = _moments(points)
    K = len(C)
    c = 0.5 * np.linalg.solve(C.sum(0), v.sum(0))
    s2, it = 0.0, 0
    if bias_compensated:
        for it in range(1, max_iter + 1):
            d = np.linalg.norm(points - c, axis=2)
            s2 = float(np.nanmean(np.nanvar(d, axis=0)))
            c_new = 0.5 * np.linalg.solve(C.sum(0) - K * s2 * np.eye(3), (v - 2 * s2 * xbar).sum(0))
            if np.linalg.norm(c_new - c) < tol:
                c = c_new
                break
            c = c_new
    radii = np.nanmean(np.linalg.norm(points - c, axis=2), axis=0)
    return SphereFit(c, radii, float(np.sqrt(s2)), it)


def axis_fit(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A point on (3,) and the unit direction (3,) of a fixed rotation axis (module docstring)."""
    C, v, _ = _moments(np.asarray(points, float))
    A = C.sum(0)
    evals, evecs = np.linalg.eigh(A)
    direction = evecs[:, 0]
    # minimum-norm solution in the plane perpendicular to the axis
    inv = sum(np.outer(evecs[:, i], evecs[:, i]) / evals[i] for i in (1, 2))
    point = 0.5 * inv @ v.sum(0)
    return point, direction


def thigh_technical_frame(markers: dict[str, np.ndarray], side: str, hjc: np.ndarray):
    """Thigh technical frame (T, 3, 3), origin (T, 3): origin at the lateral epicondyle marker,
    Z towards the hip centre, Y normal to the plane (hip centre, thigh marker, epicondyle marker)."""
    lek, lthi = markers[f"{side}LEK"], markers[f"{side}LTHI"]
    z = hjc - lek
    n = np.cross(lthi - lek, z)
    if side == "L":
        n = -n
    return frame_from_axes(z=z, y=n, primary="z", secondary="y"), lek


def _pelvis_frames(trial: Trial):
    m = {k: trial.markers[k] for k in PELVIS_MARKERS if k in trial.markers}
    if len(m) < 4:
        raise InputError(trial.source, "lacks pelvis markers for functional calibration",
                         "label LASIS, RASIS, LPSIS and RPSIS in the functional trial")
    return pelvis_frame(m)


def functional_hip(trial: Trial, side: str) -> tuple[np.ndarray | None, dict]:
    """Hip centre (3,) in the pelvis frame from a star-arc trial of one leg, or None with the reason.

    The thigh markers (LTHI, LEK, MEK and any other femur marker named in the trial) are
    expressed in the pelvis frame of each frame and sphere-fitted. The manual's minimum range
    (60 deg flexion/extension, 30 deg abduction) is enforced: below it the function returns
    None and the measured range, and the static calibration keeps Harrington's centre.
    """
    R, o = _pelvis_frames(trial)
    names = [n for n in (f"{side}LTHI", f"{side}LEK", f"{side}MEK") if n in trial.markers]
    if len(names) < 2:
        raise InputError(trial.source, f"has fewer than two {side} thigh markers for the hip sphere fit",
                         f"label {side}LTHI and {side}LEK in the functional hip trial")
    local = np.stack([np.einsum("tji,tj->ti", R, trial.markers[n] - o) for n in names], axis=1)
    fit = sphere_fit(local)
    knee = np.nanmean(local[:, [names.index(n) for n in names if n.endswith("EK")]], axis=1)
    d = knee - fit.centre
    flex = np.degrees(np.arctan2(d[:, 0], -d[:, 2]))
    abd = np.degrees(np.arctan2(d[:, 1] * (1 if side == "L" else -1), -d[:, 2]))
    flex_range = float(np.nanpercentile(flex, 99) - np.nanpercentile(flex, 1))
    abd_range = float(np.nanpercentile(abd, 99) - np.nanpercentile(abd, 1))
    report = {"markers": names, "rms_mm": float(np.nanmean(np.abs(np.linalg.norm(local - fit.centre, axis=2)
                                                                  - fit.radii)) * 1000),
              "noise_sd_mm": fit.sigma * 1000, "flexion_range_deg": flex_range,
              "abduction_range_deg": abd_range, "source": trial.source}
    if flex_range < MIN_HIP_FLEXION_RANGE or abd_range < MIN_HIP_ABDUCTION_RANGE:
        report["rejected"] = (f"range {flex_range:.0f} deg flexion/extension and {abd_range:.0f} deg abduction is "
                              f"below the required {MIN_HIP_FLEXION_RANGE:.0f} and {MIN_HIP_ABDUCTION_RANGE:.0f} deg")
        warnings.warn(f"{trial.source}: functional {side} hip not used: {report['rejected']}", GaitWarning, stacklevel=2)
        return None, report
    return fit.centre, report


def functional_knee(trial: Trial, side: str, hip_in_pelvis: np.ndarray) -> tuple[tuple | None, dict]:
    """Knee axis (point, direction) in the thigh technical frame from a knee flexion trial.

    Shank markers (LSHA, LM, MM) are expressed in the thigh technical frame
    (:func:`thigh_technical_frame`, with the hip centre from the pelvis markers) and axis-fitted.
    """
    R, o = _pelvis_frames(trial)
    hjc = o + np.einsum("tij,j->ti", R, hip_in_pelvis)
    for n in (f"{side}LEK", f"{side}LTHI"):
        if n not in trial.markers:
            raise InputError(trial.source, f"lacks {n} for the knee axis fit", f"label {n} in the functional knee trial")
    Rt, ot = thigh_technical_frame(trial.markers, side, hjc)
    names = [n for n in (f"{side}LSHA", f"{side}LM", f"{side}MM") if n in trial.markers]
    if len(names) < 2:
        raise InputError(trial.source, f"has fewer than two {side} shank markers for the knee axis fit",
                         f"label {side}LSHA and {side}LM in the functional knee trial")
    local = np.stack([np.einsum("tji,tj->ti", Rt, trial.markers[n] - ot) for n in names], axis=1)
    point, direction = axis_fit(local)
    # flexion range: rotation of the ankle marker about the axis
    lm = local[:, names.index(f"{side}LM")] if f"{side}LM" in names else local[:, 0]
    r = lm - point
    r = r - (r @ direction)[:, None] * direction
    ref = r[np.flatnonzero(np.all(np.isfinite(r), axis=1))[0]]
    ang = np.degrees(np.arctan2(np.cross(ref, r) @ direction, r @ ref))
    rng = float(np.nanmax(ang) - np.nanmin(ang))
    report = {"markers": names, "flexion_range_deg": rng, "source": trial.source}
    if rng < MIN_KNEE_RANGE:
        report["rejected"] = f"knee flexion range {rng:.0f} deg is below the required {MIN_KNEE_RANGE:.0f} deg"
        warnings.warn(f"{trial.source}: functional {side} knee not used: {report['rejected']}", GaitWarning,
                      stacklevel=2)
        return None, report
    return (point, direction), report


def functional_centres(hip_trials: dict[str, Trial], knee_trials: dict[str, Trial],
                       static: Trial) -> FunctionalCentres:
    """Functional hip centres and knee axes (mapped into the static pose) for the static calibration.

    hip_trials / knee_trials map "R"/"L" to the trial of that leg (either may be empty).
    """
    from gaittool.model.calibrate import static_pose
    hip, knee, report = {}, {}, {}
    for side, trial in hip_trials.items():
        c, rep = functional_hip(trial, side)
        report[f"{side}hip"] = rep
        if c is not None:
            hip[side] = c
    if knee_trials:
        m, _ = static_pose(static)
        Rp, op = pelvis_frame(m)
        pw = float(np.linalg.norm(m["LASIS"] - m["RASIS"]))
        pd = float(np.linalg.norm(0.5 * (m["LASIS"] + m["RASIS"]) - 0.5 * (m["LPSIS"] + m["RPSIS"])))
        for side, trial in knee_trials.items():
            h = hip.get(side, harrington_hip(pw, pd)[side])
            axis, rep = functional_knee(trial, side, h)
            report[f"{side}knee"] = rep
            if axis is None:
                continue
            hjc_static = op + Rp @ h
            Rt, ot = thigh_technical_frame({k: v[None] for k, v in m.items()}, side, hjc_static[None])
            knee[side] = (ot[0] + Rt[0] @ axis[0], Rt[0] @ axis[1])
    return FunctionalCentres(hip=hip, knee_axis=knee, report=report)
