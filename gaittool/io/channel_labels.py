"""The one table of gaittool's output channels: GRAIL-style label, unit, body side, kind, precision.

Labels follow the GRAIL / D-Flow HBM .mox files and the Gait Offline Analysis Tool exports
(``Rotation PelvicTil``, ``Rotation LKneeFlex``, ``Moment RHipFlex``, ``Power LAnkleFlex``,
``LProgression``, ``L.Stance.Time``) and extend them, in the same two patterns, to what GRAIL does
not publish:

* ``"<Quantity> <Name>"`` for signals of a model element (``Force soleus_r``, ``Reserve RKneeFlex``,
  ``Residual Pelvis.Force.X``, ``Residual Marker.LASIS``, ``Position PelvisX``);
* dotted names for measured and spatio-temporal quantities (``FP1.Force.Z``, ``R.GRF.Z``,
  ``Belt.Speed``, ``L.Step.Length``, ``Walking.Speed``); a leading ``L.`` / ``R.`` is the side.

A side-less channel that is cycle-normalised (pelvis, trunk) is written once as a time series
and once per side as a normalised-only channel named ``"<side>.<label>"``
(``L.Rotation PelvicTil``: pelvic tilt over the left gait cycles), see :func:`cycle_label`.
The table is documented in ``docs/mox.md``; a test checks that every fixed label is listed there.
Units inside gaittool are SI (DESIGN.md §3); the units here are those written to the file.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from gaittool.dofs import DOF_NAMES

#: gaittool DOF name -> the GRAIL / HBM manual's DOF name (the manual writes "PelvicTil").
GRAIL_DOF: dict[str, str] = {name: ("PelvicTil" if name == "PelvicTilt" else name) for name in DOF_NAMES}
_DOF_FROM_GRAIL = {v: k for k, v in GRAIL_DOF.items()}

KINDS = ("angle", "moment", "power", "force", "activation", "grf", "speed", "parameter", "residual", "other")
#: Channel kinds that need the plates: normalised, pooled and summarised on the cycles with valid
#: kinetics (all other kinds: on the cycles with valid kinematics).
KINETIC_KINDS = frozenset({"moment", "power", "force", "activation", "grf"})


@dataclass(frozen=True)
class LabelSpec:
    """How one channel is labelled and written.

    Attributes
    ----------
    label : str
        GRAIL-style channel label.
    unit : str
        Engineering unit written to ``channel_engineering_units``.
    side : str
        ``"L"``, ``"R"`` or ``""``.
    kind : str
        One of :data:`KINDS`.
    decimals : int
        Digits after the decimal point written to the .mox (xs:decimal has no exponent).
    description : str
        Long label (``channel_anatomical_label_long``).
    channel_type : str
        MoXie ``channel_type`` (FORCE_X ... MOMENT_Z or OTHER).
    normalised : bool
        Whether the channel carries per-cycle ``normalized_data``.
    """

    label: str
    unit: str
    side: str
    kind: str
    decimals: int
    description: str
    channel_type: str = "OTHER"
    normalised: bool = False


def _side_of(dof: str) -> str:
    return dof[0] if dof[0] in "LR" and dof[1:4] in ("Hip", "Kne", "Ank") else ""


_DOF_TEXT = {
    "PelvicTilt": "pelvic tilt (anterior +)", "PelvicObl": "pelvic obliquity (right side up +)",
    "PelvicRot": "pelvic rotation (turn to the left +)", "TrunkTilt": "trunk tilt (forward lean +)",
    "TrunkFlex": "trunk lateral flexion (right lean +)", "TrunkRot": "trunk rotation (twist to the left +)",
    "HipFlex": "hip flexion (+) / extension", "HipAbAd": "hip adduction (+) / abduction",
    "HipRot": "hip internal (+) / external rotation", "KneeFlex": "knee flexion (+) / extension",
    "AnkleFlex": "ankle dorsiflexion (+) / plantar flexion", "AnklePron": "subtalar pronation (+) / supination",
}
_MOMENT_TEXT = {
    "TrunkTilt": "trunk tilt moment", "TrunkFlex": "trunk lateral flexion moment", "TrunkRot": "trunk rotation moment",
    "HipFlex": "hip moment, extension +", "HipAbAd": "hip moment, abduction +", "HipRot": "hip moment, external rotation +",
    "KneeFlex": "knee moment, extension +", "AnkleFlex": "ankle moment, plantar flexion +",
    "AnklePron": "subtalar moment, pronation +",
}
_SIDE_WORD = {"L": "left ", "R": "right ", "": ""}


def _dof_text(dof: str, table: dict[str, str]) -> str:
    side = _side_of(dof)
    return _SIDE_WORD[side] + table[dof[1:] if side else dof]


def angle_label(dof: str) -> str:
    """``"Rotation RKneeFlex"`` for DOF ``"RKneeFlex"`` (gaittool DOF name, DESIGN order)."""
    return f"Rotation {GRAIL_DOF[dof]}"


def moment_label(dof: str) -> str:
    """``"Moment RHipFlex"`` (clinical internal moment, N·m/kg)."""
    return f"Moment {GRAIL_DOF[dof]}"


def power_label(dof: str) -> str:
    """``"Power RHipFlex"`` (joint power per axis, W/kg)."""
    return f"Power {GRAIL_DOF[dof]}"


def reserve_label(dof: str) -> str:
    """``"Reserve RKneeFlex"`` (reserve actuator moment of the muscle optimisation, N·m)."""
    return f"Reserve {GRAIL_DOF[dof]}"


def position_label(dof: str) -> str:
    """``"Position PelvisX"`` (pelvis translation in the canonical lab frame, m)."""
    return f"Position {dof}"


def muscle_label(quantity: str, name: str, side: str) -> str:
    """``"Force soleus_r"`` / ``"Activation glut_med1_l"``: gait2392 muscle name with OpenSim's side suffix."""
    return f"{quantity} {name}_{side.lower()}"


def progression_label(side: str) -> str:
    """``"LProgression"``: foot progression angle of one foot (GOAT's label), deg, in-toeing +."""
    return f"{side}Progression"


def plate_label(plate: int, quantity: str, axis: str) -> str:
    """``"FP1.Force.Z"`` for plate index 0 (1-based in the label); quantity Force, COP or Moment."""
    return f"FP{plate + 1}.{quantity}.{axis}"


def foot_grf_label(side: str, axis: str) -> str:
    """``"R.GRF.Z"``: total ground reaction force on one foot, % body weight."""
    return f"{side}.GRF.{axis}"


def belt_label(side: str) -> str:
    """``"Belt.Speed"`` (single belt) or ``"L.Belt.Speed"`` / ``"R.Belt.Speed"``."""
    return f"{side}.Belt.Speed" if side else "Belt.Speed"


def marker_residual_label(marker: str) -> str:
    """``"Residual Marker.LASIS"``; ``marker="RMS"`` gives the per-frame RMS over the markers."""
    return f"Residual Marker.{marker}"


def pelvis_residual_label(quantity: str, axis: str) -> str:
    """``"Residual Pelvis.Force.X"`` / ``"Residual Pelvis.Moment.Z"`` (world components)."""
    return f"Residual Pelvis.{quantity}.{axis}"


#: Whole-body balance channels (gait/stability.py): label -> description; all in m, lab frame.
STABILITY_CHANNELS: dict[str, str] = {
    "CoM.X": "whole-body centre of mass X", "CoM.Y": "whole-body centre of mass Y",
    "CoM.Z": "whole-body centre of mass Z",
    "XCoM.X": "extrapolated centre of mass X (Hof 2005)", "XCoM.Y": "extrapolated centre of mass Y (Hof 2005)",
    "MoS.AP": "margin of stability, anterior-posterior, to the feet in contact",
    "MoS.ML": "margin of stability, medio-lateral, to the feet in contact",
}


def cycle_label(label: str, side: str) -> str:
    """Normalised-only per-side copy of a side-less channel: ``"L.Rotation PelvicTil"``."""
    return f"{side}.{label}"


# Spatio-temporal parameters: gait/parameters.py name (its PARAMETERS table) -> (dotted base label, unit, decimals, text).
PARAMETERS: dict[str, tuple[str, str, int, str]] = {
    "walking_speed": ("Walking.Speed", "m/s", 4, "walking speed (pelvis markers + belt speed)"),
    "cadence": ("Cadence", "steps/min", 3, "cadence"),
    "step_time": ("Step.Time", "s", 4, "step time, contralateral to ipsilateral heel strike"),
    "stride_time": ("Stride.Time", "s", 4, "stride time, heel strike to heel strike"),
    "step_length": ("Step.Length", "m", 4, "step length (heel markers + belt travel)"),
    "stride_length": ("Stride.Length", "m", 4, "stride length"),
    "step_width": ("Step.Width", "m", 4, "step width (heel markers)"),
    "stance_time": ("Stance.Time", "s", 4, "stance time"),
    "swing_time": ("Swing.Time", "s", 4, "swing time"),
    "stance_pct": ("Stance.Percent", "%", 3, "stance time, % gait cycle"),
    "swing_pct": ("Swing.Percent", "%", 3, "swing time, % gait cycle"),
    "single_support_time": ("Single.Support.Time", "s", 4, "single support time"),
    "single_support_pct": ("Single.Support.Percent", "%", 3, "single support, % gait cycle"),
    "double_support_time": ("Double.Support.Time", "s", 4, "double support time"),
    "double_support_pct": ("Double.Support.Percent", "%", 3, "double support, % gait cycle"),
    "foot_progression": ("Foot.Progression", "deg", 3, "mean foot progression angle in stance, in-toeing +"),
    "mos_ap_hs": ("MoS.AP.HeelStrike", "m", 4, "margin of stability AP at heel strike (Hof 2005)"),
    "mos_ml_hs": ("MoS.ML.HeelStrike", "m", 4, "margin of stability ML at heel strike (Hof 2005)"),
    "min_toe_clearance": ("Min.Toe.Clearance", "m", 4, "minimum toe clearance in mid-swing"),
}
_PARAM_FROM_BASE = {v[0]: k for k, v in PARAMETERS.items()}

#: Parameters stored in SI inside whose written unit differs: name -> factor (rad -> deg).
PARAMETER_SCALE: dict[str, float] = {"foot_progression": 57.29577951308232}


def parameter_label(name: str, side: str) -> str:
    """``"L.Step.Length"`` for ``("step_length", "L")``, ``"Walking.Speed"`` for side ``""``.

    An unknown parameter name is kept: ``"toe_clearance"`` -> ``"Toe.Clearance"``.
    """
    base = PARAMETERS[name][0] if name in PARAMETERS else ".".join(w.capitalize() for w in name.split("_"))
    return f"{side}.{base}" if side else base


def parameter_name(label: str) -> tuple[str, str]:
    """Inverse of :func:`parameter_label`: ``"L.Step.Length"`` -> ``("step_length", "L")``."""
    side, base = (label[0], label[2:]) if label[:2] in ("L.", "R.") else ("", label)
    if base in _PARAM_FROM_BASE:
        return _PARAM_FROM_BASE[base], side
    return "_".join(w.lower() for w in base.split(".")), side


_AXES = ("X", "Y", "Z")


def _fixed_table() -> tuple[LabelSpec, ...]:
    rows: list[LabelSpec] = []
    for dof in DOF_NAMES[3:]:
        rows.append(LabelSpec(angle_label(dof), "deg", _side_of(dof), "angle", 3,
                              _dof_text(dof, _DOF_TEXT), normalised=True))
    for side in ("L", "R"):
        rows.append(LabelSpec(progression_label(side), "deg", side, "angle", 3,
                              f"{_SIDE_WORD[side]}foot progression angle (in-toeing +)", normalised=True))
    for dof in DOF_NAMES[6:]:
        rows.append(LabelSpec(moment_label(dof), "Nm/kg", _side_of(dof), "moment", 4,
                              _dof_text(dof, _MOMENT_TEXT), normalised=True))
    for dof in DOF_NAMES[6:]:
        side = _side_of(dof)
        rows.append(LabelSpec(power_label(dof), "W/kg", side, "power", 4,
                              f"{_SIDE_WORD[side]}{dof[1:] if side else dof} power (generation +)", normalised=True))
    for dof in DOF_NAMES[:3]:
        rows.append(LabelSpec(position_label(dof), "m", "", "other", 5,
                              f"pelvis origin {dof[-1]} in the canonical lab frame"))
    for q, unit, dec in (("Force", "N", 2), ("Moment", "Nm", 3)):
        for axis in _AXES:
            rows.append(LabelSpec(pelvis_residual_label(q, axis), unit, "", "residual", dec,
                                  f"pelvis residual {q.lower()} {axis}, world frame"))
    for side in ("R", "L"):
        for dof_short in ("HipFlex", "HipAbAd", "HipRot", "KneeFlex", "AnkleFlex", "AnklePron"):
            rows.append(LabelSpec(reserve_label(side + dof_short), "Nm", side, "residual", 3,
                                  f"{_SIDE_WORD[side]}{dof_short} reserve actuator moment"))
    for side in ("R", "L"):
        for axis in _AXES:
            rows.append(LabelSpec(foot_grf_label(side, axis), "%BW", side, "grf", 3,
                                  f"{_SIDE_WORD[side]}foot ground reaction force {axis}", normalised=True))
    for side in ("", "L", "R"):
        rows.append(LabelSpec(belt_label(side), "m/s", side, "speed", 4,
                              f"{_SIDE_WORD[side]}treadmill belt speed".lstrip()))
    for name, (base, unit, dec, text) in PARAMETERS.items():
        for side in ("", "L", "R"):
            rows.append(LabelSpec(parameter_label(name, side), unit, side, "parameter", dec,
                                  (_SIDE_WORD[side] + text).strip()))
    for label, text in STABILITY_CHANNELS.items():
        rows.append(LabelSpec(label, "m", "", "other", 5, text))
    rows.append(LabelSpec(marker_residual_label("RMS"), "mm", "", "residual", 3,
                          "RMS marker residual over the markers present"))
    return tuple(rows)


#: Every label whose name does not depend on the data (muscles, plates and markers are patterns).
LABEL_TABLE: tuple[LabelSpec, ...] = _fixed_table()
_BY_LABEL = {row.label: row for row in LABEL_TABLE}

_PATTERNS: tuple[tuple[re.Pattern, object], ...] = (
    (re.compile(r"^Force (?P<m>\w+)_(?P<s>[rl])$"),
     lambda g, lab: LabelSpec(lab, "N", g["s"].upper(), "force", 2, f"{g['m']} muscle force", normalised=True)),
    (re.compile(r"^Activation (?P<m>\w+)_(?P<s>[rl])$"),
     lambda g, lab: LabelSpec(lab, "F/Fmax", g["s"].upper(), "activation", 5,
                              f"{g['m']} muscle activation (F/Fmax)", normalised=True)),
    (re.compile(r"^FP(?P<p>\d+)\.Force\.(?P<a>[XYZ])$"),
     lambda g, lab: LabelSpec(lab, "N", "", "grf", 2, f"plate {g['p']} force {g['a']} on the body, lab frame",
                              f"FORCE_{g['a']}")),
    (re.compile(r"^FP(?P<p>\d+)\.COP\.(?P<a>[XYZ])$"),
     lambda g, lab: LabelSpec(lab, "m", "", "grf", 5, f"plate {g['p']} centre of pressure {g['a']}, lab frame")),
    (re.compile(r"^FP(?P<p>\d+)\.Moment\.(?P<a>[XYZ])$"),
     lambda g, lab: LabelSpec(lab, "Nm", "", "grf", 3, f"plate {g['p']} free moment {g['a']} about the COP",
                              f"MOMENT_{g['a']}")),
    (re.compile(r"^Residual Marker\.(?P<m>.+)$"),
     lambda g, lab: LabelSpec(lab, "mm", "", "residual", 3, f"marker {g['m']} residual (measured - model)")),
)

#: Decimals for a channel the table does not know (read from another tool's file).
DEFAULT_DECIMALS = 6


def lookup(label: str) -> LabelSpec | None:
    """The :class:`LabelSpec` of a label (fixed table, muscle/plate/marker patterns, or a
    ``"<side>.<label>"`` per-side normalised copy), or None for a label gaittool does not write."""
    if label in _BY_LABEL:
        return _BY_LABEL[label]
    for pattern, make in _PATTERNS:
        match = pattern.match(label)
        if match:
            return make(match.groupdict(), label)
    if label[:2] in ("L.", "R.") and label[2:] in _BY_LABEL:
        base = _BY_LABEL[label[2:]]
        if base.normalised and base.side == "":
            return LabelSpec(label, base.unit, label[0], base.kind, base.decimals,
                             f"{base.description}, {_SIDE_WORD[label[0]]}gait cycles", base.channel_type, True)
    return None


def dof_of(label: str) -> str | None:
    """gaittool DOF name of a ``Rotation`` / ``Moment`` / ``Power`` / ``Reserve`` / ``Position`` label."""
    quantity, _, name = label.partition(" ")
    if quantity in ("Rotation", "Moment", "Power", "Reserve", "Position"):
        return _DOF_FROM_GRAIL.get(name)
    return None
