"""Force-plate physics: analog channels (types 0, 2, 3, 4) -> wrench on the body, centre of pressure.

One plate at a time, at its analog rate. The whole trial's filtered loads at the marker rate are
:mod:`gaittool.dynamics.forceplates`; which foot stands on a plate is :mod:`gaittool.dynamics.assignment`.

Array convention: axis 0 is the frame (analog samples Ta, or marker frames T), then the
plate P, then the components; SI units (N, N·m, m); canonical lab frame (Z up, X forward,
Y left), in which the Trial already gives the plate corners.

Conventions (checked on the C3D files in ../shared/data, see docs/forceplates.md):

* Plate axes from the corners (C3D manual, FORCE_PLATFORM:CORNERS, corner 1 in the +x+y
  quadrant, 2 in -x+y, 3 in -x-y, 4 in +x-y): x = c1 - c2, y = c1 - c4, z = x × y (then y = z × x).
  With the corners in the C3D order the plate z axis points *down* into the plate.
* FORCE_PLATFORM:ORIGIN (types 2 and 4) is the vector from the transducer origin to the
  centre of the top surface in plate axes; the surface lies above the transducer, so z <= 0.
  Files that store z > 0 (Vicon: [0, 0, 41] mm) mean the same vector with the opposite sign
  and are negated, as ezc3d does. Verified: with this convention the COP of the Bertec
  treadmill (origin [-243, 900, -15] mm) lies under the stance foot's heel/MT markers.
* The analog channels, after ANALOG:SCALE, are the load the plate applies to the body:
  in plate axes (z down) the vertical channel is negative in stance in the Qualisys (AMTI),
  Cortex (Bertec) and Vicon files here, i.e. upward in the lab. So the force on the body
  is R @ F_channels (no sign change), and its vertical component is positive in stance.
"""
from __future__ import annotations

import warnings

import numpy as np

from gaittool.errors import GaitWarning, InputError
from gaittool.io.trial import ForcePlate


# ------------------------------------------------------------------------------ plate geometry
def plate_axes(corners: np.ndarray) -> np.ndarray:
    """(3, 3) plate x, y, z axes (columns) in the lab frame from the four corners (C3D order).

    x = c1 - c2, y = c1 - c4, z = x × y, y <- z × x, normalised (C3D manual,
    FORCE_PLATFORM:CORNERS). Degenerate corners (all equal, e.g. a .mot plate) give the identity
    with z down: x = X, y = -Y, z = -Z.
    """
    c = np.asarray(corners, dtype=float)
    x = c[0] - c[1]
    y = c[0] - c[3]
    z = np.cross(x, y)
    if np.linalg.norm(z) < 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    y = np.cross(z, x)
    axes = np.stack([x, y, z], axis=1)
    return axes / np.linalg.norm(axes, axis=0)


def has_outline(plate: ForcePlate) -> bool:
    """Whether the plate's corners span an area (False for all-zero or .mot plates)."""
    c = np.asarray(plate.corners, dtype=float)
    return bool(np.linalg.norm(np.cross(c[0] - c[1], c[0] - c[3])) > 1e-8)


def surface_offset(plate: ForcePlate) -> np.ndarray:
    """(3,) m: vector from the transducer origin to the top-surface centre, plate axes.

    Types 2 and 4: FORCE_PLATFORM:ORIGIN, negated when its z is positive (module docstring).
    Type 3 (Kistler): ORIGIN holds the sensor offsets (a, b, az0); the surface centre is at
    (0, 0, -|az0|) from the sensor-plane centre (Kistler force plate formulae).
    """
    o = np.asarray(plate.origin, dtype=float).ravel()[:3]
    if plate.type == 3:
        return np.array([0.0, 0.0, -abs(o[2])])
    return -o if o[2] > 0 else o.copy()


# ------------------------------------------------------------------------------ analog -> wrench
def plate_wrench(plate: ForcePlate, *, point_rate: float | None = None):
    """Force and moment of one plate on the body, in plate axes about the transducer origin.

    Type 2: [F; M] = channels (Fx Fy Fz Mx My Mz). Type 4: [F; M] = CAL_MATRIX @ channels.
    Type 3 (Kistler, 8 channels fx12 fx34 fy14 fy23 fz1 fz2 fz3 fz4, sensor offsets a, b from
    ORIGIN; Kistler "Force plate formulae", C3D manual FORCE_PLATFORM TYPE-3):
    F = (fx12 + fx34, fy14 + fy23, fz1 + fz2 + fz3 + fz4),
    M = (b (fz1 + fz2 - fz3 - fz4), a (-fz1 + fz2 + fz3 - fz4), b (fx34 - fx12) + a (fy14 - fy23))
    about the centre of the sensor plane.

    Parameters
    ----------
    plate : ForcePlate
        Channels after ANALOG scale and offset. Units: type 2 moment channels are scaled by
        ``plate.units[3:6]`` ("N.m"/"Nm" x1, "Nmm"/"N.mm" x0.001; the C3D reader already gives N.m);
        type 4 calibrated outputs are taken as N and N·m (the reader scales the matrix's moment rows);
        type 3 channels are N and the offsets m, so M is N·m.
    point_rate : float, Hz, optional
        Marker rate. FORCE_PLATFORM:ZERO = (first, last) is a 1-based inclusive range of marker
        frames (C3D manual) when given, of analog samples otherwise; the channel means over it are
        removed (baseline). (0, 0), first > last, or first < 1 mean no baseline removal. A range in
        which the plate is loaded is not used (GaitWarning): it is recognised because the rest of
        the record would then pull on the body (plate-axis Fz > +20 N in more than 5 % of samples).

    Returns
    -------
    force : (Ta, 3) float64, N
    moment : (Ta, 3) float64, N·m
        In plate axes, about the transducer origin (type 3: the sensor-plane centre). Type 0
        plates (``plate.lab_forces``) pass through: lab-frame force and the moment about the lab
        origin, cop × F + free moment.

    Raises
    ------
    InputError
        Unknown plate type, or channels of the wrong width.
    """
    if plate.type == 0:
        lf = plate.lab_forces or {}
        try:
            F = np.asarray(lf["force"], dtype=float)
            cop = np.asarray(lf["cop"], dtype=float)
            Tz = np.asarray(lf["free_moment"], dtype=float)
        except KeyError as exc:
            raise InputError(None, f"type-0 force plate {plate.name or '?'} has no {exc.args[0]!r} in lab_forces",
                             "give force, cop and free_moment") from None
        return F.copy(), np.cross(np.nan_to_num(cop), F) + np.nan_to_num(Tz)
    if plate.type not in (2, 3, 4):
        raise InputError(None, f"force plate {plate.name or '?'} is of type {plate.type}, which gaittool cannot "
                               "convert (types 0, 2, 3 and 4)",
                         "export the plate as type 2 (forces and moments) from the capture software")
    ch = np.asarray(plate.channels, dtype=float)
    k = 8 if plate.type == 3 else 6
    if ch.ndim != 2 or ch.shape[1] < k:
        raise InputError(None, f"type-{plate.type} force plate {plate.name or '?'} has channels of shape "
                               f"{ch.shape}, not (Ta, {k})", "check the FORCE_PLATFORM:CHANNEL parameter")
    ch = _remove_baseline(ch[:, :k], plate, point_rate)
    if plate.type == 3:
        a, b = np.asarray(plate.origin, dtype=float)[:2]
        fx12, fx34, fy14, fy23, fz1, fz2, fz3, fz4 = ch.T
        F = np.stack([fx12 + fx34, fy14 + fy23, fz1 + fz2 + fz3 + fz4], axis=1)
        M = np.stack([b * (fz1 + fz2 - fz3 - fz4), a * (-fz1 + fz2 + fz3 - fz4),
                      b * (fx34 - fx12) + a * (fy14 - fy23)], axis=1)
        return F, M
    w = ch
    if plate.type == 4:
        if plate.cal_matrix is None:
            raise InputError(None, f"type-4 force plate {plate.name or '?'} has no calibration matrix",
                             "check FORCE_PLATFORM:CAL_MATRIX or export the plate as type 2")
        w = ch @ np.asarray(plate.cal_matrix, dtype=float)[:6, :6].T
        return w[:, :3].copy(), w[:, 3:6].copy()
    scale = np.array([_moment_unit(u) for u in (tuple(plate.units) + ("N.m",) * 6)[3:6]])
    return w[:, :3].copy(), w[:, 3:6] * scale


def _moment_unit(unit: str) -> float:
    u = unit.strip().lower().replace(" ", "").replace("·", "").replace("*", "").replace(".", "")
    if u.endswith("mm"):
        return 1e-3
    return 1.0


def _vertical_channel(ch: np.ndarray, plate: ForcePlate) -> np.ndarray:
    """Plate-axis Fz (N) from the raw channels of a type-2, -3 or -4 plate."""
    if plate.type == 3:
        return ch[:, 4:8].sum(axis=1)
    if plate.type == 4 and plate.cal_matrix is not None:
        return ch @ np.asarray(plate.cal_matrix, dtype=float)[2, :6]
    return ch[:, 2]


#: An unloaded plate's offset is removed when it exceeds this (N) and stays below OFFSET_MAX_N, well
#: under any standing person's weight; QUIET_WINDOW_S is the length of the windows it is measured in.
OFFSET_MIN_N, OFFSET_MAX_N, QUIET_WINDOW_S, QUIET_TOTAL_S = 5.0, 100.0, 0.1, 0.2


def _quiet_baseline(ch: np.ndarray, plate: ForcePlate) -> np.ndarray | None:
    """Channel means over the record's unloaded stretches, for a plate without a ZERO range.

    The record is cut into 0.1 s windows; the window whose mean |Fz| is least is the unloaded
    level m0 (with standard deviation s0), and every window within 3 max(s0, 1 N) of it and no
    noisier than 2 s0 + 1 N is unloaded too. Their channel means are the baseline, as a capture
    program's "remove offset" takes it from an unloaded stretch (Qualisys Track Manager, force
    plate settings; Vicon Nexus "zero level"), here from wherever the plate is unloaded rather than
    only the first samples. None when the level is under 5 N (nothing worth removing), over 100 N
    (the plate is loaded throughout, e.g. a one-plate treadmill) or quiet for under 0.2 s.
    """
    n = max(int(round(QUIET_WINDOW_S * plate.analog_rate)), 2) if plate.analog_rate else 20
    W = len(ch) // n
    if W * QUIET_WINDOW_S < QUIET_TOTAL_S:
        return None
    fz = _vertical_channel(ch[:W * n], plate).reshape(W, n)
    mean, sd = fz.mean(axis=1), fz.std(axis=1)
    k = int(np.argmin(np.abs(mean)))
    if not OFFSET_MIN_N <= abs(mean[k]) <= OFFSET_MAX_N:
        return None
    quiet = (np.abs(mean - mean[k]) <= 3 * max(sd[k], 1.0)) & (sd <= 2 * sd[k] + 1.0)
    if quiet.sum() * QUIET_WINDOW_S < QUIET_TOTAL_S:
        return None
    base = ch[:W * n].reshape(W, n, -1)[quiet].mean(axis=(0, 1))
    warnings.warn(f"force plate {plate.name or '?'}: no FORCE_PLATFORM:ZERO range and an unloaded offset of "
                  f"{abs(mean[k]):.0f} N; removed the baseline measured over {quiet.sum() * QUIET_WINDOW_S:.1f} s "
                  "in which the plate is unloaded", GaitWarning, stacklevel=4)
    return base


def _remove_baseline(ch: np.ndarray, plate: ForcePlate, point_rate: float | None) -> np.ndarray:
    z0, z1 = (int(v) for v in plate.zero)
    if z0 < 1 or z1 < z0:
        base = _quiet_baseline(ch, plate)
        return ch if base is None else ch - base
    ratio = max(int(round(plate.analog_rate / point_rate)), 1) if point_rate else 1
    seg = ch[(z0 - 1) * ratio: z1 * ratio]
    if len(seg) == 0:
        return ch
    base = seg.mean(axis=0)
    # A baseline taken while the subject stands on the plate would remove the body weight: the
    # unloaded rest of the record would then pull (plate-axis Fz > 0, the body load being Fz < 0
    # in z-down plate axes). Refuse such a window.
    fz = _vertical_channel(ch - base, plate)
    if np.mean(fz > 20.0) > 0.05:
        warnings.warn(f"force plate {plate.name or '?'}: the FORCE_PLATFORM:ZERO range {plate.zero} is not "
                      "quiet (the plate is loaded there); no baseline removed", GaitWarning, stacklevel=3)
        return ch
    return ch - base


def lab_wrench(plate: ForcePlate, *, point_rate: float | None = None):
    """Force on the body and moment about the top-surface centre, canonical lab frame.

    F_lab = R F, M_c = R (M_o + F × s), R = :func:`plate_axes`, s = :func:`surface_offset`
    (moment transfer M_c = M_o + (o - c) × F with c - o = s).

    Returns
    -------
    force, moment : (Ta, 3) float64, N and N·m (about ``centre``)
    centre : (3,) m, the top-surface centre (mean of the corners; for a type-0 plate without
        corners, the median COP of the loaded samples)
    normal : (3,) unit vector, the surface's upward normal (-plate z)
    """
    if plate.type == 0:
        F, M0 = plate_wrench(plate)
        cop = np.asarray(plate.lab_forces["cop"], dtype=float)
        if has_outline(plate):
            centre = np.asarray(plate.corners, dtype=float).mean(axis=0)
            normal = -plate_axes(plate.corners)[:, 2]
        else:
            ok = np.isfinite(cop).all(axis=1) & (F[:, 2] > 20.0)
            centre = np.median(cop[ok], axis=0) if ok.any() else np.zeros(3)
            normal = np.array([0.0, 0.0, 1.0])
        return F, M0 - np.cross(centre, F), centre, normal
    F, M = plate_wrench(plate, point_rate=point_rate)
    R = plate_axes(plate.corners)
    Mc = M + np.cross(F, surface_offset(plate))
    return F @ R.T, Mc @ R.T, np.asarray(plate.corners, dtype=float).mean(axis=0), -R[:, 2]


def centre_of_pressure(force, moment, centre, normal, *, threshold_n: float = 20.0):
    """COP on the plate surface and the free moment, from the wrench about the surface centre.

    d = (n × M_c) / (n · F), COP = c + d (the point of the surface plane about which the moment is
    parallel to n); free moment T = ((M_c - d × F) · n) n.

    Parameters
    ----------
    force, moment : (..., 3) N, N·m (about ``centre``)
    centre : (3,) m;  normal : (3,) unit, upward
    threshold_n : float, N
        Below this normal force the COP is undefined.

    Returns
    -------
    cop : (..., 3) m, NaN where n·F < threshold
    free_moment : (..., 3) N·m, NaN where the COP is NaN
    """
    F = np.asarray(force, dtype=float)
    M = np.asarray(moment, dtype=float)
    n = np.asarray(normal, dtype=float)
    fn = F @ n
    ok = fn >= threshold_n
    d = np.cross(n, M) / np.where(ok, fn, 1.0)[..., None]
    cop = np.where(ok[..., None], centre + d, np.nan)
    tz = (M - np.cross(d, F)) @ n
    free = np.where(ok[..., None], tz[..., None] * n, np.nan)
    return cop, free


def kistler_cop_correction(plate: ForcePlate, cop: np.ndarray, force: np.ndarray, moment: np.ndarray,
                           centre: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply a type-3 plate's FPCOPPOLY correction (``ForcePlate.cop_poly``) to lab-frame COPs.

    In plate coordinates p = R^T (COP - c): p_xy <- p_xy - Δ(p_xy) with Kistler's polynomial
    (``ForcePlate.cop_poly``); the free moment follows from the corrected point,
    T = ((M_c - (COP - c) × F) · n) n. Other plates are returned unchanged.
    """
    c = plate.cop_poly
    if plate.type != 3 or c is None:
        return cop, None
    R = plate_axes(plate.corners)
    p = (cop - centre) @ R
    x, y = p[..., 0], p[..., 1]
    p[..., 0] = x - ((c[0] * y**4 + c[1] * y**2 + c[2]) * x**3 + (c[3] * y**4 + c[4] * y**2 + c[5]) * x)
    p[..., 1] = y - ((c[6] * x**4 + c[7] * x**2 + c[8]) * y**3 + (c[9] * x**4 + c[10] * x**2 + c[11]) * y)
    corrected = centre + p @ R.T
    d = corrected - centre
    free = ((moment - np.cross(d, force)) @ normal)[..., None] * normal
    return corrected, np.where(np.isfinite(corrected).all(axis=-1, keepdims=True), free, np.nan)


def plate_loads(plate: ForcePlate, *, point_rate: float | None = None, threshold_n: float = 20.0) -> dict:
    """One plate's unfiltered loads on the body in the canonical lab frame, at its analog rate:
    ``force`` (Ta, 3) N, ``moment`` (Ta, 3) N·m about the surface centre, ``cop`` (Ta, 3) m (NaN
    below ``threshold_n``, Kistler-corrected for type 3), ``free_moment`` (Ta, 3) N·m."""
    F, M, centre, normal = lab_wrench(plate, point_rate=point_rate)
    cop, free = centre_of_pressure(F, M, centre, normal, threshold_n=threshold_n)
    cop, corrected_free = kistler_cop_correction(plate, cop, F, M, centre, normal)
    return {"force": F, "moment": M, "cop": cop, "free_moment": free if corrected_free is None else corrected_free}
