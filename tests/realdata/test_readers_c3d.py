"""The C3D reader on the real recordings in ../shared/data (values from its SOURCES.md)."""
from __future__ import annotations

import warnings
from collections import Counter

import numpy as np
import pytest

from gaittool.errors import GaitWarning, InputError
from gaittool.io.plates import plate_loads
from gaittool.io.c3d import read_c3d, read_c3d_model_outputs
from tests.conftest import SHARED_DATA, shared_file
from tests.io.test_c3d_data import assert_same_as_ezc3d

Y_UP = np.array([0.0, 1.0, 0.0])
Z_UP = np.array([0.0, 0.0, 1.0])


REAL_C3D = sorted(str(p.relative_to(SHARED_DATA)) for p in SHARED_DATA.rglob("*.c3d")) if SHARED_DATA.is_dir() else []


@pytest.mark.parametrize("name", REAL_C3D or ["(none)"])
def test_every_real_c3d_reads_as_ezc3d_reads_it(name):
    # the NumPy data reader (io/c3d_data.py) against ezc3d on every real C3D: points, analogs, header, parameters
    if not REAL_C3D:
        pytest.skip(f"real data folder {SHARED_DATA} is absent")
    assert_same_as_ezc3d(SHARED_DATA / name)


def _peaks(trial):
    """Peak |F| per plate (N), the figure SOURCES.md lists from ezc3d."""
    return [float(np.nanmax(np.linalg.norm(plate_loads(p, point_rate=trial.rate)["force"], axis=1)))
            for p in trial.force_plates]


def test_fukuchi_treadmill_trial():
    t = read_c3d(shared_file("fukuchi-wbds", "WBDS01walkT01.c3d"))
    assert (t.n_frames, t.rate, t.analog_rate) == (4500, 150.0, 300.0)
    assert {"LASIS", "RASIS", "LPSIS", "RPSIS", "LLEK", "RLEK", "LLM", "RLM", "LHEE", "RHEE", "LMT5", "RMT5"} <= set(t.markers)
    assert len(t.markers) == 22
    np.testing.assert_allclose(t.rotation[2], Y_UP)           # Y-up lab
    np.testing.assert_allclose(t.rotation[0], [1, 0, 0])      # faces file +X on the treadmill
    assert [p.type for p in t.force_plates] == [4, 4]
    np.testing.assert_allclose(_peaks(t), [754.0, 751.0], rtol=0.02)
    assert all(p.cal_matrix is not None for p in t.force_plates)
    np.testing.assert_allclose(t.force_plates[0].origin, [-0.243, 0.900, -0.015])
    counts = Counter((e.label, e.side) for e in t.events)
    assert len(t.events) == 133
    assert counts[("Foot Strike", "L")] == 17 and counts[("Foot Strike", "R")] == 15
    assert counts[("Foot Off", "L")] == 17 and counts[("RON", "R")] == 16
    first_lhs = min(e.time for e in t.events if (e.label, e.side) == ("Foot Strike", "L"))
    assert first_lhs == pytest.approx(0.7533, abs=1e-3)
    # treadmill: the right forefoot moves backwards at ~0.49 m/s while on the belt (SOURCES.md)
    v = np.diff(t.markers["RMT5"][:, 0]) * t.rate
    low = t.markers["RMT5"][1:, 2] < np.nanpercentile(t.markers["RMT5"][:, 2], 30)
    assert np.median(v[low]) == pytest.approx(-0.49, abs=0.03)


def test_fukuchi_static_has_medial_markers_and_no_plates():
    t = read_c3d(shared_file("fukuchi-wbds", "WBDS01static1.c3d"))
    assert (t.n_frames, t.rate, len(t.markers)) == (150, 150.0, 28)
    assert {"LMEK", "RMEK", "LMM", "RMM", "LMT2", "RMT2"} <= set(t.markers)
    assert t.force_plates == ()
    np.testing.assert_allclose(t.rotation[2], Y_UP)


def test_qualisys_cgm2_static_and_walking():
    s = read_c3d(shared_file("qualisys-cgm2", "ClinicalGaitExample__Static_CGM2_1.c3d"))
    assert (s.n_frames, s.rate, len(s.markers)) == (300, 100.0, 53)
    assert s.original_labels["LMEK"] == "LKNM" and s.original_labels["RMM"] == "RMED"
    assert s.original_labels["LMT2"] == "LSMH" and s.original_labels["LMT5"] == "LVMH"
    assert s.subject == pytest.approx({"height": 1.76, "mass": 60.0, "marker_diameter": 0.014})
    assert all(p.cal_matrix is None for p in s.force_plates)  # CAL_MATRIX present but all zeros
    np.testing.assert_allclose(s.rotation[2], Z_UP)
    w = read_c3d(shared_file("qualisys-cgm2", "ClinicalGaitExample__Gait_CGM2_1.c3d"))
    assert (w.n_frames, [p.type for p in w.force_plates]) == (344, [2, 2])
    np.testing.assert_allclose(_peaks(w), [689.0, 661.0], rtol=0.02)
    np.testing.assert_allclose(w.rotation[2], Z_UP)
    np.testing.assert_allclose(w.rotation[0], [-1, 0, 0])     # walks towards file -X
    assert np.nanmean(np.diff(w.markers["LASIS"][:, 0])) > 0  # canonical X is the walking direction


def test_qualisys_processed_events_and_model_outputs():
    f = shared_file("qualisys-cgm2", "ClinicalGaitExample__processed__Gait_CGM2_2.c3d")
    t = read_c3d(f)
    c = Counter((e.label, e.side) for e in t.events)
    assert c == {("Foot Strike", "L"): 4, ("Foot Off", "L"): 3, ("Foot Strike", "R"): 3, ("Foot Off", "R"): 4,
                 ("Right-FP", ""): 1}
    # event times are relative to the first frame (592 at 100 Hz): the first left strike at 6.02 s -> 0.10 s
    assert min(e.time for e in t.events if (e.label, e.side) == ("Foot Strike", "L")) == pytest.approx(0.10, abs=1e-6)
    assert "LKneeAngles" not in t.markers and "LHipMoment" not in t.markers
    out = read_c3d_model_outputs(f)
    assert {"LKneeAngles", "LKneeMoment", "LKneePower"} <= set(out)
    import ezc3d  # raw values as stored, read independently

    c = ezc3d.c3d(str(f))
    i = [s.split(":")[-1] for s in c["parameters"]["POINT"]["LABELS"]["value"]].index("LKneeAngles")
    np.testing.assert_array_equal(out["LKneeAngles"], c["data"]["points"][:3, i].T)
    assert out["LKneeAngles"].shape == (408, 3)


def test_type3_kistler_plates():
    t = read_c3d(shared_file("qualisys-cgm2", "GaitWithFunctionalKnee__Gait_FB_CGM2_2.c3d"))
    assert [p.type for p in t.force_plates] == [3, 3]
    np.testing.assert_allclose(_peaks(t), [898.0, 882.0], rtol=0.02)


def test_type5_plates_are_converted_like_pycgm2_did():
    """Type 5 (ezc3d: "not supported"): CAL(6x8)·ch gives the wrench pyCGM2 stored as type-2 plates in the
    processed copy of the same trial (peaks 1038 / 824 N there, SOURCES.md; that copy is 25 Hz low-pass filtered).
    The plates have no ZERO range and read 39 / 33 N unloaded; gaittool removes that offset, pyCGM2 kept it, so
    the expectation is pyCGM2's force minus pyCGM2's own unloaded level."""
    raw = read_c3d(shared_file("qualisys-cgm2", "WithNewPafFields__Gait_CGM2_1.c3d"))
    assert [p.type for p in raw.force_plates] == [2, 2]
    with pytest.warns(GaitWarning, match="unloaded offset of 3[39] N"):
        peaks = _peaks(raw)
    pro = read_c3d(shared_file("qualisys-cgm2", "WithNewPafFields__processed__Gait_CGM2_3.c3d"))
    for a, b, peak, stated in zip(raw.force_plates, pro.force_plates, peaks, [1038.0, 824.0]):
        with pytest.warns(GaitWarning):
            fa, fb = plate_loads(a)["force"][:, 2], plate_loads(b)["force"][:, 2]
        pycgm2_fz = np.abs(np.asarray(b.channels, dtype=float)[:, 2])   # type 2, no baseline removed
        unloaded = np.median(pycgm2_fz[pycgm2_fz < 100.0])
        assert 30.0 < unloaded < 45.0
        np.testing.assert_allclose(peak, stated - unloaded, rtol=0.02)
        stance = fb > 200.0
        assert np.median(np.abs(fa[stance] - fb[stance])) < 0.02 * fb.max()
        assert np.abs(np.median(fa[fb < 100.0])) < 3.0


def test_unknown_plate_types_are_refused_by_name(tmp_path):
    import ezc3d

    src = shared_file("qualisys-cgm2", "ClinicalGaitExample__Gait_CGM2_1.c3d")
    c = ezc3d.c3d(str(src))
    c["parameters"]["FORCE_PLATFORM"]["TYPE"]["value"] = np.array([7, 2])
    f = tmp_path / "type7.c3d"
    c.write(str(f))
    with pytest.raises(InputError, match=r"force plate 1 of FORCE_PLATFORM:TYPE 7, which gaittool cannot convert"):
        read_c3d(f)


def test_vicon_stairs_subject_and_raised_plates():
    t = read_c3d(shared_file("cadop-pyCGM", "Movement_trial.c3d"))
    assert (t.n_frames, t.rate, len(t.force_plates)) == (323, 120.0, 4)
    np.testing.assert_allclose(_peaks(t), [1216.0, 1135.0, 1110.0, 1168.0], rtol=0.02)
    np.testing.assert_allclose([p.corners[:, 2].mean() for p in t.force_plates], [0.0, 0.1955, 0.3889, 0.5838],
                               atol=1e-3)
    for k, v in {"mass": 85.0, "height": 1.679, "left_leg_length": 0.877, "right_leg_length": 0.866,
                 "left_knee_width": 0.144, "right_knee_width": 0.139, "left_ankle_width": 0.085,
                 "right_ankle_width": 0.089}.items():
        assert t.subject[k] == pytest.approx(v)
    np.testing.assert_allclose(t.rotation[2], Z_UP)
    assert {"LASIS", "RASIS", "LPSIS", "RPSIS", "LLEK", "LLM", "LMT2", "C7", "T10", "JN", "XIPH"} <= set(t.markers)
    assert not any(k.startswith("*") for k in t.markers)
    assert "LKneeAngles" not in t.markers


@pytest.mark.parametrize("parts", [
    ("fukuchi-wbds", "WBDS01walkT01.c3d"),                                   # type 4, Y-up, offset origin
    ("qualisys-cgm2", "ClinicalGaitExample__Gait_CGM2_1.c3d"),               # type 2, Z-up
    ("qualisys-cgm2", "GaitWithFunctionalKnee__Gait_FB_CGM2_2.c3d"),         # type 3
    ("cadop-pyCGM", "Movement_trial.c3d"),                                   # type 2, raised plates
])
def test_plate_wrench_matches_ezc3d(parts):
    """Our force, surface-centre moment and COP equal ezc3d's own plate computation, rotated into the canonical frame.

    The cadop stairs plates have no ZERO range and read 8-10 N unloaded: gaittool removes that offset and
    ezc3d does not, so there the two differ by a constant wrench equal to ezc3d's own unloaded reading."""
    import ezc3d

    f = shared_file(*parts)
    t = read_c3d(f)
    ref = ezc3d.c3d(str(f), extract_forceplat_data=True)["data"]["platform"]
    R = t.rotation
    for p, e in zip(t.force_plates, ref):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            w = plate_loads(p)
        F = e["force"].T @ R.T
        M = e["moment"].T @ R.T / 1000.0
        if any("unloaded offset" in str(c.message) for c in caught):
            dF, dM = F - w["force"], M - w["moment"]
            np.testing.assert_allclose(dF, np.broadcast_to(dF.mean(axis=0), dF.shape), atol=1e-6 * np.abs(F).max())
            np.testing.assert_allclose(dM, np.broadcast_to(dM.mean(axis=0), dM.shape), atol=1e-6 * np.abs(M).max())
            loaded = np.linalg.norm(F, axis=1) > 60.0
            near = np.convolve(loaded, np.ones(int(0.3 * p.analog_rate)), mode="same") > 0   # ±0.15 s of a load
            np.testing.assert_allclose(dF.mean(axis=0), F[~near].mean(axis=0), atol=4.0)
            assert 5.0 < np.linalg.norm(dF.mean(axis=0)) < 100.0
            continue
        np.testing.assert_allclose(w["force"], F, atol=1e-3 * np.abs(F).max())
        np.testing.assert_allclose(w["moment"], M, atol=1e-3 * np.abs(M).max())
        ok = np.isfinite(w["cop"]).all(axis=1)
        assert ok.sum() > 50
        with np.errstate(invalid="ignore"):  # ezc3d's COP is NaN where F_z = 0
            ref_cop = e["center_of_pressure"].T @ R.T / 1000.0
        # type 3: the Kistler COP polynomial is applied to our surface-centre moment, which differs
        # from ezc3d's in the fourth digit; 0.5 mm (without the correction the COP is ~1 cm off)
        np.testing.assert_allclose(w["cop"][ok], ref_cop[ok], atol=5e-4 if p.type == 3 else 1e-4)
