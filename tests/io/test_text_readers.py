"""TRC, OpenSim .mot and D-Flow readers on small files with known content, and their bad-input errors."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.io.plates import plate_loads
from gaittool.io.dflow import read_dflow
from gaittool.io.mot import read_grf_mot
from gaittool.io.read import read_trial
from gaittool.io.trc import read_trc

POSE_Y_UP = {"R.ASIS": (100.0, 950.0, 120.0), "L.ASIS": (100.0, 950.0, -120.0), "V.Sacral": (-80.0, 1000.0, 0.0),
             "R.Heel": (-50.0, 50.0, 100.0), "L.Heel": (-50.0, 50.0, -100.0)}


def _write_trc(path, T=5, drop=None):
    names = list(POSE_Y_UP)
    lines = ["PathFileType\t4\t(X/Y/Z)\tx.trc",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"60.00\t60.00\t{T}\t{len(names)}\tmm\t60.00\t1\t{T}",
             "Frame#\tTime\t" + "\t\t\t".join(names) + "\t\t\t",
             "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(names))), ""]
    for f in range(T):
        vals = []
        for n in names:
            vals += ["", "", ""] if (drop == (f, n)) else [f"{v + 10 * f * (n == 'R.ASIS'):.3f}" for v in POSE_Y_UP[n]]
        lines.append(f"{f + 1}\t{f / 60:.6f}\t" + "\t".join(vals))
    path.write_text("\n".join(lines) + "\n")


def test_trc_units_missing_and_y_up(tmp_path):
    f = tmp_path / "w.trc"
    _write_trc(f, drop=(2, "L.Heel"))
    t = read_trc(f)
    assert t.n_frames == 5 and t.rate == 60.0
    np.testing.assert_allclose(t.rotation, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)  # Y-up file
    np.testing.assert_allclose(t.markers["RASIS"][0], [0.1, -0.12, 0.95], atol=1e-12)       # right is -Y
    assert np.isnan(t.markers["LHEE"][2]).all() and np.isfinite(t.markers["LHEE"][3]).all()
    np.testing.assert_allclose(t.markers["LPSIS"], t.markers["RPSIS"])                      # V.Sacral stand-in
    np.testing.assert_allclose(t.timestamps, np.arange(5) / 60, atol=1e-6)


def test_empty_trc_is_one_sentence(tmp_path):
    f = tmp_path / "empty.trc"
    f.write_text("")
    with pytest.raises(InputError, match=r"empty\.trc: is empty or has no TRC header; .*\.$"):
        read_trc(f)


def test_mot_plates_rotate_with_the_trc(tmp_path):
    trc = tmp_path / "w.trc"
    _write_trc(trc)
    rows = ["g", "version=1", "nRows=50", "nColumns=10", "inDegrees=yes", "endheader",
            "time\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\t"
            "ground_force_pz\tground_torque_x\tground_torque_y\tground_torque_z"]
    for i in range(50):
        rows.append(f"{i / 600:.4f}\t10\t700\t-5\t0.3\t0\t0.1\t0\t1.5\t0")
    mot = tmp_path / "w_grf.mot"
    mot.write_text("\n".join(rows) + "\n")
    (p,) = read_grf_mot(mot)
    assert p.type == 0 and p.analog_rate == pytest.approx(600.0)
    t = read_trial(trc)  # finds w_grf.mot beside w.trc
    w = plate_loads(t.force_plates[0])
    np.testing.assert_allclose(w["force"][0], [10.0, 5.0, 700.0])     # file (x, y, z) -> canonical (x, -z, y)
    np.testing.assert_allclose(w["cop"][0], [0.3, -0.1, 0.0])
    np.testing.assert_allclose(w["free_moment"][0], [0.0, 0.0, 1.5])
    assert len(w["force"]) == 50


def _dflow(path, cols, rows):
    path.write_text("% " + "\t".join(cols) + "\n" + "\n".join("\t".join(r) for r in rows) + "\n")


def test_dflow_zero_markers_frame_numbers_and_plates(tmp_path):
    cols = ["TimeStamp", "FrameNumber ", " LASIS.PosX", "LASIS.PosY", "LASIS.PosZ", "LHEE.PosX", "LHEE.PosY",
            "LHEE.PosZ", "FP1.ForX", "FP1.ForY", "FP1.ForZ", "FP1.MomX", "FP1.MomY", "FP1.MomZ"]
    rows = []
    for k, (t, fn) in enumerate([(1.000, 10), (1.011, 11), (1.019, 12), (1.019, 12), (1.040, 14)]):
        heel = ["0.000000"] * 3 if k == 1 else ["-0.05", "0.05", "-0.1"]
        rows.append([f"{t:.3f}", str(fn), "0.1", "0.95", "-0.12", *heel, "0", "700", "0",
                     f"{-0.2 * 700:.3f}", "0", f"{0.4 * 700:.3f}"])
    f = tmp_path / "mocap.txt"
    _dflow(f, cols, rows)
    t = read_trial(f)
    assert t.n_frames == 5 and t.rate == pytest.approx(100.0, rel=0.05)   # frames 10..14, one dropped
    assert np.isnan(t.markers["LHEE"][1]).all()                           # 0.000000 -> NaN
    assert np.isnan(t.markers["LASIS"][3]).all()                          # frame 13 missing
    np.testing.assert_allclose(t.rotation, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    w = plate_loads(t.force_plates[0])
    np.testing.assert_allclose(w["force"][0], [0, 0, 700.0])
    np.testing.assert_allclose(w["cop"][0], [0.4, -0.2, 0.0], atol=1e-9)   # file (0.4, 0, 0.2) -> (0.4, -0.2, 0)


def test_dflow_missing_column_is_one_sentence(tmp_path):
    f = tmp_path / "bad.txt"
    _dflow(f, ["TimeStamp", "LASIS.PosX", "LASIS.PosZ", "RHEE.PosX", "RHEE.PosY", "RHEE.PosZ"],
           [["1.0", "0.1", "0.1", "0.1", "0.1", "0.1"], ["1.01", "0.1", "0.1", "0.1", "0.1", "0.1"]])
    with pytest.raises(InputError, match=r"bad\.txt: has marker LASIS without its LASIS\.PosY column; .*\.$"):
        read_dflow(f)


def test_unknown_extension(tmp_path):
    f = tmp_path / "x.xlsx"
    f.write_text("x")
    with pytest.raises(InputError, match="does not read"):
        read_trial(f)
