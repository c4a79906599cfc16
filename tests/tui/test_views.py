"""Channel pairing, filtering and the pane contents, without the app."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gaittool.results.data import Channel, TrialResults
from gaittool.tui.channels import default_group, filter_groups, group_channels, strip_side
from gaittool.tui.views import (build_curve, cycle_rows, event_rows, format_stat, normative_keys, parameter_rows,
                                quality_rows)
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


def test_group_channels_pairs_sides_and_pelvis_copies():
    chans = {c.label: c for c in [
        _ch("Rotation PelvicTil", "", cycles=False), _ch("L.Rotation PelvicTil", "L"), _ch("R.Rotation PelvicTil", "R"),
        _ch("Rotation LKneeFlex", "L"), _ch("Rotation RKneeFlex", "R"),
        _ch("Force soleus_l", "L", kind="force"), _ch("Force soleus_r", "R", kind="force"),
        _ch("L.Step.Length", "L", cycles=False, kind="parameter"),
        _ch("Residual Marker.RMS", "", cycles=False, kind="residual"),
    ]}
    groups = group_channels(chans)
    assert [(g.name, g.labels) for g in groups] == [
        ("Rotation PelvicTil", {"L": "L.Rotation PelvicTil", "R": "R.Rotation PelvicTil", "": "Rotation PelvicTil"}),
        ("Rotation KneeFlex", {"L": "Rotation LKneeFlex", "R": "Rotation RKneeFlex"}),
        ("Force soleus", {"L": "Force soleus_l", "R": "Force soleus_r"}),
        ("Residual Marker.RMS", {"": "Residual Marker.RMS"}),
    ]
    assert [g.name for g in filter_groups(groups, "KNEE")] == ["Rotation KneeFlex"]
    assert [g.name for g in filter_groups(groups, "soleus_r")] == ["Force soleus"]
    assert [g.name for g in filter_groups(groups, "force")] == ["Force soleus"]       # by kind too
    assert [g.name for g in filter_groups(groups, "rotation tIL")] == ["Rotation PelvicTil"]
    assert default_group(groups, chans).name == "Rotation KneeFlex"
    assert default_group(groups, chans, previous="Force soleus").name == "Force soleus"


def test_pelvis_group_plots_the_side_cycles_and_the_series_over_time():
    t = np.arange(300) / 100.0
    series = _ch("Rotation PelvicTil", "", cycles=False)
    series = Channel(series.label, "deg", "", 100.0, np.sin(t), None, "angle")
    lc = np.tile(np.linspace(0, 10, 101), (3, 1)) + np.arange(3)[:, None]
    chans = {"Rotation PelvicTil": series,
             "L.Rotation PelvicTil": Channel("L.Rotation PelvicTil", "deg", "L", 100.0, np.array([np.nan]), lc, "angle")}
    tr = TrialResults("t", {}, chans, {})
    group = group_channels(chans)[0]
    cyc = build_curve(tr, group)
    assert cyc.mode == "cycle" and cyc.labels == ("L.Rotation PelvicTil",)
    np.testing.assert_allclose(cyc.side("L").mean, np.linspace(0, 10, 101) + 1.0)
    np.testing.assert_allclose(cyc.side("L").sd, np.ones(101))                    # SD of 0, 1, 2 (ddof 1)
    over_time = build_curve(tr, group, mode="time")
    assert over_time.labels == ("Rotation PelvicTil",)                           # the NaN copy is left out
    np.testing.assert_allclose(over_time.x, t)
    assert normative_keys(chans["L.Rotation PelvicTil"]) == ["PelvicTilt", "PelvicTil"]


def test_normative_band_of_the_knee_comes_from_the_reference_set():
    tr = make_trial()
    norm = make_normative()
    knee = next(g for g in group_channels(tr.channels) if g.name == "Rotation KneeFlex")
    curve = build_curve(tr, knee, normative=norm)
    np.testing.assert_array_equal(curve.normative[0], norm.curves["angle:KneeFlex"].mean)
    hip = next(g for g in group_channels(tr.channels) if g.name == "Rotation HipFlex")
    assert build_curve(tr, hip, normative=norm).normative is None                 # no hip curve in the set


def test_parameter_rows_in_clinical_units_with_flags():
    tr = make_trial()
    sidecar = dict(tr.sidecar)
    sidecar["parameters"] = dict(sidecar["parameters"], foot_progression={"L": [math.radians(10.0), math.radians(2.0), 4]})
    rows = {r.name: r for r in parameter_rows(TrialResults("t", {}, tr.channels, sidecar), normative=make_normative())}
    assert rows["Foot progression angle"].unit == "deg" and rows["Foot progression angle"].left == "10 ± 2 (4)"
    assert rows["Step width"].flags == "LR↑" and rows["Step width"].normal == "0.08-0.16"
    assert rows["Cadence"].flags == "" and rows["Cadence"].both == "109 ± 2 (10)"
    assert rows["Stance"].unit == "%" and rows["Stance"].normal == "-"
    assert format_stat([1.0, None, 3]) == "1 (3)" and format_stat(None) == "-" and format_stat([None, 1, 2]) == "-"


def test_events_cycles_and_quality_rows():
    tr = make_trial(n_cycles=3, stride_s=1.0)
    ev = event_rows(tr)
    times = [r[0] for r in ev]
    assert times == sorted(times) and len(ev) == 12
    assert ev[0] == (pytest.approx(0.3), "L", "Foot Strike", "force plate")
    cyc = cycle_rows(tr)
    assert cyc[0] == ("L", "0.30", "1.30", "62", "yes", "yes", "-")
    assert cyc[2][4] == "NO" and cyc[2][6] == "gap in LLM longer than 0.1 s"
    q = dict(quality_rows(tr)[:4])
    assert q["marker RMS residual"] == "mean 4.2 mm, max 9.7 mm"
    assert q["worst markers"].startswith("LLM max 9.7")
    assert q["marker gaps"] == "LLM 21 frames, RHEE 3 frames"
    assert q["bridged (short gaps)"] == "34 frames: LAnkleFlex 20, LKneeFlex 14"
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


def test_event_disagreements_are_one_readable_line():
    tr = make_trial()
    sidecar = dict(tr.sidecar, quality={"event_disagreements": [["L", "Foot Strike", 19.995, ["plate", "velocity"], 3.21]]})
    rows = dict(quality_rows(TrialResults("t", {}, {}, sidecar)))
    assert rows["event disagreements"] == "1: L Foot Strike 20.00 s (plate vs velocity, 3.21 frames)"
