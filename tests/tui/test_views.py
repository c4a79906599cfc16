"""Channel pairing, filtering and the pane contents, without the app."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gaittool.data import Channel, Provenance, Quality, TrialResults
from gaittool.results.store import quality_from_json
from gaittool.tui.channels import default_group, filter_groups, group_channels, strip_side, untracked_dofs
from gaittool.tui.views import (STACKED_COLUMNS, build_curve, cycle_rows, event_rows, format_stat, parameter_rows,
                                parameter_table, quality_label, quality_rows)
from gaittool.tui.widgets import EventStrip
from tests.tui.synthetic import make_normative, make_trial


@pytest.mark.parametrize("label, side, expect", [
    ("Rotation LKneeFlex", "L", "Rotation KneeFlex"),
    ("Moment RHipFlex", "R", "Moment HipFlex"),
    ("L.Step.Length", "L", "Step.Length"),
    ("L.Rotation PelvicTil", "L", "Rotation PelvicTil"),
    ("Force soleus_r", "R", "Force soleus"),
    ("Activation glut_med1_l", "L", "Activation glut_med1"),
    ("Rotation RKneeFlex", "L", "Rotation RKneeFlex"),   # the other side's letter stays
    ("Rotation PelvicTil", "", "Rotation PelvicTil"),
    ("Residual Marker.LASIS", "", "Residual Marker.LASIS"),
])
def test_strip_side(label, side, expect):
    assert strip_side(label, side) == expect


def _ch(label, side, cycles=True, kind="angle", n=101):
    data = np.linspace(0, 1, 50)
    return Channel(label=label, unit="deg", side=side, rate=100.0, data=data,
                   cycles=np.zeros((2, n)) if cycles else None, kind=kind)


def test_group_channels_pairs_sides_under_clinical_names_by_report_section():
    chans = {c.label: c for c in [
        _ch("Rotation PelvicTil", "", cycles=False), _ch("L.Rotation PelvicTil", "L"), _ch("R.Rotation PelvicTil", "R"),
        _ch("Moment LKneeFlex", "L", kind="moment"), _ch("Moment RKneeFlex", "R", kind="moment"),
        _ch("Rotation LKneeFlex", "L"), _ch("Rotation RKneeFlex", "R"),
        _ch("Force soleus_l", "L", kind="force"), _ch("Force soleus_r", "R", kind="force"),
        _ch("Activation glut_med1_l", "L", kind="activation"),
        _ch("L.GRF.Z", "L", kind="grf"), _ch("R.GRF.Z", "R", kind="grf"),
        _ch("L.Step.Length", "L", cycles=False, kind="parameter"),
        _ch("Residual Marker.RMS", "", cycles=False, kind="residual"),
        _ch("Position PelvisX", "", cycles=False, kind="other"),
    ]}
    groups = group_channels(chans)
    # the report's titles (templates/clinical.toml), sections in the report's page order
    assert [(g.section, g.key, g.name) for g in groups] == [
        ("kinematics", "angle:PelvicTilt", "Pelvic tilt"),
        ("kinematics", "angle:KneeFlex", "Knee flexion"),
        ("kinetics", "moment:KneeFlex", "Knee extensor moment"),
        ("grf", "grf:Z", "GRF vertical"),
        ("activations", "activation:glut_med1", "Gluteus medius 1"),
        ("forces", "force:soleus", "Soleus"),
        ("other", "Residual Marker.RMS", "Marker residual RMS"),
        ("other", "Position PelvisX", "Pelvis position X (anterior-posterior)"),
    ]
    assert groups[0].labels == {"L": "L.Rotation PelvicTil", "R": "R.Rotation PelvicTil", "": "Rotation PelvicTil"}
    assert groups[1].labels == {"L": "Rotation LKneeFlex", "R": "Rotation RKneeFlex"}
    assert groups[1].ylabel == "Ext / Flex"
    assert [g.name for g in filter_groups(groups, "KNEE")] == ["Knee flexion", "Knee extensor moment"]
    assert [g.name for g in filter_groups(groups, "soleus_r")] == ["Soleus"]
    assert [g.name for g in filter_groups(groups, "kinetics")] == ["Knee extensor moment"]   # by section
    assert [g.name for g in filter_groups(groups, "rotation tIL")] == ["Pelvic tilt"]          # by label
    assert default_group(groups, chans).key == "angle:KneeFlex"
    assert default_group(groups, chans, previous="force:soleus").name == "Soleus"


def test_left_cycles_of_obliquity_are_mirrored_as_in_the_report():
    from gaittool.gait.normative import MIRRORED_ON_LEFT
    from gaittool.tui.channels import MIRRORED_ON_LEFT as TUI_MIRRORED

    assert TUI_MIRRORED == MIRRORED_ON_LEFT
    lc, rc = np.full((2, 101), 3.0), np.full((3, 101), -2.0)
    chans = {"L.Rotation PelvicObl": Channel("L.Rotation PelvicObl", "deg", "L", 100.0, np.empty(0), lc, "angle"),
             "R.Rotation PelvicObl": Channel("R.Rotation PelvicObl", "deg", "R", 100.0, np.empty(0), rc, "angle")}
    group = group_channels(chans)[0]
    assert group.name == "Pelvic obliquity" and group.mirror_left
    curve = build_curve(TrialResults("t", {}, chans, {}), group)
    np.testing.assert_allclose(curve.side("L").mean, -3.0)       # left up = the model's right side down
    np.testing.assert_allclose(curve.side("R").mean, -2.0)
    assert curve.mirrored


def test_a_dof_the_model_did_not_solve_is_not_tracked(tmp_path):
    """Without trunk markers the model's trunk DOFs are inactive (model/calibrate.py): the trunk
    angle is the static pose, constant; the model file says so, and so does the constant angle."""
    from gaittool.dofs import DOF_NAMES

    flat = Channel("Rotation TrunkTilt", "deg", "", 100.0, np.full(300, 4.2), None, "angle")
    moving = Channel("Rotation PelvicTil", "deg", "", 100.0, np.sin(np.arange(300) / 20.0), None, "angle")
    trunk_cycles = Channel("L.Rotation TrunkTilt", "deg", "L", 100.0, np.empty(0), np.full((2, 101), 4.2), "angle")
    chans = {c.label: c for c in (flat, moving, trunk_cycles)}
    assert untracked_dofs(TrialResults("t", {}, chans, {})) == {"TrunkTilt"}
    active = [not n.startswith("Trunk") for n in DOF_NAMES]
    (tmp_path / "S01.model.json").write_text(json.dumps({"dof_names": list(DOF_NAMES), "dof_active": active}))
    tr = TrialResults("t", {}, chans, {}, path=str(tmp_path / "t.mox"),
                      provenance=Provenance(model_file="/elsewhere/S01.model.json", model_sha256="0"))
    assert untracked_dofs(tr, tmp_path) == {"TrunkTilt", "TrunkFlex", "TrunkRot"}   # found by name
    groups = {g.key: g for g in group_channels(chans, untracked=untracked_dofs(tr, tmp_path))}
    assert not groups["angle:TrunkTilt"].tracked and groups["angle:PelvicTilt"].tracked
    curve = build_curve(tr, groups["angle:TrunkTilt"])
    assert curve.sides == () and curve.note.startswith("not tracked")


def test_parameter_rows_in_clinical_units_with_flags():
    tr = make_trial()
    sidecar = dict(tr.sidecar)
    sidecar["parameters"] = dict(sidecar["parameters"], foot_progression={"L": [math.radians(10.0), math.radians(2.0), 4]})
    rows = {r.name: r for r in parameter_rows(TrialResults("t", {}, tr.channels, sidecar), normative=make_normative())}
    assert rows["Foot progression angle"].unit == "deg" and rows["Foot progression angle"].left == "10 ± 2 (4)"
    assert rows["Step width"].flags == "LR↑" and rows["Step width"].normal == "0.08-0.16"
    assert rows["Cadence"].flags == "" and rows["Cadence"].both == "109 ± 2 (10)"
    assert rows["Stance"].unit == "%" and rows["Stance"].normal == "-"
    # a range stored in SI (rad) is shown and compared in the display unit: 10 deg is inside 5-15 deg
    from gaittool.gait.normative import Normative, NormRange

    fp = Normative(name="fp", parameters={"foot_progression": NormRange(mean=math.radians(10), sd=0.0,
                                                                        low=math.radians(5), high=math.radians(15))})
    row = next(r for r in parameter_rows(TrialResults("t", {}, tr.channels, sidecar), normative=fp)
               if r.name == "Foot progression angle")
    assert row.normal == "5-15" and row.flags == ""
    assert format_stat([1.0, None, 3]) == "1 (3)" and format_stat(None) == "-" and format_stat([None, 1, 2]) == "-"


def test_parameter_table_stacks_left_right_and_both_when_narrow():
    rows = parameter_rows(make_trial(), normative=make_normative())
    columns, wide = parameter_table(rows, 128)
    assert columns == ("Parameter", "Left", "Right", "Both", "Normal", "Flag")
    assert wide[2] == ("Step length (m)", "0.66 ± 0.02 (5)", "0.64 ± 0.021 (5)", "-", "-", "")
    columns, narrow = parameter_table(rows, 60)
    assert columns == STACKED_COLUMNS and len(narrow) == 3 * len(rows)
    assert [r[1] for r in narrow[:3]] == ["Left", "Right", "Both"]
    step_width = narrow[3 * 4:3 * 5]                      # the 5th parameter of the fixture
    assert step_width == [("Step width (m)", "Left", "-"), ("norm 0.08-0.16", "Right", "-"),
                          ("", "Both", "0.31 ± 0.01 (10) ↑")]
    # every cell fits the 80-column layout: name 18, side 5, value 21 (+ padding) <= 57
    assert max(len(r[0]) for r in narrow) <= 18 and max(len(r[2]) for r in narrow) <= 21


def test_events_cycles_and_quality_rows():
    tr = make_trial(n_cycles=3, stride_s=1.0)
    ev = event_rows(tr)
    times = [r[0] for r in ev]
    assert times == sorted(times) and len(ev) == 12
    assert ev[0] == (pytest.approx(0.3), "L", "Foot Strike", "force plate")
    cyc = cycle_rows(tr)
    assert cyc[0] == ("L", "0.30", "1.30", "62", "yes", "yes", "-")
    assert cyc[2][4] == "NO" and cyc[2][6] == "gap in LLM longer than 0.1 s"
    q = dict(quality_rows(tr))
    assert q["marker RMS residual"] == "mean 4.2 mm, max 9.7 mm"
    assert q["worst markers (mm)"].startswith("LLM max 9.7, mean 4.1")
    assert q["marker gaps"] == "LLM 21 frames, RHEE 3 frames"
    assert q["bridged frames (short gaps)"] == "34 frames: L ankle dorsiflexion 20, L knee flexion 14"
    assert q["reserve moments"] == "R max 2.5 N·m (R knee flexion), L max 0.9 N·m (L knee flexion)"
    empty = TrialResults("t", {}, {}, {})
    assert quality_rows(empty) == [("quality", "the results file records no quality figures")]


def test_event_strip_places_strikes_and_offs_on_the_time_line():
    strip = EventStrip()
    events = [(0.0, "L", "Foot Strike", "fp"), (1.0, "L", "Foot Off", "v"), (2.0, "R", "Foot Strike", "v")]
    strip.set_events(events)
    lines = strip.render_lines_for_width(23)
    assert lines[0] == "L |" + " " * 9 + "^" + " " * 10       # columns 0 and 10 of 21
    assert lines[1] == "R " + " " * 20 + "|"


def test_long_trial_names_keep_their_distinctive_end():
    from gaittool.tui.app import short_name

    names = ["ClinicalGaitExample__Gait_CGM2_1", "ClinicalGaitExample__Gait_CGM2_2"]
    shown = [short_name(n, 15) for n in names]
    assert shown == ["…e__Gait_CGM2_1", "…e__Gait_CGM2_2"] and all(len(s) == 15 for s in shown)
    assert short_name("walk01", 15) == "walk01"


def test_progress_messages_of_one_run_replace_each_other():
    from gaittool.tui.messages import StageFinished, StageProgress

    old, new = StageProgress("report", "events", 0.25), StageProgress("report", "report", 0.5)
    assert new.can_replace(old)
    assert not new.can_replace(StageProgress("solve", "events", 0.25))
    assert not new.can_replace(StageFinished("report", "S01", None))   # the end is never dropped


def test_event_strip_of_a_long_trial_shows_the_first_events():
    strip = EventStrip()
    events = [(0.5 * i, "L" if i % 2 else "R", "Foot Strike", "plate") for i in range(200)]
    strip.set_events(events)
    t0, t1 = strip.window(32)          # 30 cells: at most 10 events, 3 cells apart
    assert (t0, t1) == (0.0, 4.5)
    lines = strip.render_lines_for_width(32)
    assert lines[0].count("|") + lines[1].count("|") == 10


def test_quality_names_are_words_and_medial_markers_are_not_gaps():
    tr = make_trial()
    quality = dict(tr.quality.sections())
    quality["marker_residuals_mm"] = dict(quality["marker_residuals_mm"],
                                          LMEK={"mean": None, "max": None, "missing_frames": 660},
                                          RMM={"mean": None, "max": None, "missing_frames": 660},
                                          RLTHI={"mean": None, "max": None, "missing_frames": 660})
    quality["pelvis_residuals_measured_frames"] = {"frames": 54, "force_rms_N": 13.2, "force_max_N": 33.5,
                                                   "force_rms_percent_bw": 1.87, "moment_rms_Nm": 4.28,
                                                   "moment_max_Nm": 13.2}
    quality["kinetics_valid_frames"] = {"R": 280, "L": 270}
    quality["toe_clearance_min_mm"] = 12.0
    rows = quality_rows(TrialResults("t", {"nr_of_samples": 660}, {}, tr.sidecar, quality=quality_from_json(quality)))
    q = dict(rows)
    assert q["marker gaps"] == "RLTHI absent (all 660 frames), LLM 21 frames, RHEE 3 frames"
    assert q["calibration-only markers"].startswith("LMEK, RMM: used in the static trial only")
    assert q["pelvis residual force, measured loads (54 frames)"] == "RMS 13.2 N (1.9 % BW), max 33.5 N"
    assert q["frames with valid kinetics"] == "L 270, R 280 of 660"
    assert q["toe clearance min (mm)"] == "12"
    assert not any("_" in item for item, _ in rows)
    assert quality_label("force_rms_percent_bw") == "force RMS (% BW)" and quality_label("moment_max_Nm") == \
        "moment max (N·m)"


def test_event_disagreements_are_one_readable_line():
    tr = make_trial()
    quality = Quality(event_disagreements=(("L", "Foot Strike", 19.995, ("plate", "velocity"), 3.21),))
    rows = dict(quality_rows(TrialResults("t", {}, {}, tr.sidecar, quality=quality)))
    assert rows["event disagreements"] == "1: L Foot Strike 20.00 s (plate vs velocity, 3.21 frames)"
