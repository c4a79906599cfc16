"""The label table: GRAIL names, uniqueness, patterns, and the documentation in docs/mox.md."""
from __future__ import annotations

from pathlib import Path

import pytest

from gaittool.dofs import DOF_NAMES
from gaittool.io import channel_labels as L

DOCS = Path(__file__).resolve().parents[2] / "docs" / "mox.md"


def test_grail_names():
    # GRAIL / GOAT spellings (HBM manual §5.1 list; GOAT exports)
    assert L.angle_label("PelvicTilt") == "Rotation PelvicTil"
    assert L.angle_label("LKneeFlex") == "Rotation LKneeFlex"
    assert L.moment_label("RHipFlex") == "Moment RHipFlex"
    assert L.power_label("LAnkleFlex") == "Power LAnkleFlex"
    assert L.progression_label("L") == "LProgression"
    assert L.parameter_label("stance_time", "L") == "L.Stance.Time"
    assert L.parameter_label("step_width", "") == "Step.Width"
    assert L.belt_label("") == "Belt.Speed" and L.parameter_label("walking_speed", "") == "Walking.Speed"


def test_table_is_unique_and_complete():
    labels = [r.label for r in L.LABEL_TABLE]
    assert len(labels) == len(set(labels))
    assert all(r.kind in L.KINDS for r in L.LABEL_TABLE)
    assert sum(r.kind == "angle" for r in L.LABEL_TABLE) == 18 + 2      # 18 rotational DOFs + progression
    assert sum(r.kind == "moment" for r in L.LABEL_TABLE) == 15
    assert sum(r.kind == "power" for r in L.LABEL_TABLE) == 15
    for dof in DOF_NAMES[3:]:
        spec = L.lookup(L.angle_label(dof))
        assert spec.unit == "deg" and spec.side == (dof[0] if dof[1:4] in ("Hip", "Kne", "Ank") else "")
    assert L.lookup("Moment RKneeFlex").unit == "Nm/kg" and L.lookup("Power LHipRot").unit == "W/kg"
    assert L.lookup("R.GRF.Z").unit == "%BW" and L.lookup("L.Step.Length").side == "L"


@pytest.mark.parametrize("label, unit, side, kind", [
    ("Force soleus_r", "N", "R", "force"), ("Activation glut_med1_l", "F/Fmax", "L", "activation"),
    ("FP2.Force.Z", "N", "", "grf"), ("FP1.COP.X", "m", "", "grf"), ("FP3.Moment.Z", "Nm", "", "grf"),
    ("Residual Marker.LASIS", "mm", "", "residual"), ("L.Rotation PelvicTil", "deg", "L", "angle"),
    ("R.Moment TrunkTilt", "Nm/kg", "R", "moment"),
])
def test_patterns(label, unit, side, kind):
    spec = L.lookup(label)
    assert (spec.unit, spec.side, spec.kind) == (unit, side, kind)


def test_unknown_and_inverse():
    assert L.lookup("EMG glumx_R") is None
    assert L.lookup("L.Rotation RKneeFlex") is None          # only side-less channels get side copies
    assert L.lookup("FP1.Force.Z").channel_type == "FORCE_Z"
    assert L.parameter_name("R.Step.Length") == ("step_length", "R")
    assert L.parameter_name("Double.Support.Percent") == ("double_support_pct", "")
    assert L.parameter_label("toe_clearance", "R") == "R.Toe.Clearance"
    assert L.parameter_name("R.Toe.Clearance") == ("toe_clearance", "R")
    assert L.dof_of("Rotation PelvicTil") == "PelvicTilt" and L.dof_of("Moment RKneeFlex") == "RKneeFlex"
    assert L.dof_of("Force soleus_r") is None


def test_every_label_is_documented():
    text = DOCS.read_text(encoding="utf-8")
    for row in L.LABEL_TABLE:
        if row.kind == "parameter":
            base = row.label[2:] if row.label[:2] in ("L.", "R.") else row.label
            assert f"`{base}`" in text, base
        else:
            assert f"| `{row.label}` | {row.unit} |" in text, row.label
    for name in L.PARAMETERS:
        assert f"| `{name}` |" in text
