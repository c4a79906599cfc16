"""Event detectors against analytic trials with known heel strikes and toe offs (tests/gait/gait_synthetic.py)."""
from __future__ import annotations

import numpy as np
import pytest

from gait_synthetic import walking_trial
from gaittool.errors import InputError
from gaittool.gait.events import (
    FOOT_OFF, FOOT_STRIKE, fuse_events, match_events, normalise_event_labels, pelvis_centre, plate_contacts,
    plate_events, velocity_events, zeni_events,
)
from gaittool.io.trial import Event
from gaittool.data import GroundReactions

RATE = 100.0


def _offsets(truth_events, detected, *, window_s=0.2):
    """Offsets in frames of the detected events matched to the truth, and the number of truth events considered."""
    pairs = match_events(list(truth_events), detected, window_s=window_s)
    return np.array([dt * RATE for *_, dt in pairs])


def _interior(events, t_end, margin=0.4):
    return [e for e in events if margin < e.time < t_end - margin]


@pytest.mark.parametrize("treadmill", [False, True])
def test_plate_events_within_one_frame(treadmill):
    trial, grf, truth = walking_trial(treadmill=treadmill, plates=(("R", 1), ("L", 2), ("R", 3), ("L", 4)))
    ev = plate_events(grf, rate_hz=RATE)
    assert len(ev) == 8                                  # 4 contacts, strike + off each
    assert {e.method for e in ev} == {"plate"}
    d = _offsets(truth.events, ev)
    assert d.size == 8 and np.all(np.abs(d) <= 1.0)
    # sides come from the foot assignment
    assert [e.side for e in ev if e.label == FOOT_STRIKE] == ["R", "L", "R", "L"]


def test_plate_hysteresis_min_contact_and_invalid():
    T = 400
    t = np.arange(T) / RATE
    fz = np.zeros(T)
    on = (t > 1.0) & (t < 1.6)
    fz[on] = 600 * np.sin(np.pi * (t[on] - 1.0) / 0.6) ** 0.5
    fz[(t > 1.3) & (t < 1.32)] = 18.0                    # dip inside the hysteresis band: one contact, not two
    fz[(t > 2.5) & (t < 2.52)] = 80.0                    # 20 ms spike: shorter than min_contact_s
    fz[300:] += 17.0 * np.sin(np.arange(100))            # 17 N ripple: below the threshold, no contact
    force = np.zeros((T, 2, 3))
    force[:, 0, 2] = fz
    force[:, 1, 2] = fz
    assign = np.where(fz[:, None] > 20, 0, -1).astype(np.int8).repeat(2, axis=1)
    grf = GroundReactions(force=force, cop=np.full((T, 2, 3), np.nan), free_moment=np.zeros((T, 2, 3)),
                          plate_names=("A", "B"), foot_assignment=assign,
                          invalid_contacts=((1, "R", 90, 170, "foot over the plate edge"),))
    contacts = plate_contacts(grf, rate_hz=RATE, threshold_n=20.0, hysteresis_n=5.0, min_contact_s=0.05)
    main = [c for c in contacts if c.first < 200]
    assert len(main) == 2                                # one per plate; the dip and the spike are not contacts
    a, b = sorted(main, key=lambda c: c.plate)
    assert a.clean and not b.clean and "plate edge" in b.reason
    # rising crossing of 20 N of 600 sqrt(sin(pi u)): u = asin((20/600)^2)/pi
    t_on = 1.0 + 0.6 * np.arcsin((20 / 600) ** 2) / np.pi
    assert a.start == pytest.approx(t_on, abs=1 / RATE)
    assert a.end == pytest.approx(1.6 - (t_on - 1.0), abs=1 / RATE)
    ev = plate_events(grf, rate_hz=RATE)
    assert [(e.label, e.side) for e in ev if e.time < 2.0] == [(FOOT_STRIKE, "R"), (FOOT_OFF, "R")]
    with pytest.raises(InputError, match="hysteresis"):
        plate_contacts(grf, rate_hz=RATE, threshold_n=20.0, hysteresis_n=25.0)


def test_contact_cut_by_trial_start_gives_no_events():
    T = 200
    force = np.zeros((T, 1, 3))
    force[:60, 0, 2] = 500.0                              # loaded from frame 0
    grf = GroundReactions(force=force, cop=np.full((T, 1, 3), np.nan), free_moment=np.zeros((T, 1, 3)),
                          plate_names=("A",), foot_assignment=np.zeros((T, 1), np.int8))
    (c,) = plate_contacts(grf, rate_hz=RATE)
    assert not c.clean and "start" in c.reason and np.isnan(c.start)
    assert plate_events(grf, rate_hz=RATE) == []


@pytest.mark.parametrize("treadmill", [False, True])
def test_zeni_within_two_frames(treadmill):
    trial, _, truth = walking_trial(treadmill=treadmill, noise_mm=0.5, seed=3)
    ev = zeni_events(trial.markers, rate_hz=RATE)
    interior = _interior(truth.events, trial.n_frames / RATE)
    d = _offsets(interior, ev)
    assert d.size >= 0.95 * len(interior)
    assert np.mean(np.abs(d) <= 2.0) >= 0.95
    # no spurious events: every detected event is matched to a true one
    assert len(_offsets(ev, list(truth.events))) == len(ev)


@pytest.mark.parametrize("treadmill", [False, True])
def test_velocity_calibrated_within_two_frames(treadmill):
    trial, grf, truth = walking_trial(treadmill=treadmill, plates=(("R", 2), ("L", 2)))
    plate = plate_events(grf, rate_hz=RATE)
    ev = velocity_events(trial.markers, rate_hz=RATE, calibrate_from=plate,
                         belt_speeds=trial.belt_speeds if treadmill else None)
    interior = _interior(truth.events, trial.n_frames / RATE)
    d = _offsets(interior, ev)
    assert d.size >= 0.95 * len(interior)
    assert np.mean(np.abs(d) <= 2.0) >= 0.95
    assert {e.method for e in ev} == {"velocity"}


def test_velocity_estimates_belt_when_not_given():
    trial, grf, truth = walking_trial(treadmill=True, plates=(("R", 2), ("L", 2)))
    plate = plate_events(grf, rate_hz=RATE)
    ev = velocity_events(trial.markers, rate_hz=RATE, calibrate_from=plate)   # belt estimated from the heels
    d = _offsets(_interior(truth.events, trial.n_frames / RATE), ev)
    assert np.mean(np.abs(d) <= 2.0) >= 0.95


def _forefoot_landing():
    """One foot, 100 Hz: swings 0.5-1.0 s and 1.7-2.2 s (half-cosine, 1.2 m); at each landing the forefoot
    (MT2) stops with the swing while the heel is still coming down, 0.10 m over 0.16 s to 0.08 s after it
    (stepping down from raised plates). Heel strike by the heel alone: where the heel's speed, vertical
    descent included, falls below 0.3 m/s: 0.0158 s before it lands, so 1.064 and 2.264 s; the toe falls
    below 0.3 m/s 0.0127 s before its swing ends, at 0.987 and 2.187 s."""
    t = np.arange(300) / RATE
    x, heel_z = np.zeros_like(t), np.zeros_like(t)
    for t0, t1, start in ((0.5, 1.0, 0.0), (1.7, 2.2, 1.2)):
        x[t >= t0] = start + 1.2 * (1 - np.cos(np.pi * np.clip((t[t >= t0] - t0) / (t1 - t0), 0, 1))) / 2
        lift = (t > t0) & (t <= t1 - 0.08)
        heel_z[lift] = 0.10
        down = (t > t1 - 0.08) & (t < t1 + 0.08)
        heel_z[down] = 0.05 * (1 + np.cos(np.pi * (t[down] - (t1 - 0.08)) / 0.16))
    heel = np.stack([x - 0.2, np.zeros_like(t), heel_z + 0.05], axis=1)
    toe = np.stack([x, np.zeros_like(t), np.full_like(t, 0.05)], axis=1)
    return heel, toe


def test_a_forefoot_landing_strikes_when_the_toe_stops():
    heel, toe = _forefoot_landing()
    thr = {"heel": 0.3, "toe": 0.3}
    both = velocity_events({"RHEE": heel, "RMT2": toe}, rate_hz=RATE, thresholds=thr, cutoff_hz=None)
    heel_only = velocity_events({"RHEE": heel}, rate_hz=RATE, thresholds=thr, cutoff_hz=None)
    strike = [e.time for e in both if e.label == FOOT_STRIKE]
    np.testing.assert_allclose(strike, [0.987, 2.187], atol=0.01)
    np.testing.assert_allclose([e.time for e in heel_only if e.label == FOOT_STRIKE], [1.064, 2.264], atol=0.01)


def test_fuse_prefers_plate_and_reports_disagreement():
    plate = [Event(FOOT_STRIKE, "R", 1.00, "plate"), Event(FOOT_OFF, "R", 1.62, "plate")]
    kin = [Event(FOOT_STRIKE, "R", 1.01, "zeni"), Event(FOOT_OFF, "R", 1.70, "zeni"),
           Event(FOOT_STRIKE, "L", 1.55, "zeni"), Event(FOOT_STRIKE, "R", 2.10, "zeni")]
    events, dis = fuse_events(plate, kin, tolerance_frames=3, rate_hz=RATE)
    assert [(e.side, e.label, e.time, e.method) for e in events] == [
        ("R", FOOT_STRIKE, 1.00, "plate"), ("L", FOOT_STRIKE, 1.55, "zeni"),
        ("R", FOOT_OFF, 1.62, "plate"), ("R", FOOT_STRIKE, 2.10, "zeni")]
    assert len(dis) == 1
    side, label, time, methods, frames = dis[0]
    assert (side, label, time, methods) == ("R", FOOT_OFF, 1.62, ("plate", "zeni"))
    assert frames == pytest.approx(8.0)


def test_normalise_event_labels():
    raw = [Event("LHS", "", 0.5), Event("RTO", "", 0.7), Event("Foot Strike", "Right", 0.9),
           Event("Foot Off", "Left", 1.1), Event("LON", "", 0.5), Event("Left Heel Strike", "", 1.5)]
    out = normalise_event_labels(raw)
    assert [(e.label, e.side) for e in out] == [
        (FOOT_STRIKE, "L"), ("LON", ""), (FOOT_OFF, "R"), (FOOT_STRIKE, "R"), (FOOT_OFF, "L"), (FOOT_STRIKE, "L")]


def test_pelvis_centre_uses_mid_psis_then_all_four():
    T = 3
    m = {"LPSIS": np.tile([0.0, 0.1, 1.0], (T, 1)), "RPSIS": np.tile([0.0, -0.1, 1.0], (T, 1)),
         "LASIS": np.tile([0.2, 0.12, 1.0], (T, 1)), "RASIS": np.tile([0.2, -0.12, 1.0], (T, 1))}
    m["LPSIS"][1] = np.nan
    pc = pelvis_centre(m)
    np.testing.assert_allclose(pc[0], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(pc[1], [(0.0 + 0.2 + 0.2) / 3, (-0.1 + 0.12 - 0.12) / 3, 1.0])
    with pytest.raises(InputError, match="pelvis"):
        pelvis_centre({"LHEE": np.zeros((T, 3))})
