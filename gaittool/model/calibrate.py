"""Static calibration of the HBM-Gait model (manual §3.1 and §4).

From a static trial (canonical frame, HBM marker names) and the subject's data, build the
segment frames of manual §4, the joint centres, the local marker coordinates and the
mass properties, and return a :class:`~gaittool.model.skeleton.Model`.

Joint centres: hip by Harrington et al. (2007) or a functional sphere fit; knee and ankle
as the midpoint of the lateral and medial markers, or half the measured width plus the
marker radius medial to the lateral marker (medial = the horizontal RASIS->LASIS direction);
subtalar joint 12 mm x (tibia length / 0.375) along -X of the foot (van den Bogert et al. 1994);
S1/L5 from Reynolds et al. (1982) as the manual gives it; T10/T11 at 26 % from T10 to XIPH
(Bruno et al. 2015). The static pose is the per-coordinate median of the static frames.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from gaittool.errors import GaitWarning, InputError
from gaittool.io.trial import Trial
from gaittool.model.fk import forward_kinematics, joint_centres, marker_positions
from gaittool.dofs import DOF, N_DOF, SEGMENT_NAMES, TRUNK_DOFS
from gaittool.model.markerset import (EXTRA_MARKER_WEIGHT, HBM, PELVIS_MARKERS, REQUIRED_STATIC,
                                      PIG_VIRTUAL_POINT, TRUNK_MARKERS, UPPER_BODY_LABEL)
from gaittool.model.rotations import euler_yxz, euler_zxy, frame_from_axes, rot_x, rot_y, rot_z
from gaittool.model.skeleton import Model, SkeletonGeometry, build_model

#: Harrington et al. (2007) J Biomech 40:595-602, regression on pelvic width PW and depth PD
#: only (mm), right hip in the pelvis frame (x anterior, y superior, z right in the paper):
#: x = -0.24 PD - 9.9, y = -0.30 PW - 10.9, z = 0.33 PW + 7.3.
HARRINGTON = {"x": (-0.24, "PD", -9.9), "up": (-0.30, "PW", -10.9), "lat": (0.33, "PW", 7.3)}

#: Reynolds et al. (1982) S1/L5 as in the manual §4.5: (depth factor, width factor).
REYNOLDS = {"male": (0.498888, 0.111790), "female": (0.543004, 0.102756)}

STJ_REFERENCE_TIBIA = 0.375  # m, van den Bogert et al. (1994) scaling of the 12 mm subtalar offset
STJ_BASE_OFFSET = 0.012      # m


@dataclass(frozen=True)
class FunctionalCentres:
    """Results of functional calibration to feed the static one (manual §3: functional first).

    hip : dict side -> (3,) hip centre in the pelvis frame (m);
    knee_axis : dict side -> ((3,) point, (3,) unit direction): the functional knee axis mapped
    into the static trial's lab coordinates (m);
    report : dict of the fits' figures and any rejection reason.
    """

    hip: dict
    knee_axis: dict
    report: dict


def static_pose(trial: Trial, *, min_valid: float = 0.5) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Robust static marker positions: per-coordinate median over frames, and the spread (m).

    The spread is the median absolute distance of the frames from that median (per marker).
    Markers valid in fewer than ``min_valid`` of the frames are dropped.
    """
    pos, spread = {}, {}
    for name, xyz in trial.markers.items():
        valid = np.all(np.isfinite(xyz), axis=1)
        if valid.mean() < min_valid or valid.sum() == 0:
            continue
        med = np.median(xyz[valid], axis=0)
        pos[name] = med
        spread[name] = float(np.median(np.linalg.norm(xyz[valid] - med, axis=1)))
    return pos, spread


def pelvis_frame(m: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis rotation (3, 3) and origin (3,) from the ASIS/PSIS markers (manual §4.4)."""
    mid_asis = 0.5 * (m["LASIS"] + m["RASIS"])
    mid_psis = 0.5 * (m["LPSIS"] + m["RPSIS"])
    R = frame_from_axes(y=m["LASIS"] - m["RASIS"], x=mid_asis - mid_psis, primary="y", secondary="x")
    return R, mid_asis


def harrington_hip(pw: float, pd: float) -> dict[str, np.ndarray]:
    """Hip centres in the pelvis frame (m) from pelvic width and depth (m), Harrington 2007."""
    PW, PD = pw * 1000.0, pd * 1000.0
    x = (HARRINGTON["x"][0] * PD + HARRINGTON["x"][2]) / 1000.0
    z = (HARRINGTON["up"][0] * PW + HARRINGTON["up"][2]) / 1000.0
    lat = (HARRINGTON["lat"][0] * PW + HARRINGTON["lat"][2]) / 1000.0
    return {"R": np.array([x, -lat, z]), "L": np.array([x, lat, z])}


def chord_centre(wand: np.ndarray, proximal: np.ndarray, lateral: np.ndarray, offset: float,
                 medial: np.ndarray) -> np.ndarray:
    """Plug-in Gait's "chord" joint centre (Davis et al. 1991; Vicon Plug-in Gait manual).

    The centre J lies in the plane of the wand marker, the proximal joint centre and the lateral
    marker, ``offset`` (half the joint width + the marker radius) from the lateral marker, with the
    lateral-marker-to-J line perpendicular to the J-to-proximal-centre line (J on the Thales
    circle over lateral-proximal): J = lateral + offset (cos(phi) u + sin(phi) v), cos(phi) =
    offset / |proximal - lateral|, u towards the proximal centre, v in the plane, on the
    ``medial`` side.
    """
    d = proximal - lateral
    length = float(np.linalg.norm(d))
    u = d / length
    normal = np.cross(wand - lateral, d)
    v = np.cross(normal, u)
    v /= np.linalg.norm(v)
    if v @ medial < 0:
        v = -v
    cos_phi = offset / length
    return lateral + offset * (cos_phi * u + np.sqrt(1.0 - cos_phi ** 2) * v)


def _sex_key(sex: str) -> str:
    return "female" if str(sex).lower().startswith("f") else "male"


def calibrate_static(trial: Trial, subject: dict, *, functional: FunctionalCentres | None = None,
                     extra_segments: dict[str, str] | None = None, use_medial: bool = True,
                     convention: str = "hbm") -> Model:
    """Build the subject's Model from a static trial.

    Parameters
    ----------
    trial : Trial
        Static trial, canonical frame, HBM marker names.
    subject : dict
        ``mass`` kg, ``height`` m, ``sex``; ``marker_diameter`` m (default 0.014);
        ``left_knee_width`` ... ``right_ankle_width`` m, needed only without medial markers.
    functional : FunctionalCentres, optional
        Functional hip centres / knee axes, used instead of Harrington / the static knee axis.
    extra_segments : dict marker -> segment name, optional
        Segment of tracking markers beyond the HBM set (default: assigned automatically); None
        leaves the marker out.
    use_medial : bool
        Use the medial knee/ankle markers where present (else the widths).
    convention : {"hbm", "pig"}
        ``"hbm"``: knee and ankle centres as the manual §4.1-4.2 defines them. ``"pig"``: Plug-in
        Gait's chord construction (:func:`chord_centre`) with the thigh (LTHI) and shank (LSHA)
        markers, the widths (or the medial-marker distance) and the shank's Y axis along
        AJC-LM, so that levels compare with Plug-in Gait outputs and norms (docs/validity.md).
    """
    src = trial.source or "static trial"
    _check_subject(subject, src)
    m, spread = static_pose(trial)
    missing = [n for n in REQUIRED_STATIC if n not in m]
    if missing:
        raise InputError(src, f"lacks the marker(s) {', '.join(missing)} that static calibration needs",
                         "check the label map in session.toml or re-label the static trial")
    if convention not in ("hbm", "pig"):
        raise InputError(src, f"is to be calibrated with the unknown angle convention {convention!r}",
                         'use angle_convention = "hbm" or "pig" in session.toml [options]')
    pig = convention == "pig"
    if pig:
        absent = [n for s in "RL" for n in (f"{s}LTHI", f"{s}LSHA") if n not in m]
        if absent:
            raise InputError(src, f"lacks the thigh/shank marker(s) {', '.join(absent)} that the Plug-in Gait "
                             "chord construction needs", 'set angle_convention = "hbm" or label those markers')
    sex = _sex_key(subject.get("sex", "male"))
    radius = 0.5 * float(subject.get("marker_diameter") or 0.014)
    warn: list[str] = []
    methods: dict[str, str] = {}

    Rp, op = pelvis_frame(m)
    pw = float(np.linalg.norm(m["LASIS"] - m["RASIS"]))
    pd = float(np.linalg.norm(0.5 * (m["LASIS"] + m["RASIS"]) - 0.5 * (m["LPSIS"] + m["RPSIS"])))
    hip_p = _hip_centres(pw, pd, functional, methods)
    if pig:
        methods["convention"] = "pig"
    hjc = {s: op + Rp @ hip_p[s] for s in "RL"}
    # medial direction: horizontal projection of RASIS -> LASIS (manual §4.1, §4.2)
    left = m["LASIS"] - m["RASIS"]
    left_h = left - (left @ np.array([0, 0, 1.0])) * np.array([0, 0, 1.0])
    left_h /= np.linalg.norm(left_h)
    kjc, ajc, knee_y, ankle_y = {}, {}, {}, {}
    for s in "RL":
        kjc[s], knee_y[s] = _knee_centre(m, s, subject, hjc[s], left_h, functional, pig, use_medial, radius,
                                         src, methods, warn)
        ajc[s], ankle_y[s] = _ankle_centre(m, s, subject, kjc[s], left_h, pig, use_medial, radius, src, methods)

    # segment frames (manual §4.1-4.3)
    Rf, Rs, Rft, stj, d_stj = {}, {}, {}, {}, {}
    for s in "RL":
        Rf[s] = frame_from_axes(z=hjc[s] - kjc[s], y=knee_y[s], primary="z", secondary="y")
        Rs[s] = frame_from_axes(z=kjc[s] - ajc[s], y=ankle_y[s], primary="z", secondary="y")
        foot_y = ankle_y[s] if (pig or (use_medial and f"{s}MM" in m)) else left_h
        Rft[s] = frame_from_axes(z=m[f"{s}HEE"] - m[f"{s}MT2"], y=foot_y, primary="z", secondary="y")
        tibia = float(np.linalg.norm(m[f"{s}LEK"] - m[f"{s}LM"]))
        d_stj[s] = STJ_BASE_OFFSET * tibia / STJ_REFERENCE_TIBIA
        stj[s] = ajc[s] - d_stj[s] * Rft[s][:, 0]
    trunk = _trunk(m, Rp, op, pw, pd, sex, float(subject["height"]), methods)

    q, offsets = _static_coordinates(m, Rp, op, Rf, Rs, Rft, stj, trunk)
    geometry = SkeletonGeometry(
        hip={s: hip_p[s] for s in "RL"}, s1l5=trunk.s1l5_pelvis, abdomen_length=trunk.abdomen_length,
        thorax_length=trunk.thorax_length,
        thigh_length={s: float(np.linalg.norm(hjc[s] - kjc[s])) for s in "RL"},
        shank_length={s: float(np.linalg.norm(kjc[s] - ajc[s])) for s in "RL"}, stj_offset=d_stj, **offsets)

    frames = {"Pelvis": (Rp, op), "Abdomen": (trunk.Ra, trunk.s1l5), "Thorax": (trunk.Rt, trunk.t1011)}
    for s in "RL":
        frames[f"{s}Femur"] = (Rf[s], hjc[s])
        frames[f"{s}Shank"] = (Rs[s], kjc[s])
        frames[f"{s}Foot"] = (Rft[s], stj[s])
    centres = {"S1L5": trunk.s1l5, "T10T11": trunk.t1011}
    for s in "RL":
        centres.update({f"{s}HJC": hjc[s], f"{s}KJC": kjc[s], f"{s}AJC": ajc[s], f"{s}STJ": stj[s]})
    markers = _segment_markers(m, frames, centres, extra_segments, trunk.tracked)

    dof_active = np.ones(N_DOF, bool)
    if not trunk.tracked:
        dof_active[list(TRUNK_DOFS)] = False
    warn += _pose_warnings(geometry, trunk)
    for w in warn:
        warnings.warn(w, GaitWarning, stacklevel=2)
    subj = {**subject, "sex": sex}
    calib = {"methods": methods, "joint_centres_static": {k: v.tolist() for k, v in centres.items()},
             "static_spread_mm": {k: round(v * 1000, 2) for k, v in spread.items()},
             "pelvic_width": pw, "pelvic_depth": pd, "warnings": warn, "trunk": trunk.tracked,
             "medial_markers": bool(use_medial and all(f"{s}MEK" in m and f"{s}MM" in m for s in "RL")),
             "source": trial.source, "source_hash": trial.source_hash}
    model = build_model(geometry, markers=markers, subject=subj, dof_active=dof_active, q_static=q,
                        calibration=calib)
    subtalar = {f"{s}subtalar": "regularised towards the static pose (collinear foot markers)" if rear
                else "free (Isman & Inman axis)" for s, rear in model.rearfoot_only.items()}
    res = marker_positions(model, q[None])[0] - np.array([m[n] for n in model.marker_names])
    residuals = {n: round(float(np.linalg.norm(r)) * 1000, 3) for n, r in zip(model.marker_names, res)}
    return replace(model, calibration={**model.calibration, "methods": {**methods, **subtalar},
                                       "static_residuals_mm": residuals})


def _check_subject(subject: dict, src) -> None:
    """InputError unless the subject has a positive mass and height."""
    for key, unit in (("mass", "kg"), ("height", "m")):
        value = subject.get(key)
        if value is None or value == "":
            raise InputError(src, f"comes with no subject {key} (neither session.toml nor the file gives it)",
                             f"add {key} = ... ({unit}) under [subject] in session.toml")
        if not float(value) > 0:
            raise InputError(src, f"comes with a subject {key} of {value} {unit}",
                             f"give a positive {key} in {unit} under [subject] in session.toml")


def _hip_centres(pw: float, pd: float, functional: FunctionalCentres | None, methods: dict) -> dict[str, np.ndarray]:
    """Hip centres in the pelvis frame (m): functional where fitted, else Harrington 2007 (method in ``methods``)."""
    if functional is not None and functional.hip:
        methods["hip"] = "functional (Halvorsen 2003)" if len(functional.hip) == 2 else "functional + Harrington"
        return {s: functional.hip.get(s, harrington_hip(pw, pd)[s]) for s in "RL"}
    methods["hip"] = "Harrington 2007"
    return harrington_hip(pw, pd)


def _joint_centre(m: dict, s: str, joint: str, lateral: str, medial: str, chord: str, proximal: np.ndarray,
                  left_h: np.ndarray, subject: dict, pig: bool, use_medial: bool, radius: float, src,
                  methods: dict) -> np.ndarray:
    """Side ``s``'s knee or ankle centre in the static pose (manual §4.1-4.2; method in ``methods``).

    Plug-in Gait's chord construction from the ``chord`` marker (LTHI, LSHA) and the ``proximal``
    centre; else the midpoint of the ``lateral`` and ``medial`` markers; else half the joint's
    width plus the marker radius medial of the lateral marker."""
    inward = left_h if s == "R" else -left_h
    lat, med = m[f"{s}{lateral}"], m.get(f"{s}{medial}")
    key = f"{'right' if s == 'R' else 'left'}_{joint}_width"
    if pig:
        offset = _half_width(subject, s, joint, lat, med, radius, src) + radius
        methods[f"{s}{joint}"] = f"Plug-in Gait chord ({chord})"
        return chord_centre(m[f"{s}{chord}"], proximal, lat, offset, inward)
    if use_medial and med is not None:
        methods[f"{s}{joint}"] = "medial marker"
        return 0.5 * (lat + med)
    if not subject.get(key):
        raise InputError(src, f"has no medial {joint} marker {s}{medial} and the subject has no {joint} width",
                         f"add {key} (m) to session.toml [subject]")
    methods[f"{s}{joint}"] = f"{joint} width"
    return lat + (0.5 * float(subject[key]) + radius) * inward


def _knee_centre(m: dict, s: str, subject: dict, hjc: np.ndarray, left_h: np.ndarray,
                 functional: FunctionalCentres | None, pig: bool, use_medial: bool, radius: float, src,
                 methods: dict, warn: list) -> tuple[np.ndarray, np.ndarray]:
    """Side ``s``'s knee centre (:func:`_joint_centre`) and the femur's Y axis: projected onto the
    functional knee axis where there is one, whose direction is then the Y axis (else LEK -> KJC);
    a warning when the given knee width and the medial-marker distance differ by over 2 cm."""
    kjc = _joint_centre(m, s, "knee", "LEK", "MEK", "LTHI", hjc, left_h, subject, pig, use_medial, radius, src,
                        methods)
    lek, mek = m[f"{s}LEK"], m.get(f"{s}MEK")
    width = subject.get(f"{'right' if s == 'R' else 'left'}_knee_width")
    if use_medial and mek is not None and width:
        measured = float(np.linalg.norm(lek - mek)) - 2 * radius
        if abs(measured - float(width)) > 0.02:
            warn.append(f"{s} knee width {float(width) * 1000:.0f} mm differs from the medial-marker distance "
                        f"{measured * 1000:.0f} mm")
    if functional is not None and s in functional.knee_axis:
        point, direction = functional.knee_axis[s]
        direction = direction / np.linalg.norm(direction)
        methods[f"{s}knee"] = "functional axis (Gamage & Lasenby 2002)"
        return point + ((kjc - point) @ direction) * direction, direction if direction @ left_h > 0 else -direction
    return kjc, (kjc - lek) if s == "R" else (lek - kjc)


def _ankle_centre(m: dict, s: str, subject: dict, kjc: np.ndarray, left_h: np.ndarray, pig: bool,
                  use_medial: bool, radius: float, src, methods: dict) -> tuple[np.ndarray, np.ndarray]:
    """Side ``s``'s ankle centre (:func:`_joint_centre`) and the shank's Y axis: AJC -> LM with the
    chord, LM -> MM with the malleoli, else the horizontal medial direction."""
    ajc = _joint_centre(m, s, "ankle", "LM", "MM", "LSHA", kjc, left_h, subject, pig, use_medial, radius, src,
                        methods)
    lm, mm = m[f"{s}LM"], m.get(f"{s}MM")
    if pig:
        return ajc, (ajc - lm) if s == "R" else (lm - ajc)
    if use_medial and mm is not None:
        return ajc, (mm - lm) if s == "R" else (lm - mm)
    return ajc, left_h.copy()


@dataclass(frozen=True)
class _Trunk:
    """The trunk in the static pose (manual §4.5): abdomen and thorax frames (3, 3), S1/L5 in the
    lab and in the pelvis frame, T10/T11 (m), segment lengths (m), whether markers track it."""

    Ra: np.ndarray
    Rt: np.ndarray
    s1l5: np.ndarray
    s1l5_pelvis: np.ndarray
    t1011: np.ndarray
    abdomen_length: float
    thorax_length: float
    tracked: bool


def _trunk(m: dict, Rp: np.ndarray, op: np.ndarray, pw: float, pd: float, sex: str, height: float,
           methods: dict) -> _Trunk:
    """S1/L5 by Reynolds et al. (1982), T10/T11 at 26 % from T10 to XIPH, the abdomen and thorax
    frames from the trunk markers; without them an upright trunk of 0.17 x height, not tracked."""
    dep, wid = REYNOLDS[sex]
    s1l5_p = np.array([-dep * pd, 0.0, wid * pw])
    s1l5 = op + Rp @ s1l5_p
    tracked = all(n in m for n in TRUNK_MARKERS)
    if tracked:
        t1011 = m["T10"] + 0.26 * (m["XIPH"] - m["T10"])
        Ra = frame_from_axes(z=t1011 - s1l5, y=Rp[:, 1], primary="z", secondary="y")
        mid_low = 0.5 * (m["XIPH"] + m["T10"])
        mid_up = 0.5 * (m["JN"] + m["C7"])
        normal = np.cross(m["C7"] - mid_low, m["JN"] - mid_low)
        if normal @ Rp[:, 1] < 0:
            normal = -normal
        Rt = frame_from_axes(z=mid_up - mid_low, y=normal, primary="z", secondary="y")
        thorax_len = float(np.linalg.norm(mid_up - t1011))
        methods["trunk"] = "markers"
    else:
        Ra = frame_from_axes(z=np.array([0, 0, 1.0]), y=Rp[:, 1], primary="z", secondary="y")
        t1011 = s1l5 + 0.17 * height * Ra[:, 2]
        Rt = Ra.copy()
        thorax_len = 0.17 * height
        methods["trunk"] = "not tracked (no trunk markers): rigid, upright"
    return _Trunk(Ra=Ra, Rt=Rt, s1l5=s1l5, s1l5_pelvis=s1l5_p, t1011=t1011,
                  abdomen_length=float(np.linalg.norm(t1011 - s1l5)), thorax_length=thorax_len, tracked=tracked)


def _static_coordinates(m: dict, Rp, op, Rf: dict, Rs: dict, Rft: dict, stj: dict, trunk: _Trunk
                        ) -> tuple[np.ndarray, dict]:
    """(21,) q of the static pose from the relative segment rotations (pelvis Z-X-Y, joints Y-X-Z
    Euler angles), and the constant offsets the model keeps: the knee's and ankle's off-axis
    rotations, heel and toe along the foot, the trunk rotation split half to the abdomen and half
    to the thorax (SkeletonGeometry's ``knee_offset`` ... ``thorax_offset``)."""
    q = np.zeros(N_DOF)
    q[:3] = op
    rot, obl, tilt = euler_zxy(Rp)
    q[DOF["PelvicRot"]], q[DOF["PelvicObl"]], q[DOF["PelvicTilt"]] = rot, obl, tilt
    knee_off, ankle_off, heel_toe = {}, {}, {}
    for s in "RL":
        sign = 1.0 if s == "R" else -1.0
        a, b, c = euler_yxz(Rp.T @ Rf[s])
        q[DOF[f"{s}HipFlex"]], q[DOF[f"{s}HipAbAd"]], q[DOF[f"{s}HipRot"]] = a, sign * b, sign * c
        a, b, c = euler_yxz(Rf[s].T @ Rs[s])
        q[DOF[f"{s}KneeFlex"]] = a
        knee_off[s] = rot_x(b) @ rot_z(c)
        a, b, c = euler_yxz(Rs[s].T @ Rft[s])
        q[DOF[f"{s}AnkleFlex"]] = _wrap(a + np.pi)
        ankle_off[s] = rot_x(b) @ rot_z(c)
        heel_toe[s] = np.array([(Rft[s].T @ (m[f"{s}HEE"] - stj[s]))[2], (Rft[s].T @ (m[f"{s}MT2"] - stj[s]))[2]])
    qt = euler_yxz(Rp.T @ trunk.Rt) if trunk.tracked else np.zeros(3)
    half = rot_y(0.5 * qt[0]) @ rot_x(0.5 * qt[1]) @ rot_z(0.5 * qt[2])
    q[list(TRUNK_DOFS)] = qt
    return q, {"heel_toe": heel_toe, "knee_offset": knee_off, "ankle_offset": ankle_off,
               "abdomen_offset": (Rp.T @ trunk.Ra) @ half.T, "thorax_offset": (trunk.Ra.T @ trunk.Rt) @ half.T}


def _segment_markers(m: dict, frames: dict, centres: dict, extra_segments: dict | None, has_trunk: bool
                     ) -> dict[str, tuple[str, np.ndarray, float]]:
    """marker -> (segment, position in the segment frame (m), IK weight): the HBM markers on their
    segments, the extra ones by ``extra_segments`` or the nearest bone (:func:`_nearest_segment`)."""
    assigned = dict(extra_segments or {})
    markers: dict[str, tuple[str, np.ndarray, float]] = {}
    for name, pos in m.items():
        if name in HBM:
            spec = HBM[name]
            if spec.role == "trunk" and not has_trunk:
                continue
            seg, weight = spec.segment, spec.weight
        else:
            if name not in assigned and (UPPER_BODY_LABEL.search(name) or PIG_VIRTUAL_POINT.match(name)):
                continue
            if name in assigned and assigned[name] is None:
                continue   # on no segment (model/extra_markers.py)
            seg = assigned.get(name) or _nearest_segment(pos, centres, m)
            if seg is None or (seg in ("Abdomen", "Thorax") and not has_trunk):
                continue   # unassigned, or on a trunk that is not tracked (it would pull the pelvis)
            weight = EXTRA_MARKER_WEIGHT
        R, o = frames[seg]
        markers[name] = (seg, R.T @ (pos - o), weight)
    return markers


def _pose_warnings(geometry: SkeletonGeometry, trunk: _Trunk) -> list[str]:
    """Warnings the clinician should see: legs of unequal length, a thorax far from upright."""
    warn = []
    legs = {s: geometry.thigh_length[s] + geometry.shank_length[s] for s in "RL"}
    if abs(legs["R"] - legs["L"]) > 0.02:
        warn.append(f"leg length differs by {abs(legs['R'] - legs['L']) * 1000:.0f} mm between sides")
    tilt_deg = np.degrees(np.arccos(np.clip(trunk.Rt[:, 2] @ np.array([0, 0, 1.0]), -1, 1))) if trunk.tracked else 0.0
    if tilt_deg > 20:
        warn.append(f"static pose is {tilt_deg:.0f} deg from upright at the thorax")
    return warn


def _half_width(subject: dict, side: str, joint: str, lateral: np.ndarray, medial_marker, radius: float,
                src) -> float:
    """Half the knee or ankle width (m): the subject's measurement, else the medial-marker distance."""
    key = f"{'right' if side == 'R' else 'left'}_{joint}_width"
    if subject.get(key):
        return 0.5 * float(subject[key])
    if medial_marker is not None:
        return 0.5 * (float(np.linalg.norm(lateral - medial_marker)) - 2 * radius)
    raise InputError(src, f"has no {joint} width for side {side} (neither the subject nor a medial marker gives it)",
                     f"add {key} (m) to session.toml [subject]")


def _nearest_segment(pos: np.ndarray, c: dict[str, np.ndarray], m: dict[str, np.ndarray]) -> str | None:
    """Segment of an extra marker from the static pose: nearest bone line, within 15 cm."""
    lines = {}
    for s in "RL":
        lines[f"{s}Femur"] = (c[f"{s}HJC"], c[f"{s}KJC"])
        lines[f"{s}Shank"] = (c[f"{s}KJC"], c[f"{s}AJC"])
        lines[f"{s}Foot"] = (m[f"{s}HEE"], m[f"{s}MT2"])
    lines["Pelvis"] = (0.5 * (m["LASIS"] + m["RASIS"]), 0.5 * (m["LPSIS"] + m["RPSIS"]))
    lines["Thorax"] = (c["T10T11"], c["T10T11"] + 0.3 * np.array([0, 0, 1.0]))
    best, dist = None, 0.15
    for seg, (a, b) in lines.items():
        ab = b - a
        t = np.clip((pos - a) @ ab / (ab @ ab), 0, 1)
        d = float(np.linalg.norm(pos - (a + t * ab)))
        if seg == "Pelvis":
            d = min(d, min(float(np.linalg.norm(pos - m[n])) for n in PELVIS_MARKERS))
        if d < dist:
            best, dist = seg, d
    return best


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def model_joint_centres_static(model: Model) -> dict[str, np.ndarray]:
    """Joint centres of the model at its static pose (for checks against the static trial)."""
    return {k: v[0] for k, v in joint_centres(model, model.q_static[None]).items()}
