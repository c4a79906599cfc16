"""A virtual subject: HBM-Gait skeleton geometry, markers and mass properties from height, mass, sex.

Segment lengths are fractions of stature from Winter (2009), *Biomechanics and Motor Control
of Human Movement*, 4th ed., Fig. 4.1 (after Drillis & Contini 1966): hip (greater
trochanter) height 0.530 H, knee 0.285 H, ankle 0.039 H, foot length 0.152 H, foot width
0.055 H. Pelvic width and depth, knee and ankle widths and the trunk landmarks are typical
adult proportions (documented in ``docs/simulate.md``).

The markers are placed so that the calibration rules of the manual (§4) reproduce the
geometry exactly: ASIS and PSIS in the pelvis frame's XY plane, so the Harrington (2007)
equations on their width and depth give the hip centres; epicondyle and malleolus markers
symmetric about the knee and ankle centres along the knee and ankle axes, half the bone
width plus the marker radius from the centre; HEE and MT2 at the same height on the foot's
Z axis; T10 and XIPH so that 26 % from T10 to XIPH is the T10/T11 centre (Bruno et al. 2015).
Frames: X anterior, Y left, Z up (feet: X dorsal, Y left, Z posterior), metres.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from gaittool.errors import InputError
from gaittool.model.skeleton import Model, SkeletonGeometry, build_model
from gaittool.model.markerset import HBM_MARKERS

#: Winter (2009) Fig. 4.1 segment heights and lengths as fractions of stature.
WINTER_RATIOS = {"hip_height": 0.530, "knee_height": 0.285, "ankle_height": 0.039,
                 "foot_length": 0.152, "foot_width": 0.055}

#: Typical adult proportions (fractions of stature) for what Winter's figure does not give.
#: Inter-ASIS width ~245 mm and ASIS-PSIS depth ~160 mm for a 1.75 m adult (Harrington et al.
#: 2007 report means of 234-252 mm and 152-167 mm); epicondyle width ~100 mm, malleoli ~70 mm.
BODY_RATIOS = {
    "male": {"pelvic_width": 0.140, "pelvic_depth": 0.092, "psis_width": 0.050, "knee_width": 0.058,
             "ankle_width": 0.040, "thigh_radius": 0.045, "shank_radius": 0.030, "abdomen": 0.135,
             "thorax": 0.100, "chest_depth": 0.095},
    "female": {"pelvic_width": 0.150, "pelvic_depth": 0.090, "psis_width": 0.052, "knee_width": 0.056,
               "ankle_width": 0.039, "thigh_radius": 0.048, "shank_radius": 0.030, "abdomen": 0.130,
               "thorax": 0.096, "chest_depth": 0.090},
}

#: Heel back edge behind the ankle centre and MT heads in front of it, fractions of foot length.
FOOT_HEEL = 0.23
FOOT_MT = 0.49
FOOT_TOE = 0.77
TOE_OUT_DEG = 5.0


@dataclass(frozen=True)
class Subject:
    """The virtual subject: anthropometry, true geometry, markers and the true model.

    Attributes
    ----------
    height, mass : float, m and kg
    sex : str ("male" / "female")
    name : str
    marker_diameter : float, m
    pelvic_width, pelvic_depth : float, m (ASIS-ASIS, mid-ASIS to mid-PSIS, marker centres)
    knee_width, ankle_width : dict side -> float, m (bone widths, as a caliper measures)
    leg_length : dict side -> float, m (ASIS to medial malleolus, standing)
    geometry : SkeletonGeometry
    markers : dict name -> (segment, local (3,), weight), the nominal (true) marker placement
    model : Model built from them
    sole : dict side -> dict of foot-frame points: ``heel`` and ``mt`` rocker pivots on the
        sole, ``outline`` (K, 3) the sole outline, ``sole_x`` the sole plane (foot-frame X)
    standing_height : float, m; pelvis origin height in the neutral pose with the feet flat
    """

    height: float
    mass: float
    sex: str
    name: str
    marker_diameter: float
    pelvic_width: float
    pelvic_depth: float
    knee_width: dict
    ankle_width: dict
    leg_length: dict
    geometry: SkeletonGeometry
    markers: dict
    model: Model
    sole: dict
    standing_height: float
    foot_length: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def subject_dict(self) -> dict:
        """Subject parameters as session.toml and the C3D PROCESSING group hold them (SI units)."""
        return {"name": self.name, "mass": self.mass, "height": self.height, "sex": self.sex,
                "marker_diameter": self.marker_diameter,
                "left_knee_width": self.knee_width["L"], "right_knee_width": self.knee_width["R"],
                "left_ankle_width": self.ankle_width["L"], "right_ankle_width": self.ankle_width["R"],
                "left_leg_length": self.leg_length["L"], "right_leg_length": self.leg_length["R"]}


def harrington_hip_centres(*, pelvic_width: float, pelvic_depth: float) -> dict[str, np.ndarray]:
    """Hip joint centres (3,) in the pelvis frame from pelvic width and depth, m.

    Right hip (X anterior, Y left, Z up, origin mid-ASIS), in mm:
    x = -0.24 PD - 9.9, y = -(0.33 PW + 7.3), z = -0.30 PW - 10.9 (Harrington et al. 2007,
    J Biomech 40:595-602, the PW/PD-only regression); the left hip mirrors it.
    """
    PW, PD = 1000.0 * pelvic_width, 1000.0 * pelvic_depth
    x, y, z = -0.24 * PD - 9.9, -(0.33 * PW + 7.3), -0.30 * PW - 10.9
    return {"R": np.array([x, y, z]) / 1000.0, "L": np.array([x, -y, z]) / 1000.0}


def reynolds_s1l5(*, pelvic_width: float, pelvic_depth: float, sex: str) -> np.ndarray:
    """S1/L5 centre (3,) in the pelvis frame, m: x = -k_d PD, z = k_w PW (manual §4.5, Reynolds 1982)."""
    kd, kw = (0.543004, 0.102756) if sex == "female" else (0.498888, 0.111790)
    return np.array([-kd * pelvic_depth, 0.0, kw * pelvic_width])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def make_subject(*, height: float = 1.75, mass: float = 72.0, sex: str = "male", name: str = "sim01",
                 marker_diameter: float = 0.014) -> Subject:
    """Build the virtual subject of a given stature (m), body mass (kg) and sex.

    Returns a :class:`Subject` whose ``model`` (de Leva 1996 mass properties through
    ``build_model``) is the ground truth of every simulated trial.
    """
    sex = str(sex).strip().lower()
    sex = {"m": "male", "f": "female"}.get(sex, sex)
    if sex not in BODY_RATIOS:
        raise InputError("subject.sex", f"is {sex!r}, not male or female", "pass --sex male or --sex female")
    if not (0.8 <= height <= 2.3):
        raise InputError("subject.height", f"is {height} m, outside 0.8-2.3 m", "give the stature in metres")
    if not (15.0 <= mass <= 250.0):
        raise InputError("subject.mass", f"is {mass} kg, outside 15-250 kg", "give the body mass in kilograms")
    H = float(height)
    b = BODY_RATIOS[sex]
    r = 0.5 * marker_diameter
    PW, PD = b["pelvic_width"] * H, b["pelvic_depth"] * H
    L1 = (WINTER_RATIOS["hip_height"] - WINTER_RATIOS["knee_height"]) * H
    L2 = (WINTER_RATIOS["knee_height"] - WINTER_RATIOS["ankle_height"]) * H
    kw, aw = b["knee_width"] * H, b["ankle_width"] * H
    Lf, Wf = WINTER_RATIOS["foot_length"] * H, WINTER_RATIOS["foot_width"] * H
    h_ankle = WINTER_RATIOS["ankle_height"] * H

    hip = harrington_hip_centres(pelvic_width=PW, pelvic_depth=PD)
    s1l5 = reynolds_s1l5(pelvic_width=PW, pelvic_depth=PD, sex=sex)
    tibia = float(np.hypot(L2, 0.5 * (kw - aw)))      # LEK-LM marker distance in the neutral pose
    d_stj = 0.012 * tibia / 0.375                     # manual §4.1 (van den Bogert et al. 1994)
    h_stj = h_ankle - d_stj                           # subtalar centre above the sole
    sole_x = -h_stj
    z_heel, z_mt, z_toe = FOOT_HEEL * Lf, -FOOT_MT * Lf, -FOOT_TOE * Lf
    x_marker = sole_x + 0.035                         # HEE and MT2 marker centres 35 mm above the sole

    markers: dict[str, tuple[str, np.ndarray, float]] = {}
    weight = {m.name: m.weight for m in HBM_MARKERS}

    def put(name, seg, xyz):
        markers[name] = (seg, np.asarray(xyz, float), weight[name])

    # trunk (thorax frame, origin T10/T11): T10 + 0.26 (XIPH - T10) = 0 with both at z = 0
    xf = 0.74 * b["chest_depth"] * H                  # XIPH in front of T10/T11
    xb = 0.26 / 0.74 * xf
    h_up = b["thorax"] * H
    xm = 0.5 * (xf - xb)
    c = 0.040 * H
    put("T10", "Thorax", [-xb, 0.0, 0.0])
    put("XIPH", "Thorax", [xf, 0.0, 0.0])
    put("C7", "Thorax", [xm - c, 0.0, h_up + 0.015 * H])
    put("JN", "Thorax", [xm + c, 0.0, h_up - 0.015 * H])
    thorax_length = float(np.hypot(xm, h_up))
    # pelvis
    put("LASIS", "Pelvis", [0.0, 0.5 * PW, 0.0])
    put("RASIS", "Pelvis", [0.0, -0.5 * PW, 0.0])
    put("LPSIS", "Pelvis", [-PD, 0.5 * b["psis_width"] * H, 0.0])
    put("RPSIS", "Pelvis", [-PD, -0.5 * b["psis_width"] * H, 0.0])
    sole = {}
    for side in "LR":
        s = 1.0 if side == "R" else -1.0      # lateral is -s*Y
        put(f"{side}LTHI", f"{side}Femur", [0.01 * H, -s * (b["thigh_radius"] * H + r), -0.5 * L1])
        put(f"{side}LEK", f"{side}Femur", [0.0, -s * (0.5 * kw + r), -L1])
        put(f"{side}MEK", f"{side}Femur", [0.0, s * (0.5 * kw + r), -L1])
        put(f"{side}LSHA", f"{side}Shank", [0.005 * H, -s * (b["shank_radius"] * H + r), -0.5 * L2])
        put(f"{side}LM", f"{side}Shank", [0.0, -s * (0.5 * aw + r), -L2])
        put(f"{side}MM", f"{side}Shank", [0.0, s * (0.5 * aw + r), -L2])
        put(f"{side}HEE", f"{side}Foot", [x_marker, 0.0, z_heel + r])
        put(f"{side}MT2", f"{side}Foot", [x_marker, 0.0, z_mt])
        put(f"{side}MT5", f"{side}Foot", [sole_x + 0.022, -s * (0.45 * Wf + r), z_mt + 0.1 * Lf])
        wh, wt = 0.62 * Wf, 0.80 * Wf
        outline = np.array([[sole_x, -s * 0.5 * wh, z_heel], [sole_x, s * 0.5 * wh, z_heel],
                            [sole_x, s * 0.45 * Wf, z_mt], [sole_x, s * 0.5 * wt, z_toe],
                            [sole_x, -s * 0.5 * wt, z_toe], [sole_x, -s * 0.55 * Wf, z_mt]])
        sole[side] = {"heel": np.array([sole_x, 0.0, z_heel - 0.01]), "mt": np.array([sole_x, 0.0, z_mt]),
                      "toe": np.array([sole_x, 0.0, z_toe]), "outline": outline, "sole_x": sole_x,
                      "points": np.array([[sole_x, 0.0, z_heel - 0.01], [sole_x, -s * 0.3 * Wf, z_mt],
                                          [sole_x, s * 0.3 * Wf, z_mt], [sole_x, 0.0, z_heel]])}
    toe = np.radians(TOE_OUT_DEG)
    geometry = SkeletonGeometry(
        hip=hip, s1l5=s1l5, abdomen_length=b["abdomen"] * H, thorax_length=thorax_length,
        thigh_length={"R": L1, "L": L1}, shank_length={"R": L2, "L": L2},
        stj_offset={"R": d_stj, "L": d_stj},
        heel_toe={s: np.array([z_heel + r, z_mt]) for s in "RL"},
        ankle_offset={"R": _rx(-toe), "L": _rx(toe)})
    leg = float(-hip["R"][2] + L1 + L2)               # ASIS to malleolus, standing
    subj = {"mass": float(mass), "height": H, "sex": sex, "name": name, "marker_diameter": marker_diameter,
            "left_knee_width": kw, "right_knee_width": kw, "left_ankle_width": aw, "right_ankle_width": aw,
            "left_leg_length": leg, "right_leg_length": leg}
    model = build_model(geometry, markers=markers, subject=subj)
    standing = float(-hip["R"][2] + L1 + L2 + h_ankle)
    return Subject(height=H, mass=float(mass), sex=sex, name=name, marker_diameter=marker_diameter,
                   pelvic_width=PW, pelvic_depth=PD, knee_width={"R": kw, "L": kw}, ankle_width={"R": aw, "L": aw},
                   leg_length={"R": leg, "L": leg}, geometry=geometry, markers=markers, model=model, sole=sole,
                   standing_height=standing, foot_length=Lf)


def offset_markers(subject: Subject, rng: np.random.Generator, *, sd: float = 0.003) -> Model:
    """The model with every marker displaced in its segment frame by N(0, sd) per axis (m).

    Placement error of a real session (a misplaced marker is a constant offset on the bone);
    the true geometry (joint centres) does not move. Returns a Model used to write markers.
    """
    local = subject.model.marker_local + rng.normal(0.0, sd, subject.model.marker_local.shape)
    return replace(subject.model, marker_local=local)
