"""Gait events and parameters on recorded trials against the events stored in the files (../shared/data).

Figures (printed by ``pytest -s tests/realdata/test_gait_real.py``) are tabulated in docs/gait.md.
"""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.gait.events import (
    FOOT_OFF, FOOT_STRIKE, match_events, normalise_event_labels, plate_events, velocity_events, zeni_events,
)
from gaittool.gait.parameters import analyse_gait
from gaittool.io.trial import Event
from gaittool.data import GroundReactions

read = pytest.importorskip("gaittool.io.read")
FUKUCHI = ("fukuchi-wbds", "WBDS01walkT01.c3d")
QUALISYS = ("WithForceData__processed__Gait_CGM2_1.c3d", "ClinicalGaitExample__processed__Gait_CGM2_2.c3d",
            "WithNewPafFields__processed__Gait_CGM2_3.c3d")


def _fukuchi_grf(trial, path) -> GroundReactions:
    """The Fukuchi treadmill plates' vertical loads as GroundReactions, straight from ezc3d (test-only).

    ezc3d computes the type-4 plates' lab-frame force (with the CAL_MATRIX); it is rotated into
    the trial's canonical frame and brought to the marker times by a centred (1/4, 1/2, 1/4)
    average of the 300 Hz samples, unfiltered, so that the events are found on the signal the
    file's own force-plate events (LON/LOFF, RON/ROFF) were found on. On the dual-belt treadmill
    each belt carries one foot: the belt whose centre is nearer the left heel is the left one.
    The forces are not re-zeroed: FORCE_PLATFORM:ZERO is [0, 0], the right belt reads about
    -33 N unloaded, and the stored events agree with the un-zeroed forces.
    """
    import ezc3d

    c = ezc3d.c3d(str(path), extract_forceplat_data=True)
    T = trial.n_frames
    plates = c["data"]["platform"]
    force = np.zeros((T, len(plates), 3))
    centre_y = []
    for p, pl in enumerate(plates):
        f = (trial.rotation @ np.asarray(pl["force"])).T          # (Ta, 3) N, canonical frame
        k = f.shape[0] // T
        pad = np.concatenate([f[:1], f, f[-1:]])               # centred triangular average: no lag, less aliasing
        i = np.arange(T) * k + 1
        force[:, p] = 0.5 * pad[i] + 0.25 * (pad[i - 1] + pad[i + 1])
        centre_y.append((trial.rotation @ np.mean(pl["corners"], axis=1))[1] / 1000.0)
    left_y = np.nanmean(trial.markers["LHEE"][:, 1])
    left_plate = int(np.argmin(np.abs(np.array(centre_y) - left_y)))
    assign = np.full((T, len(plates)), -1, np.int8)
    for p in range(len(plates)):
        assign[force[:, p, 2] > 20.0, p] = 1 if p == left_plate else 0
    return GroundReactions(force=force, cop=np.full((T, len(plates), 3), np.nan),
                           free_moment=np.zeros((T, len(plates), 3)),
                           plate_names=tuple(f"FP{p + 1}" for p in range(len(plates))), foot_assignment=assign)


def _file_events(trial):
    return [e for e in normalise_event_labels(trial.events) if e.label in (FOOT_STRIKE, FOOT_OFF) and e.side]


def _offsets(reference, detected, rate, label):
    """(offsets in frames of the matched events of one kind, number of reference events of that kind)."""
    pairs = match_events(reference, detected, window_s=0.25)
    d = np.array([dt * rate for a, _, dt in pairs if a.label == label])
    return d, sum(e.label == label for e in reference)


def _summary(name, d, n):
    within = 100.0 * np.sum(np.abs(d) <= 2) / n
    print(f"{name}: {d.size}/{n} matched, median offset {np.median(d):+.1f} frames, {within:.0f} % within 2 frames")
    return within


@pytest.fixture(scope="module")
def fukuchi(shared_data):
    path = shared_data.joinpath(*FUKUCHI)
    if not path.exists():
        pytest.skip(f"{path} is absent")
    return read.read_trial(path), path


def test_fukuchi_stored_events(fukuchi):
    trial, _ = fukuchi
    ref = _file_events(trial)
    # SOURCES.md: 133 events, of which LHS 17, RHS 15, LTO 17, RTO 17 are strikes and offs
    assert len(trial.events) == 133
    assert sum(e.label == FOOT_STRIKE for e in ref) == 32 and sum(e.label == FOOT_OFF for e in ref) == 34


def test_fukuchi_zeni_against_stored_events(fukuchi):
    trial, _ = fukuchi
    ref = _file_events(trial)
    det = zeni_events(trial.markers, rate_hz=trial.rate)
    d_hs, n_hs = _offsets(ref, det, trial.rate, FOOT_STRIKE)
    d_to, n_to = _offsets(ref, det, trial.rate, FOOT_OFF)
    _summary("Fukuchi Zeni heel strike", d_hs, n_hs)
    _summary("Fukuchi Zeni toe off", d_to, n_to)
    # every stored event found; Zeni at 0.49 m/s: strikes early and offs late by a few frames at 150 Hz
    assert d_hs.size == n_hs and d_to.size == n_to
    assert -9.0 < np.median(d_hs) < -2.0
    assert 2.0 < np.median(d_to) < 9.0


def test_fukuchi_plates_against_stored_events(fukuchi):
    trial, path = fukuchi
    grf = _fukuchi_grf(trial, path)
    plate = plate_events(grf, rate_hz=trial.rate)
    # LON/RON and LOFF/ROFF are the file's force-plate contact events (Visual3D)
    onoff = [Event(FOOT_STRIKE if e.label.endswith("ON") else FOOT_OFF, e.side, e.time, "file")
             for e in trial.events if e.label in ("LON", "RON", "LOFF", "ROFF")]
    assert len(onoff) == 67
    for side in ("L", "R"):
        ref_s = [e for e in onoff if e.side == side]
        for label, kind in ((FOOT_STRIKE, "contact on"), (FOOT_OFF, "contact off")):
            d, n = _offsets(ref_s, plate, trial.rate, label)
            within = _summary(f"Fukuchi plate {side} {kind} vs stored {side}ON/OFF", d, n)
            # all but a contact cut by the trial's start or end; every one within 2 frames
            assert d.size >= n - 1 and within >= 100.0 * (n - 1) / n and abs(np.median(d)) <= 1.5
    ref = _file_events(trial)
    within = {}
    for side in ("L", "R"):
        ref_s = [e for e in ref if e.side == side]
        for label, kind in ((FOOT_STRIKE, "heel strike"), (FOOT_OFF, "toe off")):
            d, n = _offsets(ref_s, plate, trial.rate, label)
            within[side, label] = _summary(f"Fukuchi plate {side} {kind} vs stored {side}HS/TO", d, n)
    # 8 of the 15 stored right heel strikes lie 8-9 frames before RON (not a plate event; see docs/gait.md)
    assert within["L", FOOT_STRIKE] >= 90 and within["R", FOOT_STRIKE] >= 30
    vel = velocity_events(trial.markers, rate_hz=trial.rate, calibrate_from=plate)
    d_hs, n_hs = _offsets(ref, vel, trial.rate, FOOT_STRIKE)
    d_to, n_to = _offsets(ref, vel, trial.rate, FOOT_OFF)
    _summary("Fukuchi calibrated foot velocity heel strike", d_hs, n_hs)
    _summary("Fukuchi calibrated foot velocity toe off", d_to, n_to)
    assert d_hs.size == n_hs and d_to.size == n_to
    assert abs(np.median(d_hs)) <= 3.0 and abs(np.median(d_to)) <= 3.0


def test_fukuchi_own_plate_events_against_stored_on_off(fukuchi):
    # gaittool's own plate processing (type-4 CAL_MATRIX, assignment by belt), not ezc3d's forces:
    # the left belt's force carries an alternating +-20 N component at the analog Nyquist rate
    # (150 Hz), which sampling every 2nd sample aliased into a 2-3 frames early LOFF (53 % within
    # 2 frames) until the force was averaged over a marker period before event timing
    from gaittool.dynamics.forceplates import ground_reactions

    trial, _ = fukuchi
    grf = ground_reactions(trial, assign_by_belt=True)
    plate = plate_events(grf, rate_hz=trial.rate)
    for name in ("LON", "LOFF", "RON", "ROFF"):
        ref = [Event(FOOT_STRIKE if name.endswith("ON") else FOOT_OFF, name[0], e.time, "file")
               for e in trial.events if e.label == name]
        d, n = _offsets(ref, plate, trial.rate, ref[0].label)
        within = _summary(f"Fukuchi gaittool plate events vs stored {name}", d, n)
        assert within >= 90.0 and np.all(np.abs(d) <= 2.0)


def test_fukuchi_walking_speed_matches_the_belt(fukuchi):
    trial, _ = fukuchi
    gait = analyse_gait(trial)
    speed = gait.parameters["walking_speed"][""][0]
    print(f"Fukuchi walking speed {speed:.3f} m/s (belt 0.49 m/s); notes: {gait.notes}")
    assert speed == pytest.approx(0.49, abs=0.015)
    assert any("belt speed estimated" in n for n in gait.notes)
    # 30 s at ~0.56 strides/s: about 16 strides per side
    assert 14 <= gait.parameters["stride_time"]["R"][2] <= 17


@pytest.mark.parametrize("name", QUALISYS)
def test_qualisys_zeni_against_pycgm2_events(shared_data, name):
    path = shared_data / "qualisys-cgm2" / name
    if not path.exists():
        pytest.skip(f"{path} is absent")
    trial = read.read_trial(path)
    ref = _file_events(trial)
    det = zeni_events(trial.markers, rate_hz=trial.rate)
    d_hs, n_hs = _offsets(ref, det, trial.rate, FOOT_STRIKE)
    d_to, n_to = _offsets(ref, det, trial.rate, FOOT_OFF)
    w_hs = _summary(f"{name} Zeni heel strike", d_hs, n_hs)
    _summary(f"{name} Zeni toe off", d_to, n_to)
    assert d_hs.size == n_hs and d_to.size == n_to
    assert w_hs == 100.0                   # heel strikes within 2 frames of pyCGM2's
    assert np.all(np.abs(d_to) <= 5.0)     # toe offs within 5 frames (pyCGM2 uses another toe marker)
    gait = analyse_gait(trial, use_file_events=True)
    assert {e.method for e in gait.events} == {"file"}
    # overground walking of a healthy adult: 1.1-1.4 m/s
    assert 1.1 < gait.parameters["walking_speed"][""][0] < 1.4
