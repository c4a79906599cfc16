"""Force-plate processing on synthetic plates with known loads (types 0, 2, 3, 4)."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.dynamics.forceplates import foot_wrenches, ground_reactions
from gaittool.io.plates import centre_of_pressure, lab_wrench, plate_axes, plate_wrench
from gaittool.errors import GaitWarning, InputError
from gaittool.io.trial import ForcePlate, Trial
from gaittool.signal.butterworth import butter_lowpass


def _rot_z(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def _corners(centre, half_x, half_y, yaw_deg=0.0):
    """Lab corners in C3D order (+x+y, -x+y, -x-y, +x-y of the plate) for a plate with z down:
    plate x along lab Y rotated by yaw, plate y along lab X (as the Qualisys/Vicon plates here)."""
    R = _rot_z(yaw_deg)
    px = R @ np.array([0.0, 1.0, 0.0])        # plate x in the lab
    py = R @ np.array([1.0, 0.0, 0.0])        # plate y in the lab (z = x × y = -Z: down)
    c = np.asarray(centre, float)
    return np.array([c + half_x * px + half_y * py, c - half_x * px + half_y * py,
                     c - half_x * px - half_y * py, c + half_x * px - half_y * py])


def _channels_for(F_body, cop, free_z, corners, surf_offset):
    """Plate-axis force and moment about the transducer origin for a known load on the body:
    force F_body (lab) applied at cop (on the surface) with free moment free_z about the vertical.
    The channels are the load on the body in plate axes (the convention of the C3D files here)."""
    R = plate_axes(corners)
    centre = corners.mean(axis=0)
    origin_lab = centre - R @ surf_offset          # transducer origin: surface centre - offset
    n_up = -R[:, 2]
    M_origin = np.cross(cop - origin_lab, F_body) + free_z[:, None] * n_up
    return F_body @ R, M_origin @ R               # rows: R^T v


def _known_load(n=50, seed=0):
    rng = np.random.default_rng(seed)
    F = np.column_stack([rng.uniform(-80, 80, n), rng.uniform(-50, 50, n), rng.uniform(100, 900, n)])
    return F, rng


def test_plate_axes_point_down_for_c3d_corner_order():
    c = _corners([1.0, 0.5, 0.0], 0.2, 0.3, yaw_deg=17.0)
    R = plate_axes(c)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-12)


@pytest.mark.parametrize("ptype", [2, 3, 4])
def test_known_loads_give_the_force_cop_and_free_moment(ptype):
    F_body, rng = _known_load()
    corners = _corners([0.8, -0.2, 0.195], 0.2, 0.3, yaw_deg=23.0)      # a raised step plate
    R = plate_axes(corners)
    centre = corners.mean(axis=0)
    # COPs on the surface, inside the plate; free moments of a few N·m
    local = np.column_stack([rng.uniform(-0.18, 0.18, len(F_body)), rng.uniform(-0.28, 0.28, len(F_body)),
                             np.zeros(len(F_body))])
    cop = centre + local @ R.T
    free_z = rng.uniform(-5, 5, len(F_body))
    if ptype == 3:
        a, b, az0 = 0.12, 0.2, -0.063
        origin = np.array([a, b, az0])
        offset = np.array([0.0, 0.0, az0])
    else:
        origin = np.array([0.004, -0.003, -0.041])
        offset = origin
    Fp, Mp = _channels_for(F_body, cop, free_z, corners, offset)
    if ptype == 2:
        channels = np.column_stack([Fp, Mp * 1000.0])                  # moments stored in N·mm
        plate = ForcePlate(type=2, corners=corners, origin=origin, channels=channels, analog_rate=1000.0,
                           units=("N", "N", "N", "Nmm", "Nmm", "Nmm"))
    elif ptype == 4:
        C = rng.normal(size=(6, 6)) * 50 + np.diag([500, 500, 1000, 800, 250, 400.0])
        channels = np.linalg.solve(C, np.column_stack([Fp, Mp]).T).T   # volts: cal @ v = [F; M]
        plate = ForcePlate(type=4, corners=corners, origin=origin, channels=channels, analog_rate=1000.0,
                           cal_matrix=C, units=("V",) * 6)
    else:
        # eight Kistler channels reproducing F and M about the sensor-plane centre
        A = np.array([[1, 1, 0, 0, 0, 0, 0, 0], [0, 0, 1, 1, 0, 0, 0, 0], [0, 0, 0, 0, 1, 1, 1, 1],
                      [0, 0, 0, 0, b, b, -b, -b], [0, 0, 0, 0, -a, a, a, -a], [-b, b, a, -a, 0, 0, 0, 0]])
        channels = np.linalg.lstsq(A, np.column_stack([Fp, Mp]).T, rcond=None)[0].T
        plate = ForcePlate(type=3, corners=corners, origin=origin, channels=channels, analog_rate=1000.0,
                           units=("N",) * 8)
    Fw, Mw = plate_wrench(plate)
    np.testing.assert_allclose(Fw, Fp, atol=1e-9)
    np.testing.assert_allclose(Mw, Mp, atol=1e-9)
    F_lab, M_c, c, n = lab_wrench(plate)
    np.testing.assert_allclose(F_lab, F_body, atol=1e-9)
    np.testing.assert_allclose(c, centre, atol=1e-12)
    got_cop, got_free = centre_of_pressure(F_lab, M_c, c, n)
    np.testing.assert_allclose(got_cop, cop, atol=1e-9)
    np.testing.assert_allclose(got_free, free_z[:, None] * np.array([0, 0, 1.0]), atol=1e-9)
    assert np.all(np.abs(got_cop[:, 2] - 0.195) < 1e-9)        # on the raised surface


def test_reaction_sign_vertical_force_on_the_body_is_up():
    # a 700 N body standing still: the channels (load on the body, plate z down) read Fz = -700 N,
    # as the stance frames of the Qualisys, Cortex and Vicon files do
    corners = _corners([0.5, 0.2, 0.0], 0.2, 0.3)
    ch = np.tile([0.0, 0.0, -700.0, 0.0, 0.0, 0.0], (20, 1))
    plate = ForcePlate(type=2, corners=corners, origin=np.zeros(3), channels=ch, analog_rate=1000.0,
                       units=("N", "N", "N", "N.m", "N.m", "N.m"))
    F, M, c, n = lab_wrench(plate)
    np.testing.assert_allclose(F, np.tile([0, 0, 700.0], (20, 1)), atol=1e-9)
    np.testing.assert_allclose(n, [0, 0, 1.0], atol=1e-12)
    cop, _ = centre_of_pressure(F, M, c, n)
    np.testing.assert_allclose(cop, np.tile(c, (20, 1)), atol=1e-12)


def test_baseline_removal_from_the_zero_range():
    corners = _corners([0.5, 0.2, 0.0], 0.2, 0.3)
    ch = np.zeros((1000, 6))
    ch[300:700, 2] = -600.0
    offset = np.array([3.0, -2.0, 7.5, 0.4, -0.3, 0.1])
    raw = ch + offset
    plate = ForcePlate(type=2, corners=corners, origin=np.zeros(3), channels=raw, analog_rate=1000.0,
                       zero=(1, 10), units=("N", "N", "N", "N.m", "N.m", "N.m"))
    F, M = plate_wrench(plate, point_rate=100.0)            # marker frames 1-10 = samples 0-99
    np.testing.assert_allclose(F, ch[:, :3], atol=1e-9)
    np.testing.assert_allclose(M, ch[:, 3:], atol=1e-9)
    rng = np.random.default_rng(3)
    noisy = raw + rng.normal(0.0, 2.0, raw.shape)
    with pytest.warns(GaitWarning, match="unloaded offset of [78] N; removed the baseline measured over 0.6 s"):
        F0, _ = plate_wrench(ForcePlate(type=2, corners=corners, origin=np.zeros(3), channels=noisy,
                                        analog_rate=1000.0, zero=(0, 0)), point_rate=100.0)
    np.testing.assert_allclose(F0.mean(axis=0) - ch[:, :3].mean(axis=0), 0.0, atol=0.2)  # (0, 0): the unloaded level
    small = ch + 0.5 * offset                               # under 5 N: left alone
    F2, _ = plate_wrench(ForcePlate(type=2, corners=corners, origin=np.zeros(3), channels=small,
                                    analog_rate=1000.0, zero=(0, 0)), point_rate=100.0)
    np.testing.assert_allclose(F2, small[:, :3])
    standing = ch + np.array([0.0, 0.0, -300.0, 0.0, 0.0, 0.0])   # loaded throughout: left alone
    F3, _ = plate_wrench(ForcePlate(type=2, corners=corners, origin=np.zeros(3), channels=standing,
                                    analog_rate=1000.0, zero=(0, 0)), point_rate=100.0)
    np.testing.assert_allclose(F3, standing[:, :3])
    loaded = ForcePlate(type=2, corners=corners, origin=np.zeros(3), channels=raw, analog_rate=1000.0,
                        zero=(31, 40))                        # subject on the plate: refused
    with pytest.warns(GaitWarning, match="not quiet"):
        F1, _ = plate_wrench(loaded, point_rate=100.0)
    np.testing.assert_allclose(F1, raw[:, :3])


def test_unknown_plate_type_is_refused():
    plate = ForcePlate(type=5, corners=_corners([0, 0, 0], 0.2, 0.3), origin=np.zeros(3),
                       channels=np.zeros((10, 8)), analog_rate=1000.0, name="FP2")
    with pytest.raises(InputError, match="FP2 is of type 5"):
        plate_wrench(plate)


def test_type_0_passes_through():
    n = 30
    F = np.tile([10.0, -5.0, 650.0], (n, 1))
    cop = np.tile([1.2, 0.3, 0.0], (n, 1))
    free = np.tile([0.0, 0.0, 2.5], (n, 1))
    plate = ForcePlate(type=0, corners=np.zeros((4, 3)), origin=np.zeros(3), channels=np.zeros((n, 0)),
                       analog_rate=100.0, lab_forces={"force": F, "cop": cop, "free_moment": free})
    Fw, Mw = plate_wrench(plate)
    np.testing.assert_allclose(Fw, F)
    np.testing.assert_allclose(Mw, np.cross(cop, F) + free)
    Fl, Mc, c, nrm = lab_wrench(plate)
    got_cop, got_free = centre_of_pressure(Fl, Mc, c, nrm)
    np.testing.assert_allclose(got_cop, cop, atol=1e-12)
    np.testing.assert_allclose(got_free, free, atol=1e-12)


# ------------------------------------------------------------------ whole-trial processing
FS, FA, T = 100.0, 1000.0, 200
PLATE1 = _corners([0.3, 0.0, 0.0], 0.2, 0.3)      # x in [0, 0.6], y in [-0.2, 0.2]
PLATE2 = _corners([0.9, 0.0, 0.0], 0.2, 0.3)      # x in [0.6, 1.2]


def _foot(heel_xy, frames, yaw=0.0, lift=None):
    """(T, 3, 3) heel, MT2, MT5 points of a flat foot placed at heel_xy during ``frames``; elsewhere
    the foot is in swing 0.3 m up and 0.5 m away."""
    pts = np.empty((T, 3, 3))
    local = np.array([[0.0, 0.0, 0.05], [0.19, 0.0, 0.03], [0.16, -0.04, 0.03]])
    R = _rot_z(yaw)
    placed = np.asarray([heel_xy[0], heel_xy[1], 0.0]) + local @ R.T
    pts[:] = placed + np.array([0.5, 0.0, 0.3])
    pts[frames] = placed
    return pts


def _contact(frames_a, frames_b, heel_xy, peak=700.0):
    """Analog load of one flat-foot stance: half-sine vertical force, COP from heel to MT2."""
    ta = np.arange(int(T * FA / FS)) / FA
    t0, t1 = frames_a / FS, frames_b / FS
    s = np.clip((ta - t0) / (t1 - t0), 0, 1)
    on = (ta >= t0) & (ta <= t1)
    F = np.zeros((len(ta), 3))
    F[:, 2] = np.where(on, peak * np.sin(np.pi * s), 0.0)
    F[:, 0] = np.where(on, -0.15 * F[:, 2] * np.cos(np.pi * s), 0.0)
    cop = np.column_stack([heel_xy[0] + 0.03 + 0.16 * s, np.full(len(ta), heel_xy[1] - 0.01), np.zeros(len(ta))])
    return F, cop


def _plate_from_loads(corners, F, cop, name):
    Fp, Mp = _channels_for(F, cop, np.zeros(len(F)), corners, np.zeros(3))
    return ForcePlate(type=2, corners=corners, origin=np.zeros(3), channels=np.column_stack([Fp, Mp]),
                      analog_rate=FA, units=("N", "N", "N", "N.m", "N.m", "N.m"), name=name)


def _trial(plates, feet):
    markers = {f"{s}{m}": feet[s][:, i] for s in "RL" for i, m in enumerate(("HEE", "MT2", "MT5"))}
    return Trial(markers=markers, rate=FS, analog_rate=FA, force_plates=tuple(plates))


def _feet_points(trial):
    return {s: trial.marker_array([f"{s}HEE", f"{s}MT2", f"{s}MT5"]) for s in "RL"}


def test_two_clean_contacts_are_assigned_and_filtered_like_the_kinematics():
    fr, fl = np.arange(20, 90), np.arange(70, 140)
    Fr, cr = _contact(20, 90, (0.2, -0.05))
    Fl, cl = _contact(70, 140, (0.75, 0.08))
    tr = _trial([_plate_from_loads(PLATE1, Fr, cr, "FP1"), _plate_from_loads(PLATE2, Fl, cl, "FP2")],
                {"R": _foot((0.2, -0.05), fr), "L": _foot((0.75, 0.08), fl)})
    g = ground_reactions(tr, foot_points=_feet_points(tr))
    assert g.invalid_contacts == ()
    assert set(np.unique(g.foot_assignment[:, 0])) == {-1, 0} and set(np.unique(g.foot_assignment[:, 1])) == {-1, 1}
    assert (g.foot_assignment[30:80, 0] == 0).all() and (g.foot_assignment[80:130, 1] == 1).all()
    # the filtered force equals the raw load through the same 6 Hz filter, sampled at the frames
    ref, _, _ = butter_lowpass(Fr, cutoff_hz=6.0, rate_hz=FA)
    loaded = g.force[:, 0, 2] > 0
    np.testing.assert_allclose(g.force[loaded, 0], ref[::10][loaded], atol=0.5)
    assert g.force[:, 0, 2].max() == pytest.approx(700.0, rel=0.01)   # a 0.7 s half-sine passes 6 Hz
    # the COP lies on the plate, within the foot's heel-to-MT2 path, where it is defined
    c = g.cop[:, 0]
    ok = np.isfinite(c).all(axis=1)
    core = ok & (g.force[:, 0, 2] > 100)
    assert np.all((c[core, 0] > 0.2) & (c[core, 0] < 0.42)) and np.allclose(c[core, 1], -0.06, atol=1e-3)
    assert np.isnan(g.cop[:15, 0]).all() and (g.force[:15, 0] == 0).all()
    # foot wrenches: force and moment about the lab origin of each foot
    loads, valid = foot_wrenches(g)
    np.testing.assert_allclose(loads["R"][:, :3], g.force[:, 0], atol=1e-12)
    M_expect = np.cross(np.nan_to_num(g.cop[:, 0]), g.force[:, 0]) + g.free_moment[:, 0]
    np.testing.assert_allclose(loads["R"][:, 3:], M_expect, atol=1e-9)
    assert valid["R"].all() and valid["L"].all()


def test_a_shared_plate_is_given_to_neither_foot_while_both_stand_on_it():
    fr, fl = np.arange(20, 90), np.arange(70, 140)
    Fr, cr = _contact(20, 90, (0.05, -0.08))
    Fl, cl = _contact(70, 140, (0.3, 0.08))                  # the left foot lands on the same plate
    F = Fr + Fl
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = (cr * Fr[:, 2:3] + cl * Fl[:, 2:3]) / np.where(F[:, 2:3] > 0, F[:, 2:3], 1.0)
    tr = _trial([_plate_from_loads(PLATE1, F, cop, "FP1")],
                {"R": _foot((0.05, -0.08), fr), "L": _foot((0.3, 0.08), fl)})
    g = ground_reactions(tr, foot_points=_feet_points(tr))
    reasons = {(side, reason) for _, side, _, _, reason in g.invalid_contacts}
    assert reasons == {("R", "two feet on plate"), ("L", "two feet on plate")}
    # frame by frame: the right foot alone (20-69), both (70-89: the feet's own contacts), the left alone
    shared = [(a, b) for _, _, a, b, _ in g.invalid_contacts]
    assert all(abs(a - 70) <= 2 and abs(b - 89) <= 2 for a, b in shared)
    assert (g.foot_assignment[22:68, 0] == 0).all() and (g.foot_assignment[92:138, 0] == 1).all()
    assert (g.foot_assignment[72:88, 0] == -1).all()
    loads, valid = foot_wrenches(g)
    assert not valid["R"][72:88].any() and not valid["L"][72:88].any()
    assert valid["R"][:68].all() and valid["L"][92:].all()
    assert (loads["R"][72:88] == 0).all() and (loads["L"][72:88] == 0).all()
    np.testing.assert_allclose(loads["R"][30:60, :3], g.force[30:60, 0])


def test_foot_beyond_the_plate_edge_is_invalid_for_that_foot():
    fr = np.arange(20, 90)
    heel = (0.45, -0.05)                                     # MT2 at x = 0.64, 4 cm beyond x = 0.6
    Fr, cr = _contact(20, 90, heel)
    cr[:, 0] = np.minimum(cr[:, 0], 0.58)                     # the plate only sees the on-plate part
    tr = _trial([_plate_from_loads(PLATE1, Fr, cr, "FP1")], {"R": _foot(heel, fr), "L": _foot((2.0, 0.5), [])})
    g = ground_reactions(tr, foot_points=_feet_points(tr))
    assert [(p, s, r) for p, s, _, _, r in g.invalid_contacts] == [(0, "R", "foot off plate edge")]
    assert (g.foot_assignment[30:80, 0] == 0).all()
    _, valid = foot_wrenches(g)
    assert not valid["R"][30:80].any() and valid["L"].all()


def test_assign_by_belt_and_unassigned_contacts():
    Fr, cr = _contact(20, 90, (0.2, -0.1))
    Fl, cl = _contact(60, 130, (0.8, 0.1))
    left = _corners([0.6, 0.25, 0.0], 0.2, 0.6)
    right = _corners([0.6, -0.25, 0.0], 0.2, 0.6)
    cr[:, 1] -= 0.15
    cl[:, 1] += 0.15
    plates = [_plate_from_loads(right, Fr, cr, "FP1"), _plate_from_loads(left, Fl, cl, "FP2")]
    tr = _trial(plates, {"R": _foot((0.2, -0.25), np.arange(20, 90)), "L": _foot((0.8, 0.25), np.arange(60, 130))})
    g = ground_reactions(tr, assign_by_belt=True)
    assert (g.foot_assignment[30:80, 0] == 0).all() and (g.foot_assignment[70:120, 1] == 1).all()
    assert g.invalid_contacts == ()
    g2 = ground_reactions(tr)                                 # no foot points, no belts: unassigned
    assert (g2.foot_assignment == -1).all()
    assert {r for *_, r in g2.invalid_contacts} == {"no foot markers to assign the contact"}
    _, valid = foot_wrenches(g2)
    assert not valid["R"][30:80].any() and not valid["L"][70:120].any()


def test_a_lightly_loaded_second_foot_is_found_and_a_swing_foot_is_not():
    fr = np.arange(20, 90)
    Fr, cr = _contact(20, 90, (0.05, -0.08))
    # left foot standing on the same plate with a light load (COP moves < 3 cm)
    Fl, cl = _contact(40, 70, (0.3, 0.08), peak=60.0)
    F = Fr + Fl
    cop = (cr * Fr[:, 2:3] + cl * Fl[:, 2:3]) / np.where(F[:, 2:3] > 0, F[:, 2:3], 1.0)
    left = _foot((0.3, 0.08), np.arange(40, 70))
    tr = _trial([_plate_from_loads(PLATE1, F, cop, "FP1")], {"R": _foot((0.05, -0.08), fr), "L": left})
    g = ground_reactions(tr, foot_points=_feet_points(tr))
    assert {(s, r) for _, s, _, _, r in g.invalid_contacts} == {("R", "two feet on plate"), ("L", "two feet on plate")}
    # the same plate load with the left foot swinging over the plate (3 m/s, 2-5 cm above it)
    swing = _foot((2.0, 0.08), [])
    k = np.arange(40, 60)
    swing[k] = np.array([[0.0, 0.08, 0.05], [0.19, 0.08, 0.02], [0.16, 0.04, 0.02]]) + \
        np.column_stack([0.03 * (k - 40), np.zeros(len(k)), np.zeros(len(k))])[:, None, :]
    tr2 = _trial([_plate_from_loads(PLATE1, Fr, cr, "FP1")], {"R": _foot((0.05, -0.08), fr), "L": swing})
    g2 = ground_reactions(tr2, foot_points=_feet_points(tr2))
    assert g2.invalid_contacts == ()
    assert (g2.foot_assignment[30:80, 0] == 0).all()
