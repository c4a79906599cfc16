"""The HBM-Gait skeleton: 9 segments, 21 DOF, compiled once into flat joint operations.

Manual §4: Pelvis (root, 6 DOF), Abdomen and Thorax (3 coupled trunk DOF), femurs
(3 DOF hips), shanks (knee hinge; constant ab/adduction and rotation), feet (ankle hinge,
then the subtalar hinge 12 mm x tibia/0.375 distal along -X of the foot, about the
Isman & Inman axis). Axis and sign conventions: ``docs/conventions.md``.

Each segment's pose relative to its parent is a fixed translation (the joint centre in
the parent frame) followed by a list of operations, applied in order to the moving frame:
``("R", C)`` fixed rotation, ``("q", axis, dof, coef)`` rotation by coef*q[dof] about
``axis`` of the current frame, ``("t", v)`` fixed translation, ``("tq", axis, dof)``
translation by q[dof] along ``axis``. Forward kinematics and the analytic Jacobian
(``model/fk.py``) read only these operations (compiled once, as adam's tree cache).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gaittool.errors import InputError
from gaittool.model.anthropometry import (MassProperties, foot_length, segment_properties, thorax_with_head_and_arms,
                                          total_mass_fraction)
from gaittool.dofs import N_DOF, SEGMENT_NAMES, SEGMENT_PARENT, DOF
from gaittool.model.rotations import rot_y

EX, EY, EZ = np.eye(3)

#: Spread (m) of a foot's markers off their best-fit line below which they count as collinear.
COLLINEAR_FOOT_M = 0.010

#: Isman & Inman (1969) subtalar axis of the right foot, in the right foot frame
#: (X dorsal, Y left, Z posterior): 42 deg above the horizontal, 23 deg medial, pointing forward.
STJ_AXIS_RIGHT = np.array([np.sin(np.radians(42)),
                           np.cos(np.radians(42)) * np.sin(np.radians(23)),
                           -np.cos(np.radians(42)) * np.cos(np.radians(23))])


def mirror(v: np.ndarray) -> np.ndarray:
    """Reflect a vector (3,) or matrix (3, 3) across the sagittal plane (y -> -y)."""
    M = np.diag([1.0, -1.0, 1.0])
    v = np.asarray(v, float)
    return M @ v if v.ndim == 1 else M @ v @ M


def mirror_axis(a: np.ndarray) -> np.ndarray:
    """The left-side rotation axis whose positive rotation mirrors a positive rotation about ``a``.

    A reflection M maps a rotation about a by t to a rotation about -(M a) by t (det M = -1).
    """
    return -mirror(a)


@dataclass(frozen=True)
class SkeletonGeometry:
    """One subject's skeleton geometry (metres; frames of manual §4).

    Per-side entries are dicts keyed ``"R"`` and ``"L"``.

    Attributes
    ----------
    hip : dict[str, (3,)]            hip joint centre in the pelvis frame
    s1l5 : (3,)                      S1/L5 joint centre in the pelvis frame
    abdomen_length : float           S1/L5 to T10/T11
    thorax_length : float            T10/T11 to the JN-C7 midpoint
    abdomen_offset, thorax_offset : (3, 3)   constant rotations preceding the trunk DOF
    thigh_length, shank_length : dict[str, float]   hip-knee and knee-ankle centre distances
    knee_offset : dict[str, (3, 3)]  constant knee ab/adduction and rotation (after flexion)
    ankle_offset : dict[str, (3, 3)] constant rotation of the talus after the ankle hinge
    stj_offset : dict[str, float]    ankle centre to subtalar centre along -X of the foot
    stj_axis : dict[str, (3,)]       subtalar axis in the foot frame (right: Isman & Inman; left mirrored)
    heel_toe : dict[str, (2,)]       foot-frame Z of the heel and of the toe (MT2) ends, for the foot's mass
    """

    hip: dict
    s1l5: np.ndarray
    abdomen_length: float
    thorax_length: float
    thigh_length: dict
    shank_length: dict
    stj_offset: dict
    heel_toe: dict
    knee_offset: dict = field(default_factory=lambda: {"R": np.eye(3), "L": np.eye(3)})
    ankle_offset: dict = field(default_factory=lambda: {"R": np.eye(3), "L": np.eye(3)})
    abdomen_offset: np.ndarray = field(default_factory=lambda: np.eye(3))
    thorax_offset: np.ndarray = field(default_factory=lambda: np.eye(3))
    stj_axis: dict = field(default_factory=lambda: {"R": STJ_AXIS_RIGHT.copy(), "L": mirror_axis(STJ_AXIS_RIGHT)})

    def to_dict(self) -> dict:
        """JSON-ready nested lists."""
        def conv(v):
            if isinstance(v, dict):
                return {k: conv(x) for k, x in v.items()}
            if isinstance(v, np.ndarray):
                return v.tolist()
            return float(v)
        return {k: conv(getattr(self, k)) for k in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, d: dict) -> "SkeletonGeometry":
        def conv(v):
            if isinstance(v, dict):
                return {k: conv(x) for k, x in v.items()}
            if isinstance(v, list):
                return np.asarray(v, float)
            return float(v)
        return cls(**{k: conv(d[k]) for k in cls.__dataclass_fields__})


@dataclass(frozen=True)
class Model:
    """A calibrated subject model: geometry, compiled joint operations, markers, masses.

    Attributes
    ----------
    geometry : SkeletonGeometry
    joint_offset : (S, 3)             joint centre of each segment in its parent frame
    ops : tuple[tuple, ...]           per segment, its joint operations (module docstring)
    marker_names : tuple[str, ...]
    marker_segment : (M,) int         segment index of each marker
    marker_local : (M, 3)             marker position in its segment frame, m
    marker_weight : (M,)              IK weight (0: calibration only)
    mass : (S,) kg;  com : (S, 3) m (segment frame);  inertia : (S, 3, 3) kg·m² (about the CM)
    dof_active : (21,) bool           DOFs the IK solves (trunk off without trunk markers)
    distal_markers : tuple of (k,) int  per segment, the markers its joint moves (derived)
    q_static : (21,)                  the static trial's pose
    subject : dict                    mass, height, sex, widths, marker_diameter, name
    calibration : dict                methods used, joint centres in the static pose, residuals, warnings
    """

    geometry: SkeletonGeometry
    joint_offset: np.ndarray
    ops: tuple
    marker_names: tuple
    marker_segment: np.ndarray
    marker_local: np.ndarray
    marker_weight: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    dof_active: np.ndarray
    q_static: np.ndarray
    subject: dict
    calibration: dict = field(default_factory=dict)
    distal_markers: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        # per segment, the markers its joint operations move (itself and its descendants),
        # compiled once: the Jacobian needs it at every LM iteration
        object.__setattr__(self, "distal_markers", tuple(
            np.flatnonzero(np.isin(self.marker_segment, subtree(s))) for s in range(len(SEGMENT_NAMES))))

    @property
    def body_mass(self) -> float:
        return float(self.subject["mass"])

    @property
    def n_markers(self) -> int:
        return len(self.marker_names)

    def marker_index(self, name: str) -> int:
        return self.marker_names.index(name)

    @property
    def rearfoot_only(self) -> dict[str, bool]:
        """Per side, whether the foot's IK markers are collinear (heel and one forefoot marker, as
        Plug-in Gait's HEE and TOE): their spread off the best-fit line is under COLLINEAR_FOOT_M
        per marker. Such a foot does not see rotation about its heel-toe line, which the oblique
        subtalar axis contains, so the IK regularises its subtalar angle (docs/validity.md)."""
        out = {}
        for side in "RL":
            on_foot = (self.marker_segment == SEGMENT_NAMES.index(side + "Foot")) & (self.marker_weight > 0)
            local = self.marker_local[on_foot]
            spread = (np.linalg.svd(local - local.mean(axis=0), compute_uv=False)[1] if len(local) >= 3 else 0.0)
            out[side] = bool(spread < COLLINEAR_FOOT_M * np.sqrt(max(len(local), 1)))
        return out

    @property
    def segment_lengths(self) -> dict[str, float]:
        """Lengths used for scaling: thigh, shank (mean of sides), foot, pelvis width."""
        g = self.geometry
        return {
            "thigh": float(np.mean([g.thigh_length[s] for s in "RL"])),
            "shank": float(np.mean([g.shank_length[s] for s in "RL"])),
            "foot": float(np.mean([g.heel_toe[s][0] - g.heel_toe[s][1] for s in "RL"])),
            "pelvis": float(np.linalg.norm(g.hip["R"] - g.hip["L"])),
        }


def compile_ops(g: SkeletonGeometry) -> tuple[np.ndarray, tuple]:
    """Joint offsets (S, 3) and operation lists of the 9 segments from the geometry."""
    offset = np.zeros((len(SEGMENT_NAMES), 3))
    ops: list[list] = [[] for _ in SEGMENT_NAMES]
    # Pelvis: world translations, then R = Rz(rot) Rx(obl) Ry(tilt)
    ops[0] = [("tq", EX, DOF["PelvisX"]), ("tq", EY, DOF["PelvisY"]), ("tq", EZ, DOF["PelvisZ"]),
              ("q", EZ, DOF["PelvicRot"], 1.0), ("q", EX, DOF["PelvicObl"], 1.0), ("q", EY, DOF["PelvicTilt"], 1.0)]
    trunk = [("q", EY, DOF["TrunkTilt"], 0.5), ("q", EX, DOF["TrunkFlex"], 0.5), ("q", EZ, DOF["TrunkRot"], 0.5)]
    offset[1] = g.s1l5
    ops[1] = [("R", np.asarray(g.abdomen_offset))] + trunk
    offset[2] = [0.0, 0.0, g.abdomen_length]
    ops[2] = [("R", np.asarray(g.thorax_offset))] + trunk
    for side in "RL":
        sign = 1.0 if side == "R" else -1.0
        femur, shank, foot = (SEGMENT_NAMES.index(f"{side}{n}") for n in ("Femur", "Shank", "Foot"))
        offset[femur] = g.hip[side]
        ops[femur] = [("q", EY, DOF[f"{side}HipFlex"], 1.0), ("q", sign * EX, DOF[f"{side}HipAbAd"], 1.0),
                      ("q", sign * EZ, DOF[f"{side}HipRot"], 1.0)]
        offset[shank] = [0.0, 0.0, -g.thigh_length[side]]
        ops[shank] = [("q", EY, DOF[f"{side}KneeFlex"], 1.0), ("R", np.asarray(g.knee_offset[side]))]
        offset[foot] = [0.0, 0.0, -g.shank_length[side]]
        ops[foot] = [("q", EY, DOF[f"{side}AnkleFlex"], 1.0), ("R", rot_y(-np.pi) @ np.asarray(g.ankle_offset[side])),
                     ("t", np.array([-g.stj_offset[side], 0.0, 0.0])),
                     ("q", np.asarray(g.stj_axis[side]) / np.linalg.norm(g.stj_axis[side]), DOF[f"{side}AnklePron"], 1.0)]
    return offset, tuple(tuple(o) for o in ops)


def mass_properties(g: SkeletonGeometry, *, sex: str, body_mass: float, height: float) -> list[MassProperties]:
    """de Leva mass properties of the 9 segments in their frames, scaled to sum to body_mass."""
    hjc_mid = 0.5 * (g.hip["R"] + g.hip["L"])
    pelvis_len = float(np.linalg.norm(g.s1l5 - hjc_mid))
    props = [segment_properties("lower_trunk", sex=sex, body_mass=body_mass, length=pelvis_len,
                                proximal=g.s1l5, distal=hjc_mid),
             segment_properties("middle_trunk", sex=sex, body_mass=body_mass, length=g.abdomen_length,
                                proximal=np.array([0, 0, g.abdomen_length]), distal=np.zeros(3)),
             thorax_with_head_and_arms(sex=sex, body_mass=body_mass, height=height, thorax_length=g.thorax_length)]
    legs = {}
    for side in "RL":
        L1, L2 = g.thigh_length[side], g.shank_length[side]
        heel, mt2 = g.heel_toe[side]
        Lf = foot_length(sex=sex, height=height, heel_to_mt2=float(heel - mt2))
        legs[side] = (segment_properties("thigh", sex=sex, body_mass=body_mass, length=L1,
                                         proximal=np.zeros(3), distal=np.array([0, 0, -L1])),
                      segment_properties("shank", sex=sex, body_mass=body_mass, length=L2,
                                         proximal=np.zeros(3), distal=np.array([0, 0, -L2])),
                      segment_properties("foot", sex=sex, body_mass=body_mass, length=Lf,
                                         proximal=np.array([0, 0, heel]), distal=np.array([0, 0, heel - Lf])))
    props += [legs["R"][0], legs["L"][0], legs["R"][1], legs["L"][1], legs["R"][2], legs["L"][2]]
    scale = 100.0 / total_mass_fraction(sex)
    return [MassProperties(p.mass * scale, p.com, p.inertia * scale) for p in props]


def build_model(geometry: SkeletonGeometry, *, markers: dict[str, tuple[str, np.ndarray, float]], subject: dict,
                dof_active: np.ndarray | None = None, q_static: np.ndarray | None = None,
                calibration: dict | None = None) -> Model:
    """Compile a Model from geometry, markers and the subject.

    Parameters
    ----------
    geometry : SkeletonGeometry
    markers : dict name -> (segment name, local position (3,) m, IK weight)
    subject : dict with at least ``mass`` (kg), ``height`` (m) and ``sex``
    dof_active : (21,) bool, default all True
    q_static : (21,) the static pose, default the neutral pose (ankles at 90 deg)
    """
    for key in ("mass", "height", "sex"):
        if key not in subject or subject[key] in (None, ""):
            raise InputError("subject", f"has no {key}", f"give the subject's {key} in session.toml [subject]")
    if not float(subject["mass"]) > 0:
        raise InputError("subject.mass", f"is {subject['mass']} kg", "give a positive body mass in kg")
    offset, ops = compile_ops(geometry)
    props = mass_properties(geometry, sex=subject["sex"], body_mass=float(subject["mass"]),
                            height=float(subject["height"]))
    names = tuple(markers)
    seg = np.array([SEGMENT_NAMES.index(markers[n][0]) for n in names], dtype=int)
    local = np.array([np.asarray(markers[n][1], float) for n in names]).reshape(-1, 3)
    weight = np.array([float(markers[n][2]) for n in names])
    if q_static is None:
        q_static = neutral_pose()
    return Model(geometry=geometry, joint_offset=offset, ops=ops, marker_names=names, marker_segment=seg,
                 marker_local=local, marker_weight=weight,
                 mass=np.array([p.mass for p in props]), com=np.array([p.com for p in props]),
                 inertia=np.array([p.inertia for p in props]),
                 dof_active=np.ones(N_DOF, bool) if dof_active is None else np.asarray(dof_active, bool),
                 q_static=np.asarray(q_static, float), subject=dict(subject), calibration=dict(calibration or {}))


def neutral_pose(n: int | None = None) -> np.ndarray:
    """q of the straight standing pose: all zeros except the ankles at 90 deg; (21,) or (n, 21)."""
    q = np.zeros(N_DOF)
    q[DOF["RAnkleFlex"]] = q[DOF["LAnkleFlex"]] = np.pi / 2
    return q if n is None else np.tile(q, (n, 1))


def subtree(segment: int) -> list[int]:
    """Indices of ``segment`` and all its descendants."""
    out = [segment]
    for s, p in enumerate(SEGMENT_PARENT):
        if p in out and s not in out:
            out.append(s)
    return out
