"""Force plates of real C3D files: peaks from SOURCES.md, COP against ezc3d, feet on the plates."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.dynamics.assignment import _hull_distance, _outline, _outside_distance
from gaittool.dynamics.forceplates import foot_wrenches, ground_reactions
from gaittool.io.plates import centre_of_pressure, lab_wrench
from tests.conftest import shared_file

ezc3d = pytest.importorskip("ezc3d")
read_trial = pytest.importorskip("gaittool.io.read").read_trial

FOOT = {"R": ("RHEE", "RMT2", "RMT5", "R.MT1"), "L": ("LHEE", "LMT2", "LMT5", "L.MT1")}

# (file, plate type, max |F| per plate in N as SOURCES.md lists them, side of each plate's contact)
CASES = [
    (("qualisys-cgm2", "ClinicalGaitExample__Gait_CGM2_1.c3d"), 2, (689.0, 661.0), ("R", "L")),
    (("qualisys-cgm2", "GaitWithFunctionalKnee__Gait_FB_CGM2_2.c3d"), 3, (898.0, 882.0), ("R", "L")),
    (("fukuchi-wbds", "WBDS01walkT01.c3d"), 4, (754.0, 751.0), ("L", "R")),
]


def _feet(trial):
    return {s: trial.marker_array([m for m in names if m in trial.markers]) for s, names in FOOT.items()}


@pytest.mark.parametrize("parts, ptype, peaks, sides", CASES, ids=["amti-type2", "kistler-type3", "bertec-type4"])
def test_real_plates_peaks_cop_and_feet(parts, ptype, peaks, sides):
    path = shared_file(*parts)
    trial = read_trial(path)
    assert [p.type for p in trial.force_plates] == [ptype, ptype]
    ez = ezc3d.c3d(str(path), extract_forceplat_data=True)["data"]["platform"]
    feet = _feet(trial)
    g = ground_reactions(trial, foot_points=feet)
    for p, plate in enumerate(trial.force_plates):
        F, M, centre, normal = lab_wrench(plate, point_rate=trial.rate)
        # raw peak as in SOURCES.md (ezc3d 1.7.2), and the force on the body points up in stance
        assert np.linalg.norm(F, axis=1).max() == pytest.approx(peaks[p], abs=1.5)
        vertical = F @ normal
        assert vertical.max() > 0.95 * peaks[p] and vertical.min() > -60.0
        # force and moment about the surface centre against ezc3d's independent implementation
        # (file frame, N and N·mm)
        with np.errstate(invalid="ignore"):
            ez_F = (trial.rotation @ np.asarray(ez[p]["force"])).T
            ez_M = (trial.rotation @ (np.asarray(ez[p]["moment"]) / 1000.0)).T
            ez_cop = (trial.rotation @ (np.asarray(ez[p]["center_of_pressure"]) / 1000.0)).T
        np.testing.assert_allclose(F, ez_F, atol=1e-6)
        np.testing.assert_allclose(M, ez_M, atol=1e-6)
        # COP where the load is high. For the Kistler plates ezc3d also applies
        # FORCE_PLATFORM:FPCOPPOLY (Kistler's COP correction polynomials, up to ~1 cm here), which a
        # ForcePlate does not carry; the identical force and moment above check the type-3 equations.
        cop, _ = centre_of_pressure(F, M, centre, normal, threshold_n=200.0)
        ok = np.isfinite(cop).all(axis=1)
        assert ok.sum() > 100
        if ptype != 3:
            assert np.max(np.abs(cop[ok] - ez_cop[ok])) < 1e-6
        # filtered peak: a little below the raw peak (6 Hz zero-lag), within 5 %
        fpk = g.force[:, p] @ normal
        assert 0.95 * vertical.max() < fpk.max() <= vertical.max()
        # the COP lies on the plate and under the assigned foot in the core of each contact
        core = fpk > 0.2 * fpk.max()
        poly = _outline(plate)
        firm = fpk > 0.5 * fpk.max()      # the Fukuchi right foot walks on the belt's inner edge
        assert np.all(_outside_distance(poly, g.cop[firm, p, :2]) < 0.005)
        code = g.foot_assignment[core, p]
        assert set(np.unique(code)) == {("R", "L").index(sides[p])}
        d = _hull_distance(g.cop[core, p, :2], feet[sides[p]][core][:, :, :2])
        assert np.nanmedian(d) < 0.03
    assert g.invalid_contacts == ()
    loads, valid = foot_wrenches(g)
    for s in "RL":
        assert valid[s].all()
        assert loads[s][:, 2].max() > 500.0


def test_treadmill_assignment_by_belt_agrees_with_the_markers():
    trial = read_trial(shared_file("fukuchi-wbds", "WBDS01walkT01.c3d"))
    feet = _feet(trial)
    by_cop = ground_reactions(trial, foot_points=feet)
    by_belt = ground_reactions(trial, foot_points=feet, assign_by_belt=True)
    np.testing.assert_array_equal(by_cop.foot_assignment, by_belt.foot_assignment)
    # plate 1 is the left belt: one contact per force-based "ON" event of the file (Visual3D)
    n_contacts = [len(np.flatnonzero(np.diff((by_belt.foot_assignment[:, p] >= 0).astype(int)) == 1))
                  + int(by_belt.foot_assignment[0, p] >= 0) for p in range(2)]
    assert n_contacts[0] == pytest.approx(sum(e.label.upper() == "LON" for e in trial.events), abs=1)
    assert n_contacts[1] == pytest.approx(sum(e.label.upper() == "RON" for e in trial.events), abs=1)


def test_stair_plates_sit_at_their_step_heights():
    trial = read_trial(shared_file("cadop-pyCGM", "Movement_trial.c3d"))
    g = ground_reactions(trial)
    heights = [0.0, 0.1955, 0.3889, 0.5838]   # FORCE_PLATFORM:CORNERS z, SOURCES.md
    for p, h in enumerate(heights):
        z = g.cop[:, p, 2]
        assert np.nanmax(np.abs(z - h)) < 2e-3
        assert np.nanmax(g.force[:, p, 2]) > 1000.0          # SOURCES: 1110-1216 N raw peaks


def test_opensim_mot_forces_go_to_the_feet_of_the_external_loads_file():
    # subject01_walk1_grf.xml applies ground_force_* to calcn_r and 1_ground_force_* to calcn_l
    trc = shared_file("opensim", "opensim-models", "Pipelines", "Gait2392_Simbody", "subject01_walk1.trc")
    trial = read_trial(trc)
    feet = {s: trial.marker_array([f"{s}HEE", f"{s}MT2", f"{s}MT5"]) for s in "RL"}
    g = ground_reactions(trial, foot_points=feet)
    assert g.plate_names == ("ground", "1_ground")
    assert set(np.unique(g.foot_assignment[:, 0])) == {-1, 0}
    assert set(np.unique(g.foot_assignment[:, 1])) == {-1, 1}
    assert g.invalid_contacts == ()
    # type 0 passes through: the wrench is preserved, and where the file's torque is vertical
    # (a true free moment) its COP comes back; some rows carry horizontal torques (up to ~0.9 N·m),
    # where the COP of the wrench differs from the file's point of application
    lf = trial.force_plates[0].lab_forces
    F, M, centre, normal = lab_wrench(trial.force_plates[0])
    cop, free = centre_of_pressure(F, M, centre, normal, threshold_n=50.0)
    given, torque = np.asarray(lf["cop"]), np.asarray(lf["free_moment"])
    ok = np.isfinite(cop).all(axis=1)
    np.testing.assert_allclose(np.cross(cop[ok], F[ok]) + free[ok],
                               np.cross(given[ok], F[ok]) + torque[ok], atol=1e-9)
    vertical = ok & (np.abs(torque[:, :2]).max(axis=1) == 0)
    assert vertical.sum() > 100
    np.testing.assert_allclose(cop[vertical], given[vertical], atol=1e-9)


def test_dflow_treadmill_plate_is_the_right_foot():
    # rawdata.txt: right-leg markers and the right belt's plate FP2 (SOURCES.md)
    trial = read_trial(shared_file("csu-hmc-gaitanalysistoolkit", "rawdata.txt"))
    feet = {s: trial.marker_array([f"{s}HEE", f"{s}MT2", f"{s}MT5"]) for s in "RL"}
    g = ground_reactions(trial, foot_points=feet)
    assert set(np.unique(g.foot_assignment[:, 0])) == {-1, 0}
    assert g.invalid_contacts == ()
    assert 650.0 < g.force[:, 0, 2].max() < 760.0            # 67.2 kg subject: ~1.05 body weight


# trials with plates: (folder, file); the treadmill is assigned by belt, as the pipeline does
SWING_CASES = [("qualisys-cgm2", "ClinicalGaitExample__Gait_CGM2_1.c3d"),
               ("qualisys-cgm2", "ClinicalGaitExample__Gait_CGM2_2.c3d"),
               ("qualisys-cgm2", "GaitWithFunctionalKnee__Gait_FB_CGM2_2.c3d"),
               ("qualisys-cgm2", "WithForceData__processed__Gait_CGM2_1.c3d"),
               ("cadop-pyCGM", "Movement_trial.c3d"),
               ("fukuchi-wbds", "WBDS01walkT01.c3d")]


def _swing_frames(trial, side):
    """(T,) bool: the foot is in swing by its own events -- the file's, 3 frames inside each foot off
    and next strike; else the foot-velocity method's with its default thresholds (no plates involved),
    80 ms inside (at a toe-first landing on stairs the heel-speed strike is up to 9 frames late) --
    and by its height above the floor: its lowest marker more than 2 cm above its standing height
    (5th percentile) over the surface under it (the highest plate whose outline, widened by 10 cm for
    toes over a step's nosing, holds the marker; the floor elsewhere)."""
    from gaittool.gait.events import FOOT_OFF, FOOT_STRIKE, normalise_event_labels, velocity_events

    events = [e for e in normalise_event_labels(trial.events) if e.side == side]
    margin = 3
    if not any(e.label == FOOT_OFF for e in events) or not any(e.label == FOOT_STRIKE for e in events):
        events = [e for e in velocity_events(trial.markers, rate_hz=trial.rate) if e.side == side]
        margin = int(np.ceil(0.08 * trial.rate))
    hs = sorted(e.time for e in events if e.label == FOOT_STRIKE)
    by_events = np.zeros(trial.n_frames, bool)
    for t0 in sorted(e.time for e in events if e.label == FOOT_OFF):
        later = [t for t in hs if t > t0]
        if later:
            by_events[int(np.ceil(t0 * trial.rate)) + margin:int(np.floor(later[0] * trial.rate)) - margin + 1] = True
    pts = trial.marker_array([m for m in FOOT[side] if m in trial.markers])
    z = np.where(np.isfinite(pts[:, :, 2]), pts[:, :, 2], np.inf)
    lowest = pts[np.arange(len(pts)), np.argmin(z, axis=1)]
    floor = np.zeros(len(pts))
    for plate in trial.force_plates:
        poly = _outline(plate)
        if poly is not None:
            over = _outside_distance(poly, np.nan_to_num(lowest[:, :2], nan=1e9)) < 0.10
            floor = np.where(over, np.maximum(floor, np.mean(np.asarray(plate.corners)[:, 2])), floor)
    height = lowest[:, 2] - floor
    lifted = height > np.nanpercentile(height, 5) + 0.02
    return by_events & lifted


@pytest.mark.parametrize("parts", SWING_CASES, ids=[p[1].split("__")[-1].removesuffix(".c3d") for p in SWING_CASES])
def test_no_foot_in_swing_carries_ground_reaction(parts):
    from gaittool.gait.parameters import is_treadmill
    from gaittool.pipeline import _foot_points

    trial = read_trial(shared_file(*parts))
    treadmill = is_treadmill(trial.markers, rate_hz=trial.rate, belt_speeds=trial.belt_speeds)
    g = ground_reactions(trial, foot_points=None if treadmill else _foot_points(trial), assign_by_belt=treadmill)
    loads, _ = foot_wrenches(g)
    loaded = np.isfinite(g.cop).all(axis=2).any(axis=1)
    for s in "RL":
        swing = _swing_frames(trial, s)
        assert (swing & loaded).sum() >= 10                  # plates loaded (by the other foot) during this swing
        carried = np.linalg.norm(loads[s][swing, :3], axis=1)
        assert carried.max(initial=0.0) == 0.0, f"{s} foot carries up to {carried.max():.0f} N in swing"
