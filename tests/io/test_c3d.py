"""C3D writer/reader: round trip, plate conventions, bad files."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.io.plates import plate_axes, plate_loads
from gaittool.io.c3d import read_c3d, write_c3d
from gaittool.io.trial import Event, ForcePlate, Trial

# corners of a 0.6 x 0.4 m plate in C3D order, plate z pointing down (x_plate = +Y lab, y_plate = +X lab)
CORNERS = np.array([[0.6, 0.4, 0.0], [0.6, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.4, 0.0]])


def _trial(rng, T=40, ratio=10):
    markers = {n: rng.normal(scale=0.5, size=(T, 3)) + [0, 0, 1.0] for n in ("LASIS", "RASIS", "XTRA")}
    markers["XTRA"][[3, 7]] = np.nan
    ch2 = rng.normal(size=(T * ratio, 6))
    ch4 = rng.normal(size=(T * ratio, 6))
    cal = np.diag([500.0, 500.0, 1000.0, 800.0, 250.0, 400.0])
    fp2 = ForcePlate(type=2, corners=CORNERS, origin=np.array([0.0, 0.0, -0.041]), channels=ch2,
                     analog_rate=100.0 * ratio, units=("N", "N", "N", "N.m", "N.m", "N.m"), name="FP1")
    fp4 = ForcePlate(type=4, corners=CORNERS + [1.0, 0, 0], origin=np.array([0.01, 0.02, -0.015]), channels=ch4,
                     analog_rate=100.0 * ratio, cal_matrix=cal, units=("V",) * 6, name="FP2")
    return Trial(markers=markers, rate=100.0, analogs={"EMG": rng.normal(size=T * ratio)},
                 analog_rate=100.0 * ratio, force_plates=(fp2, fp4),
                 events=(Event("Foot Strike", "L", 0.12), Event("Foot Off", "R", 0.31)),
                 belt_speeds={"left": np.full(T, 1.25), "right": np.full(T, 1.20)},
                 subject={"mass": 71.5, "height": 1.77, "left_knee_width": 0.104, "right_ankle_width": 0.071,
                          "marker_diameter": 0.014, "name": "Jo"})


def test_round_trip_values(tmp_path):
    rng = np.random.default_rng(1)
    tr = _trial(rng)
    f = tmp_path / "t.c3d"
    write_c3d(f, tr)
    back = read_c3d(f)
    np.testing.assert_array_equal(back.rotation, np.eye(3))
    assert set(back.markers) == set(tr.markers)
    for k, v in tr.markers.items():
        np.testing.assert_array_equal(np.isnan(back.markers[k]), np.isnan(v))
        np.testing.assert_allclose(back.markers[k], v, atol=1e-6, equal_nan=True)  # float32 mm
    for a, b in zip(tr.force_plates, back.force_plates):
        assert b.type == a.type
        np.testing.assert_allclose(b.corners, a.corners, atol=1e-6)
        np.testing.assert_allclose(b.origin, a.origin, atol=1e-6)
        wa, wb = plate_loads(a), plate_loads(b)
        np.testing.assert_allclose(wb["force"], wa["force"], rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(wb["moment"], wa["moment"], rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(back.analogs["EMG"], tr.analogs["EMG"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(back.belt_speeds["left"], 1.25, rtol=1e-6)
    np.testing.assert_allclose(back.belt_speeds["right"], 1.20, rtol=1e-6)
    assert [(e.label, e.side) for e in back.events] == [("Foot Strike", "L"), ("Foot Off", "R")]
    np.testing.assert_allclose([e.time for e in back.events], [0.12, 0.31], atol=1e-6)
    for k in ("mass", "height", "left_knee_width", "right_ankle_width", "marker_diameter"):
        assert back.subject[k] == pytest.approx(tr.subject[k], rel=1e-6)
    assert back.subject["name"] == "Jo"


def test_type0_plate_written_as_type2_keeps_the_wrench(tmp_path):
    T, ratio = 20, 5
    F = np.tile([30.0, -10.0, 700.0], (T * ratio, 1))
    cop = np.tile([0.25, 0.1, 0.0], (T * ratio, 1))
    tz = np.tile([0.0, 0.0, 2.0], (T * ratio, 1))
    fp = ForcePlate(type=0, corners=CORNERS, origin=np.zeros(3), channels=np.hstack([F, cop, tz]),
                    analog_rate=500.0, lab_forces={"force": F, "cop": cop, "free_moment": tz})
    tr = Trial(markers={"LASIS": np.zeros((T, 3)) + 1.0}, rate=100.0, force_plates=(fp,))
    write_c3d(tmp_path / "z.c3d", tr)
    w = plate_loads(read_c3d(tmp_path / "z.c3d").force_plates[0])
    np.testing.assert_allclose(w["force"], F, atol=1e-3)
    np.testing.assert_allclose(w["cop"], cop, atol=1e-6)
    np.testing.assert_allclose(w["free_moment"], tz, atol=1e-4)


def test_plate_wrench_type2_analytic_cop():
    # a 700 N vertical load at plate coordinates (0.05, -0.1) on a plate whose axes are (+Y, +X, -Z) in the lab
    A = plate_axes(CORNERS)
    np.testing.assert_allclose(A, [[0, 1, 0], [1, 0, 0], [0, 0, -1]], atol=1e-12)
    Fp = np.array([0.0, 0.0, -700.0])          # GRF up = -z_plate
    r = np.array([0.05, -0.1, 0.0])
    Mp = np.cross(r, Fp)                       # moment about the surface centre (origin 0)
    plate = ForcePlate(type=2, corners=CORNERS, origin=np.zeros(3), channels=np.tile(np.r_[Fp, Mp], (3, 1)),
                       analog_rate=1000.0)
    w = plate_loads(plate)
    centre = CORNERS.mean(axis=0)
    np.testing.assert_allclose(w["force"][0], [0, 0, 700.0])
    np.testing.assert_allclose(w["cop"][0], centre + A @ r, atol=1e-12)
    np.testing.assert_allclose(w["free_moment"][0], 0.0, atol=1e-9)


def test_plate_wrench_type3_kistler_equations():
    # Kistler: Fz split over 4 sensors at (±a, ±b): equal loads put the COP at the centre
    ch = np.tile([0, 0, 0, 0, -200.0, -200.0, -200.0, -200.0], (2, 1))  # GRF up = -z_plate
    plate = ForcePlate(type=3, corners=CORNERS, origin=np.array([0.12, 0.2, 0.0]), channels=ch, analog_rate=500.0)
    w = plate_loads(plate)
    assert w["force"][0, 2] == pytest.approx(800.0)
    np.testing.assert_allclose(w["cop"][0, :2], CORNERS.mean(axis=0)[:2], atol=1e-12)


def test_missing_truncated_and_foreign_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        read_c3d(tmp_path / "nope.c3d")
    f = tmp_path / "text.c3d"
    f.write_text("this is not a c3d file\n" * 40)
    with pytest.raises(InputError, match="is not a C3D file"):
        read_c3d(f)
    good = tmp_path / "good.c3d"
    write_c3d(good, _trial(np.random.default_rng(2), T=200))
    data = good.read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="truncated"):
        read_c3d(cut)
    tiny = tmp_path / "tiny.c3d"
    tiny.write_bytes(data[:3000])
    with pytest.raises(InputError, match=r"truncated|corrupt"):
        read_c3d(tiny)


def test_analog_length_mismatch_is_refused(tmp_path):
    tr = Trial(markers={"A": np.zeros((10, 3))}, rate=100.0, analogs={"x": np.zeros(95)}, analog_rate=1000.0)
    with pytest.raises(InputError, match="analog channels"):
        write_c3d(tmp_path / "bad.c3d", tr)
    assert not (tmp_path / "bad.c3d").exists()


def test_kistler_cop_polynomial_applied_and_round_tripped(tmp_path):
    # 800 N at plate (x, y) = (0.1, 0) from sensor loads; a pure linear correction Δx = 0.1 x moves the COP to 0.09
    a, b = 0.12, 0.2
    fz = 800.0
    # plate moments My = -x Fz; with four sensors at (±a, ±b): My = a (F2 + F3 - F1 - F4) (Kistler sign convention)
    x = 0.1
    d = -x * -fz / a / 2.0  # split so that a*(F2+F3-F1-F4) = -x*Fz_plate with Fz_plate = -800
    loads = np.array([-200.0 - d / 2, -200.0 + d / 2, -200.0 + d / 2, -200.0 - d / 2])
    ch = np.tile(np.r_[0, 0, 0, 0, loads], (10, 1))
    poly = np.zeros(12)
    poly[5] = 0.1
    plate = ForcePlate(type=3, corners=CORNERS, origin=np.array([a, b, 0.0]), channels=ch, analog_rate=1000.0,
                         cop_poly=poly)
    A = plate_axes(CORNERS)
    plain = plate_loads(ForcePlate(type=3, corners=CORNERS, origin=np.array([a, b, 0.0]), channels=ch,
                                    analog_rate=1000.0))
    centre = CORNERS.mean(axis=0)
    np.testing.assert_allclose(A.T @ (plain["cop"][0] - centre), [x, 0, 0], atol=1e-12)
    w = plate_loads(plate)
    np.testing.assert_allclose(A.T @ (w["cop"][0] - centre), [0.9 * x, 0, 0], atol=1e-12)
    tr = Trial(markers={"LASIS": np.ones((10, 3))}, rate=1000.0, force_plates=(plate,))
    write_c3d(tmp_path / "k.c3d", tr)
    back = read_c3d(tmp_path / "k.c3d").force_plates[0]
    assert back.cop_poly is not None
    np.testing.assert_allclose(back.cop_poly, poly, rtol=1e-6)
    np.testing.assert_allclose(plate_loads(back)["cop"], w["cop"], atol=1e-6)


def _patch_param(data: bytearray, name: bytes, fmt: str, values) -> None:
    """Overwrite the values of a 1-D C3D parameter in place (Intel byte order; C3D parameter record layout:
    name length, group id, name, next-offset int16, type int8, ndims, dims, data)."""
    start = (data[0] - 1) * 512 + 4
    i = data.find(name, start)
    assert i > 0 and data[i - 2] == len(name)
    j = i + len(name) + 2
    ndims = data[j + 1]
    k = j + 2 + ndims
    struct_fmt = "<%d%s" % (len(values), fmt)
    import struct

    data[k:k + struct.calcsize(struct_fmt)] = struct.pack(struct_fmt, *values)


def test_analog_offset_and_gen_scale_are_applied(tmp_path):
    # stored raw values r; the reader must return (r - OFFSET) * SCALE * GEN_SCALE (C3D user guide, ANALOG group)
    T = 5
    tr = Trial(markers={"A": np.ones((T, 3))}, rate=100.0, analogs={"a1": np.full(T, 10.0), "a2": np.full(T, 20.0)},
               analog_rate=100.0)
    f = tmp_path / "o.c3d"
    write_c3d(f, tr)
    data = bytearray(f.read_bytes())
    _patch_param(data, b"OFFSET", "h", [3, 5])
    _patch_param(data, b"GEN_SCALE", "f", [0.5])
    g = tmp_path / "o2.c3d"
    g.write_bytes(bytes(data))
    back = read_c3d(g)
    np.testing.assert_allclose(back.analogs["a1"], (10.0 - 3) * 0.5)
    np.testing.assert_allclose(back.analogs["a2"], (20.0 - 5) * 0.5)


def test_written_y_up_file_is_detected_and_user_map_applies(tmp_path):
    # a standing subject written in a Y-up lab (file = canonical rotated), untagged: the reader must find Y up
    pose = {"LASI": [0.1, 0.12, 0.95], "RASI": [0.1, -0.12, 0.95], "LPSI": [-0.08, 0.05, 1.0],
            "RPSI": [-0.08, -0.05, 1.0], "LHEE": [-0.05, 0.1, 0.05], "RHEE": [-0.05, -0.1, 0.05],
            "KNEE_L": [0.02, 0.1, 0.5]}
    R = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # x_canon = R @ x_file for a Y-up file
    markers = {k: np.tile(R.T @ np.asarray(v), (6, 1)) for k, v in pose.items()}
    write_c3d(tmp_path / "y.c3d", Trial(markers=markers, rate=100.0), mark_canonical=False)
    t = read_c3d(tmp_path / "y.c3d", label_map={"KNEE_L": "LLEK"})
    np.testing.assert_allclose(t.rotation, R, atol=1e-12)
    np.testing.assert_allclose(t.markers["LASIS"][0], pose["LASI"], atol=1e-6)
    np.testing.assert_allclose(t.markers["LLEK"][0], pose["KNEE_L"], atol=1e-6)
    assert t.original_labels["LLEK"] == "KNEE_L"
    # overrides win over detection: declare the file Z-up, forward +X
    t2 = read_c3d(tmp_path / "y.c3d", vertical="z", forward="x")
    np.testing.assert_allclose(t2.rotation, np.eye(3))


def test_more_than_255_events_round_trip_in_continuation_parameters(tmp_path):
    # a C3D parameter array holds at most 255 entries (one byte per dimension): 600 events need
    # EVENT:LABELS, LABELS2, LABELS3 (and TIMES2 ...), which ezc3d reads back and read_c3d joins
    import ezc3d

    n = 600
    times = np.arange(n) * 0.05 + 0.01
    events = tuple(Event("Foot Strike" if i % 2 else "Foot Off", "LR"[i % 3 == 0], float(t)) for i, t in enumerate(times))
    tr = Trial(markers={"A": np.ones((3100, 3))}, rate=100.0, events=events)
    f = tmp_path / "long.c3d"
    write_c3d(f, tr)
    params = ezc3d.c3d(str(f))["parameters"]["EVENT"]
    assert [len(params[k]["value"]) for k in ("LABELS", "LABELS2", "LABELS3")] == [255, 255, 90]
    back = read_c3d(f)
    assert [(e.label, e.side) for e in back.events] == [(e.label, e.side) for e in events]
    np.testing.assert_allclose([e.time for e in back.events], times, atol=1e-5)  # float32 seconds


def test_more_frames_than_a_c3d_counts_is_refused(tmp_path):
    tr = Trial(markers={"A": np.zeros((65536, 3))}, rate=100.0)
    with pytest.raises(InputError, match="65536 frames, more than the 65535"):
        write_c3d(tmp_path / "huge.c3d", tr)
    assert not (tmp_path / "huge.c3d").exists()
