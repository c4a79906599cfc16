"""Spatio-temporal parameters (manual §6) and the whole analysis against analytic trials with known truth."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gait_synthetic import walking_trial
from gaittool.errors import InputError
from gaittool.gait.cycles import gait_cycles
from gaittool.gait.events import FOOT_OFF, FOOT_STRIKE
from gaittool.gait.parameters import (
    analyse_gait, foot_progression, format_gait_table, spatiotemporal, spatiotemporal_per_cycle,
)
from gaittool.io.trial import Event

RATE = 100.0


def _expected(truth):
    """Per side: parameter -> true value, SI units (stance_pct in %)."""
    out = {}
    T = truth.stride_time
    for s, o in (("R", "L"), ("L", "R")):
        st = truth.stance_frac[s]
        out[s] = {
            "walking_speed": truth.speed, "stride_time": T, "cadence": 120.0 / T,
            "step_time": truth.step_time[s], "step_length": truth.step_length[s],
            "stride_length": truth.stride_length, "step_width": truth.step_width,
            "stance_time": st * T, "swing_time": (1 - st) * T, "stance_pct": 100 * st, "swing_pct": 100 * (1 - st),
            "double_support_time": truth.double_support_frac[s] * T,
            "double_support_pct": 100 * truth.double_support_frac[s],
            "single_support_time": (1 - truth.stance_frac[o]) * T,
            "single_support_pct": 100 * (1 - truth.stance_frac[o]),
            "foot_progression": np.radians(truth.fpa_deg[s]),
        }
    return out


def _check(params, truth, *, rel=0.01, names=None):
    exp = _expected(truth)
    for s in ("L", "R"):
        for name, value in exp[s].items():
            if names is not None and name not in names:
                continue
            mean, sd, n = params[name][s]
            assert n >= 3, (name, s)
            assert mean == pytest.approx(value, rel=rel), (name, s, mean, value)


@pytest.mark.parametrize("treadmill", [False, True])
def test_parameters_from_true_events_within_one_percent(treadmill):
    trial, _, truth = walking_trial(treadmill=treadmill)
    cycles = gait_cycles(truth.events, rate_hz=RATE, n_frames=trial.n_frames)
    params = spatiotemporal(trial.markers, truth.events, cycles, rate_hz=RATE, belt_speeds=trial.belt_speeds or None)
    _check(params, truth, rel=0.01)
    # pooled entry: both sides' cycles
    assert params["stride_time"][""][2] == params["stride_time"]["L"][2] + params["stride_time"]["R"][2]
    assert params["cadence"][""][0] == pytest.approx(120.0 / truth.stride_time, rel=1e-3)


@pytest.mark.parametrize("treadmill", [False, True])
def test_analysis_with_detected_events(treadmill):
    trial, grf, truth = walking_trial(treadmill=treadmill, plates=(("R", 2), ("L", 2), ("R", 4), ("L", 4)),
                                      noise_mm=0.3, seed=11)
    gait = analyse_gait(trial, grf=grf)
    timing = {"double_support_time", "double_support_pct", "single_support_time", "single_support_pct"}
    _check(gait.parameters, truth, rel=0.01, names=set(_expected(truth)["R"]) - timing)
    # double/single support are short intervals between two events: within 1 % of the gait cycle
    for s in ("L", "R"):
        for name in ("double_support_pct", "single_support_pct"):
            exp = _expected(truth)[s][name]
            assert gait.parameters[name][s][0] == pytest.approx(exp, abs=1.0)
    methods = {e.method for e in gait.events}
    assert methods == {"plate", "velocity"}
    kinetic = [c for c in gait.cycles if c.valid_kinetics]
    assert {c.side for c in kinetic} == {"L", "R"}
    assert all(c.reason == "" for c in kinetic)
    # per-cycle values line up with the valid cycles
    n_valid_r = sum(c.valid_kinematics for c in gait.cycles if c.side == "R")
    assert len(gait.per_cycle["stride_time"]["R"]) == n_valid_r


def test_split_belt_step_length_uses_the_stance_foots_belt():
    t = np.arange(200) / RATE
    n = t.size
    still = lambda x, y: np.column_stack([np.full(n, x), np.full(n, y), np.full(n, 0.03)])
    markers = {"RHEE": np.column_stack([0.2 + (0.1 / 1.1) * t, np.full(n, -0.08), np.full(n, 0.03)]),
               "LHEE": still(0.25, 0.09), "LPSIS": still(0.0, 0.05), "RPSIS": still(0.0, -0.05),
               "LASIS": still(0.2, 0.12), "RASIS": still(0.2, -0.12)}
    ev = [Event(FOOT_STRIKE, "R", 0.0), Event(FOOT_OFF, "L", 0.15), Event(FOOT_STRIKE, "L", 0.5),
          Event(FOOT_OFF, "R", 0.7), Event(FOOT_STRIKE, "R", 1.1)]
    belts = {"left": np.full(n, 1.0), "right": np.full(n, 1.4)}
    cycles = gait_cycles(ev, rate_hz=RATE, n_frames=n)
    per = spatiotemporal_per_cycle(markers, ev, cycles, rate_hz=RATE, belt_speeds=belts)
    # right step: RHEE(1.1) - LHEE(0.5) + left belt over 0.5..1.1 s = 0.05 + 0.6
    assert per["step_length"]["R"][0] == pytest.approx(0.65, abs=1e-9)
    # stride: + left step LHEE(0.5) - RHEE(0) + right belt over 0..0.5 s = 0.05 + 0.7
    assert per["stride_length"]["R"][0] == pytest.approx(1.40, abs=1e-9)
    assert per["step_width"]["R"][0] == pytest.approx(0.17, abs=1e-12)
    assert per["walking_speed"]["R"][0] == pytest.approx(1.2, abs=1e-9)   # still pelvis + mean of the belts
    assert per["double_support_time"]["R"][0] == pytest.approx(0.15 + 0.2, abs=1e-12)
    assert per["single_support_time"]["R"][0] == pytest.approx(0.35, abs=1e-12)


def test_foot_progression_sign_is_medial_positive():
    T = 4
    heel = np.zeros((T, 3))
    a = np.radians(10.0)
    toward_left = np.tile([np.cos(a), np.sin(a), 0.0], (T, 1)) * 0.2
    fpa = foot_progression({"RHEE": heel, "RMT2": toward_left, "LHEE": heel, "LMT2": toward_left})
    np.testing.assert_allclose(fpa["R"], 10.0)    # right foot turned towards +Y (left) = medial = in-toeing
    np.testing.assert_allclose(fpa["L"], -10.0)   # left foot turned towards +Y = lateral = out-toeing


def test_no_force_plates_gives_kinematic_events_and_a_note():
    trial, _, truth = walking_trial()
    gait = analyse_gait(trial)
    assert {e.method for e in gait.events} == {"zeni"}
    assert not any(c.valid_kinetics for c in gait.cycles)
    assert any("no force plates" in n for n in gait.notes)
    assert gait.parameters["stride_time"]["R"][0] == pytest.approx(truth.stride_time, rel=0.01)
    assert all("kinetics: no kinetics (no force plate data)" in c.reason for c in gait.cycles if c.valid_kinematics)


def test_foot_that_misses_every_plate():
    trial, grf, truth = walking_trial(plates=(("R", 2), ("R", 4)))
    gait = analyse_gait(trial, grf=grf)
    assert any("left foot had no clean plate contact" in n for n in gait.notes)
    left = [c for c in gait.cycles if c.side == "L"]
    assert left and not any(c.valid_kinetics for c in left)
    assert sum(e.side == "L" and e.label == FOOT_STRIKE for e in gait.events) >= 6   # left events still found
    assert {e.method for e in gait.events if e.side == "L"} == {"velocity"}
    assert any(c.valid_kinetics for c in gait.cycles if c.side == "R")
    assert gait.parameters["step_length"]["L"][0] == pytest.approx(truth.step_length["L"], rel=0.01)


def test_invalid_plate_contact_is_not_used():
    trial, grf, _ = walking_trial(plates=(("R", 2), ("L", 2)), invalid_plates=(1,))
    gait = analyse_gait(trial, grf=grf)
    assert {e.method for e in gait.events if e.side == "L"} == {"velocity"}
    assert any("left foot had no clean plate contact" in n for n in gait.notes)


def test_single_stride():
    trial, _, truth = walking_trial(duration=1.5)
    gait = analyse_gait(trial)
    right = [c for c in gait.cycles if c.side == "R" and c.valid_kinematics]
    assert len(right) == 1
    mean, sd, n = gait.parameters["stride_time"]["R"]
    assert n == 1 and np.isnan(sd) and mean == pytest.approx(truth.stride_time, rel=0.01)
    assert any("single valid right stride: no SD" in s for s in gait.notes)
    assert any("no left gait cycle" in s for s in gait.notes)
    table = format_gait_table(gait)
    assert "1.10" in table and "±" not in table.split("\n")[4]   # Stride time row, right: mean only


def test_treadmill_without_belt_speed_estimates_it():
    trial, _, truth = walking_trial(treadmill=True)
    gait = analyse_gait(replace(trial, belt_speeds={}))
    assert any("belt speed estimated from the stance foot as 1.250 m/s" in n for n in gait.notes)
    assert gait.parameters["walking_speed"][""][0] == pytest.approx(truth.speed, rel=0.01)
    assert gait.parameters["step_length"]["R"][0] == pytest.approx(truth.step_length["R"], rel=0.01)


def test_file_events_are_kept_and_disagreements_reported():
    trial, _, truth = walking_trial()
    file_events = list(truth.events)
    k = next(i for i, e in enumerate(file_events) if e.time > 3.0 and e.label == FOOT_STRIKE)
    moved = file_events[k]
    file_events[k] = Event(moved.label, moved.side, moved.time + 0.06, "file")   # 6 frames late
    trial = replace(trial, events=tuple(file_events))
    gait = analyse_gait(trial, use_file_events=True)
    assert {e.method for e in gait.events} == {"file"}
    assert len(gait.events) == len(file_events)
    assert any(d[2] == pytest.approx(moved.time + 0.06) and abs(d[4] + 6) < 2.0 for d in gait.disagreements)
    # without the flag the file's events are reported against, never silently replaced
    gait2 = analyse_gait(trial)
    assert {e.method for e in gait2.events} == {"zeni"}
    assert any("stored in the file were kept aside" in n for n in gait2.notes)
    with pytest.raises(InputError, match="no foot strike or foot off events"):
        analyse_gait(replace(trial, events=()), use_file_events=True)


def test_format_gait_table_units_and_values():
    trial, _, truth = walking_trial()
    gait = analyse_gait(replace(trial, events=truth.events), use_file_events=True)
    lines = format_gait_table(gait).splitlines()
    head = lines[0].split()
    assert head[:4] == ["Parameter", "Unit", "Left", "Right"]
    fpa = next(line for line in lines if line.startswith("Foot progression angle"))
    assert " deg " in fpa and "-9.0" in fpa and "-6.0" in fpa
    speed = next(line for line in lines if line.startswith("Walking speed"))
    assert "1.25" in speed and "m/s" in speed
    stance = next(line for line in lines if line.startswith("Stance ") and " % " in line)
    assert "62.0 ± 0.0" in stance and "60.0 ± 0.0" in stance
    assert any(line.startswith("note: events from the file") for line in lines)
    assert any(line.startswith("Walking speed, both sides: 1.25 ± 0.00 m/s") for line in lines)


def test_kinematics_dof_status_excludes_cycles_of_that_side():
    from gaittool.dofs import DOF
    from gaittool.data import Kinematics

    trial, _, truth = walking_trial()
    T = trial.n_frames
    status = np.zeros((T, 21), np.int8)
    status[300:320, DOF["RKneeFlex"]] = 2                     # right knee missing over 3.0-3.2 s
    z = np.zeros((T, 21))
    kin = Kinematics(q=z, qd=z, qdd=z, rate=RATE, time=np.arange(T) / RATE, q_raw=z, marker_labels=(),
                     marker_residuals=np.zeros((T, 0)), frame_rms=np.zeros(T), dof_status=status)
    gait = analyse_gait(replace(trial, events=truth.events), kinematics=kin, use_file_events=True)
    bad = [c for c in gait.cycles if not c.valid_kinematics]
    assert [c.side for c in bad] == ["R"]
    assert bad[0].start < 3.0 < bad[0].end and "kinematics incomplete (18 %" in bad[0].reason   # 20 of 111 frames
    assert all(c.valid_kinematics for c in gait.cycles if c.side == "L")


def test_no_cycle_still_gives_the_trial_walking_speed():
    trial, _, truth = walking_trial(duration=0.9)           # one heel strike per side at most
    gait = analyse_gait(trial)
    assert not any(c.valid_kinematics for c in gait.cycles)
    mean, sd, n = gait.parameters["walking_speed"][""]
    # pelvis ripple 0.008 sin(4 pi t / T): displacement error at most 2 x 8 mm over 0.89 s
    assert n == 1 and np.isnan(sd) and mean == pytest.approx(truth.speed, abs=0.016 / 0.89)
    assert any("whole trial" in s for s in gait.notes)
    assert gait.parameters["stride_time"]["R"][2] == 0 and "-" in format_gait_table(gait)
