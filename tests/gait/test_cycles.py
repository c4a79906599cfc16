"""Gait cycles, their validity and reasons, time normalisation and mean/SD, against hand-built cases."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.gait.cycles import curves_mean_sd, gait_cycles, kinetics_mask, mean_sd, normalise, normalise_cycles
from gaittool.gait.events import FOOT_OFF, FOOT_STRIKE, plate_contacts
from gaittool.io.trial import Event
from gaittool.data import Cycle, GroundReactions

RATE = 100.0


def _events(side, strikes, offs):
    return [Event(FOOT_STRIKE, side, t, "plate") for t in strikes] + [Event(FOOT_OFF, side, t, "plate") for t in offs]


def test_cycles_from_strikes_with_foot_off_and_reasons():
    ev = _events("R", [0.5, 1.6, 2.7, 3.8, 6.0], [1.15, 2.25, 4.45]) + _events("L", [1.05, 2.15], [0.6, 1.7])
    kin = {"R": np.ones(700, bool), "L": np.ones(700, bool)}
    kin["R"][300:311] = False                           # 11 frames missing in the third right cycle (2.7 - 3.8 s)
    cycles = gait_cycles(ev, rate_hz=RATE, n_frames=700, kinematics_valid=kin,
                         kinetics_valid={"R": np.ones(700, bool)})
    right = [c for c in cycles if c.side == "R"]
    left = [c for c in cycles if c.side == "L"]
    assert [(c.start, c.end) for c in right] == [(0.5, 1.6), (1.6, 2.7), (2.7, 3.8), (3.8, 6.0)]
    assert right[0].foot_off == 1.15 and right[0].valid_kinematics and right[0].valid_kinetics and right[0].reason == ""
    assert np.isnan(right[2].foot_off)
    assert not right[2].valid_kinematics and "no foot off" in right[2].reason
    assert "kinematics incomplete (10 %" in right[2].reason     # 11 of 111 frames
    assert not right[3].valid_kinematics and "abnormal duration 2.20 s (median 1.10 s)" in right[3].reason
    assert len(left) == 1 and left[0].valid_kinematics and not left[0].valid_kinetics
    assert "kinetics: no kinetics" in left[0].reason


def test_kinetics_need_every_frame_known():
    ev = _events("R", [0.5, 1.6, 2.7], [1.15, 2.25])
    kinet = np.ones(300, bool)
    kinet[200:210] = False                              # stance of the 2nd cycle off the plates
    cycles = gait_cycles(ev, rate_hz=RATE, n_frames=300, kinetics_valid={"R": kinet})
    assert [c.valid_kinetics for c in cycles] == [True, False]
    assert cycles[1].valid_kinematics and cycles[1].reason == "kinetics: no clean plate contact for kinetics"


def test_normalise_linear_and_sine():
    t = np.arange(300) / RATE
    x = np.column_stack([3.0 * t + 1.0, np.sin(2 * np.pi * t)])
    c = Cycle("R", 0.513, 1.613, np.nan, True, False)
    y = normalise(x, t, c, n=101)
    tq = np.linspace(0.513, 1.613, 101)
    np.testing.assert_allclose(y[:, 0], 3.0 * tq + 1.0, atol=1e-12)       # exact for a linear signal
    np.testing.assert_allclose(y[:, 1], np.sin(2 * np.pi * tq), atol=2e-3)  # linear-interpolation error < (2 pi dt)^2/8
    ys = normalise_cycles(x[:, 0], t, [c, Cycle("L", 2.0, 3.5, np.nan, True, False)])
    assert ys.shape == (2, 101) and np.isnan(ys[1, -1]) and np.isfinite(ys[1, 50])


def test_mean_sd_and_curves():
    assert mean_sd([1.0, 2.0, 3.0, np.nan]) == (2.0, 1.0, 3)
    m, s, n = mean_sd([4.2])
    assert m == 4.2 and np.isnan(s) and n == 1
    assert mean_sd([])[2] == 0
    curves = np.array([[1.0, 2.0], [3.0, np.nan]])
    mean, sd = curves_mean_sd(curves)
    np.testing.assert_allclose(mean, [2.0, 2.0])
    assert sd[0] == pytest.approx(np.sqrt(2.0)) and np.isnan(sd[1])


def _plates_grf(assign, invalid=()):
    """GroundReactions of len(assign) frames from per-plate foot codes (-1 none, 0 R, 1 L): 600 N on
    the plate wherever a code or an invalid entry says it is loaded."""
    assign = np.asarray(assign, dtype=np.int8)
    T, P = assign.shape
    loaded = assign >= 0
    for p, _, a, b, _ in invalid:
        loaded[a:b + 1, p] = True
    force = np.zeros((T, P, 3))
    force[..., 2] = np.where(loaded, 600.0, 0.0)
    cop = np.where(loaded[..., None], 0.0, np.nan) * np.ones((T, P, 3))
    return GroundReactions(force=force, cop=cop, free_moment=np.zeros((T, P, 3)),
                           plate_names=tuple(f"FP{p + 1}" for p in range(P)), foot_assignment=assign,
                           invalid_contacts=tuple(invalid))


def _walk():
    """Left foot: strikes 0.5, 1.6, 2.7 s, offs 1.15, 2.25 s; right: strikes 1.05, 2.15 s, off 1.7 s."""
    return _events("L", [0.5, 1.6, 2.7], [1.15, 2.25]) + _events("R", [1.05, 2.15], [1.7])


def _gate(grf, events):
    contacts = plate_contacts(grf, rate_hz=RATE)
    valid, reasons = kinetics_mask(events, contacts, grf, n_frames=len(grf.foot_assignment), rate_hz=RATE)
    return gait_cycles(events, rate_hz=RATE, n_frames=len(grf.foot_assignment), kinetics_valid=valid,
                       kinetics_reasons=reasons)


def test_a_clean_single_foot_stance_and_an_unloaded_swing_give_valid_kinetics():
    assign = np.full((300, 2), -1)
    assign[50:116, 0] = 1                                   # left stance 0.50-1.15 s on FP1
    assign[160:226, 1] = 1                                  # next left stance 1.60-2.25 s on FP2
    cycles = _gate(_plates_grf(assign), _walk())
    left = [c for c in cycles if c.side == "L"]
    assert [c.valid_kinetics for c in left] == [True, True] and left[0].reason == ""
    right = [c for c in cycles if c.side == "R"]             # right stance 1.05-1.70 s beside the plates
    assert not right[0].valid_kinetics and right[0].reason == "kinetics: stance 1.05-1.71 s not on a force plate"


def test_a_plate_load_on_a_swing_foot_or_a_shared_plate_invalidates_the_cycle():
    assign = np.full((300, 2), -1)
    assign[50:116, 0] = 1                                   # left stance on FP1
    assign[105:200, 1] = 1                                  # FP2: the right foot's load, wrongly given to the left
    cycles = _gate(_plates_grf(assign), _walk())
    first = [c for c in cycles if c.side == "L"][0]
    assert not first.valid_kinetics and "FP2 load given to the left foot in swing (1.18-1.58 s)" in first.reason
    # FP2 shared while both feet stand on it: 1.60-1.70 s given to neither and flagged for both
    assign = np.full((300, 2), -1)
    assign[50:116, 0] = 1
    assign[105:160, 1] = 0                                  # right alone on FP2
    assign[171:226, 1] = 1                                  # left alone on FP2 after the right foot off
    shared = [(1, s, 160, 170, "two feet on plate") for s in "RL"]
    cycles = _gate(_plates_grf(assign, shared), _walk())
    by = {(c.side, c.start): c for c in cycles}
    assert by["L", 0.5].valid_kinetics                      # its swing ends as the left foot lands on FP2
    for key in (("R", 1.05), ("L", 1.6)):
        assert not by[key].valid_kinetics and "two feet on plate FP2 (1.60-1.71 s)" in by[key].reason
    contacts = [c for c in plate_contacts(_plates_grf(assign, shared), rate_hz=RATE) if c.plate == 1]
    assert [(c.side, c.clean, np.isfinite(c.start), np.isfinite(c.end)) for c in contacts] == \
        [("R", True, True, False), ("", False, False, False), ("L", True, False, True)]


def test_a_foot_standing_beside_the_plates_before_its_detected_strike_is_not_swing():
    assign = np.full((300, 2), -1)
    assign[50:116, 0] = 1                                   # left stance 0.50-1.15 s on FP1, then swing to 1.60 s
    grf = _plates_grf(assign)
    events = _walk()
    t = np.arange(300) / RATE
    heel = np.column_stack([3.0 * t, np.full(300, 0.1), np.full(300, 0.10)])    # swinging at 3 m/s, 10 cm up
    heel[50:116] = [1.5, 0.1, 0.05]                         # standing on FP1, then beside the plates
    heel[160:226] = [4.8, 0.1, 0.05]
    heel[270:] = [8.1, 0.1, 0.05]
    feet = {"L": np.stack([heel, heel + [0.18, 0.0, -0.02]], axis=1), "R": None}
    contacts = plate_contacts(grf, rate_hz=RATE)
    valid, reasons = kinetics_mask(events, contacts, grf, n_frames=300, rate_hz=RATE, foot_points=feet)
    cycles = gait_cycles(events, rate_hz=RATE, n_frames=300, kinetics_valid=valid, kinetics_reasons=reasons)
    assert [c for c in cycles if c.side == "L"][0].valid_kinetics
    heel[150:226] = [4.5, 0.1, 0.05]                        # lands beside the plates at 1.50 s (still from 1.51 s)
    feet = {"L": np.stack([heel, heel + [0.18, 0.0, -0.02]], axis=1), "R": None}
    valid, reasons = kinetics_mask(events, contacts, grf, n_frames=300, rate_hz=RATE, foot_points=feet)
    first = [c for c in gait_cycles(events, rate_hz=RATE, n_frames=300, kinetics_valid=valid,
                                    kinetics_reasons=reasons) if c.side == "L"][0]
    assert not first.valid_kinetics
    assert first.reason == ("kinetics: the left foot stands beside the plates from 1.51 s, before its detected "
                            "strike at 1.60 s")
