"""CSV / OpenSim .mot / .sto exports: round trip, gait2392 sign mapping, OpenSim loading, CLI."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gaittool.cli import main
from gaittool.errors import InputError
from gaittool.data import Channel
from gaittool.results.export import (LAB_TO_OSIM, export_csv, export_mot, export_results, export_sto,
                                     pelvis_to_osim, read_csv, read_opensim_table)
from gaittool.results.store import make_trial_results, read_results, write_results
from tests.results.test_store import make_results

MASS = 70.0


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    out = tmp_path_factory.mktemp("res")
    write_results(out, make_results())
    return out / "walk01.mox"


def _results(angles: dict[str, np.ndarray], moments: dict[str, np.ndarray] | None = None, n=50):
    ch = {}
    for label, x in {**angles, **(moments or {})}.items():
        ch[label] = Channel(label, "deg", "", 100.0, np.asarray(x, float) * np.ones(n))
    return make_trial_results("t", {}, ch, {"subject": {"mass": MASS}})


def test_csv_round_trip(tmp_path, stored):
    results = read_results(stored)
    path = export_csv(results, tmp_path / "walk01.csv")
    labels, units, data = read_csv(path)
    assert labels[0] == "time" and units[0] == "s"
    series = [c for c in results.channels.values() if c.rate == 100.0 and len(c.data) == 300]
    assert labels[1:] == [c.label for c in series]
    assert units[labels.index("Moment RKneeFlex")] == "Nm/kg"
    np.testing.assert_allclose(data[:, 0], np.arange(300) / 100.0)
    knee = results.channels["Rotation RKneeFlex"].data
    np.testing.assert_allclose(data[:, labels.index("Rotation RKneeFlex")], knee, atol=5e-4)
    cop = data[:, labels.index("FP1.COP.X")]
    np.testing.assert_array_equal(np.isnan(cop), np.isnan(results.channels["FP1.COP.X"].data))
    assert "Walking.Speed" not in labels and "L.Rotation PelvicTil" not in labels   # no time series


def test_csv_has_one_header_row_with_units_in_the_names(tmp_path, stored):
    """Read with the csv module alone, as a spreadsheet or pandas.read_csv would: row 1 names, then numbers."""
    import csv

    results = read_results(stored)
    with open(export_csv(results, tmp_path / "walk01.csv"), newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    assert head[0] == "time [s]"
    assert "Rotation RKneeFlex [deg]" in head and "Moment RKneeFlex [Nm/kg]" in head
    assert len(head) == len(set(head)) and len(body) == 300
    for row in body:                      # every field is a number or empty (a missing sample)
        assert len(row) == len(head)
        [float(v) for v in row if v != ""]
    knee = [float(r[head.index("Rotation RKneeFlex [deg]")]) for r in body]
    np.testing.assert_allclose(knee, results.channels["Rotation RKneeFlex"].data, atol=5e-4)
    assert float(body[150][0]) == pytest.approx(1.5)


def test_mot_sign_mapping(tmp_path):
    # knee flexion 30 -> knee_angle -30; pronation 5 -> subtalar -5; trunk forward 10 -> lumbar_extension -10;
    # pure anterior pelvic tilt 12 -> pelvis_tilt -12 (gait2392 positive tilt lifts the front)
    res = _results({"Rotation RKneeFlex": 30.0, "Rotation LHipFlex": 20.0, "Rotation RHipAbAd": 4.0,
                    "Rotation LAnklePron": 5.0, "Rotation RAnkleFlex": 7.0, "Rotation TrunkTilt": 10.0,
                    "Rotation PelvicTil": 12.0, "Rotation PelvicObl": 0.0, "Rotation PelvicRot": 0.0})
    meta, names, data = read_opensim_table(export_mot(res, tmp_path / "t.mot"))
    assert meta["inDegrees"] == "yes" and int(meta["nRows"]) == 50 and int(meta["nColumns"]) == len(names)
    row = dict(zip(names, data[0]))
    assert row["knee_angle_r"] == pytest.approx(-30.0)
    assert row["hip_flexion_l"] == pytest.approx(20.0) and row["hip_adduction_r"] == pytest.approx(4.0)
    assert row["subtalar_angle_l"] == pytest.approx(-5.0) and row["ankle_angle_r"] == pytest.approx(7.0)
    assert row["lumbar_extension"] == pytest.approx(-10.0)
    assert row["pelvis_tilt"] == pytest.approx(-12.0) and row["pelvis_list"] == pytest.approx(0.0, abs=1e-9)
    assert data[1, 0] == pytest.approx(0.01)


def test_pelvis_redecomposition_keeps_the_orientation():
    # The gait2392 angles must rebuild the same pelvis orientation: R_osim = C R_lab C^T.
    rng = np.random.default_rng(3)
    tilt, obl, rot = rng.uniform(-25, 25, (3, 20))
    osim = pelvis_to_osim(tilt, obl, rot)
    # gaittool: clinical tilt = q, obliquity = -q, rotation = q; R = Rz(rot) Rx(obl) Ry(tilt)
    r_lab = Rotation.from_euler("ZXY", np.radians(np.c_[rot, -obl, tilt])).as_matrix()
    r_os = Rotation.from_euler("ZXY", np.radians(osim)).as_matrix()
    np.testing.assert_allclose(r_os, LAB_TO_OSIM @ r_lab @ LAB_TO_OSIM.T, atol=1e-12)
    # small angles: tilt and obliquity change sign, rotation keeps it
    small = pelvis_to_osim(np.array([1.0]), np.array([0.5]), np.array([-0.8]))[0]
    np.testing.assert_allclose(small, [-1.0, -0.5, -0.8], atol=0.02)
    assert np.isnan(pelvis_to_osim(np.array([np.nan]), np.array([0.0]), np.array([0.0]))).all()


def test_sto_signs_and_units(tmp_path):
    # internal clinical moments per kg -> OpenSim generalised forces in N m:
    # hip extension moment +1 Nm/kg -> hip_flexion_r_moment -70; knee extension +0.5 -> knee_angle_r_moment +35;
    # ankle plantar flexion +1.5 -> ankle_angle_l_moment -105; pronation +0.1 -> subtalar_angle_r_moment -7
    res = _results({}, {"Moment RHipFlex": 1.0, "Moment RKneeFlex": 0.5, "Moment LAnkleFlex": 1.5,
                        "Moment RAnklePron": 0.1, "Moment RHipAbAd": 0.2, "Residual Pelvis.Force.Y": 3.0})
    meta, names, data = read_opensim_table(export_sto(res, tmp_path / "t.sto"))
    row = dict(zip(names, data[0]))
    assert meta["inDegrees"] == "no" and meta["title"] == "Inverse Dynamics"
    assert row["hip_flexion_r_moment"] == pytest.approx(-70.0)
    assert row["knee_angle_r_moment"] == pytest.approx(35.0)
    assert row["ankle_angle_l_moment"] == pytest.approx(-105.0)
    assert row["subtalar_angle_r_moment"] == pytest.approx(-7.0)
    assert row["hip_adduction_r_moment"] == pytest.approx(-14.0)     # abduction moment + = adduction force -
    assert row["pelvis_tz_force"] == pytest.approx(-3.0)             # lab +Y (left) is OpenSim -Z


def test_sto_needs_mass(tmp_path):
    res = _results({}, {"Moment RHipFlex": 1.0})
    res.sidecar["subject"] = {}
    with pytest.raises(InputError, match="has no subject mass in its sidecar"):
        export_sto(res, tmp_path / "t.sto")


def test_mot_round_trip_of_stored_results(tmp_path, stored):
    results = read_results(stored)
    meta, names, data = read_opensim_table(export_results(stored, "mot", tmp_path))
    assert names[:7] == ["time", "pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz"]
    np.testing.assert_allclose(data[:, names.index("knee_angle_l")], -results.channels["Rotation LKneeFlex"].data, atol=1e-7)
    np.testing.assert_allclose(data[:, names.index("pelvis_ty")], results.channels["Position PelvisZ"].data, atol=1e-7)
    assert len(names) == 1 + 6 + 12 + 3


def test_read_opensim_reference_file(shared_data):
    path = shared_data / "opensim" / "opensim-models" / "Pipelines" / "Gait2392_Simbody" / "subject01_walk1_ik.mot"
    if not path.exists():
        pytest.skip(f"{path} is absent")
    meta, names, data = read_opensim_table(path)
    assert meta["nRows"] == "211" and data.shape == (211, 24) and names[10] == "knee_angle_r"
    assert data[0, 0] == pytest.approx(0.5) and data[0, 10] == pytest.approx(-19.85408256)


def test_opensim_loads_the_mot_and_sto(tmp_path, stored):
    opensim = pytest.importorskip("opensim")
    results = read_results(stored)
    mot = export_results(stored, "mot", tmp_path / "walk01.mot")
    table = opensim.TimeSeriesTable(str(mot))
    labels = list(table.getColumnLabels())
    assert table.getNumRows() == 300 and "knee_angle_r" in labels
    col = table.getDependentColumn("knee_angle_r")
    got = np.array([col[i] for i in range(col.size())])
    np.testing.assert_allclose(got, -results.channels["Rotation RKneeFlex"].data, atol=1e-7)
    storage = opensim.Storage(str(mot))
    assert storage.isInDegrees() and storage.getSize() == 300
    sto = export_results(stored, "sto", tmp_path / "walk01.sto")
    moments = opensim.TimeSeriesTable(str(sto))
    col = moments.getDependentColumn("knee_angle_r_moment")
    got = np.array([col[i] for i in range(col.size())])
    np.testing.assert_allclose(got, results.channels["Moment RKneeFlex"].data * MASS, atol=1e-6)


def test_cli_export(tmp_path, stored, capsys):
    out = tmp_path / "k.mot"
    assert main(["export", str(stored), "--format", "mot", "-o", str(out)]) == 0
    assert out.is_file() and f"wrote {out} (300 rows, 21 columns)" in capsys.readouterr().out
    assert main(["export", str(stored), "-f", "csv", "-o", str(tmp_path)]) == 0
    assert (tmp_path / "walk01.csv").is_file()
    assert main(["export", str(stored), "--format", "xlsx"]) == 2
    assert "error: Export format 'xlsx' is not one of csv, mot, sto; use --format csv, mot or sto." in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nothing.mox"), "--format", "csv"]) == 2


def test_frames_with_missing_values_are_left_out(tmp_path):
    knee = np.linspace(0, 40, 50)
    knee[10:13] = np.nan
    res = _results({"Rotation RKneeFlex": knee, "Rotation LKneeFlex": 5.0})
    path = export_mot(res, tmp_path / "gap.mot")
    meta, names, data = read_opensim_table(path)
    assert meta["nRows"] == "47" and data.shape == (47, 3)
    assert 0.1 not in data[:, 0].round(6) and data[10, 0] == pytest.approx(0.13)
    np.testing.assert_allclose(data[:, 1], -knee[np.isfinite(knee)])
    assert "Frames left out because a value was missing: 3." in path.read_text()
    opensim = pytest.importorskip("opensim")
    storage = opensim.Storage(str(path))
    assert storage.getSize() == 47
    assert storage.getStateVector(10).getData().get(0) == pytest.approx(-knee[13])


def test_gait2392_takes_the_clinical_sense_of_each_angle(tmp_path, shared_data):
    """Drive gait2392 in OpenSim with the exported .mot, one clinical angle per frame, and check
    the clinical meaning on the model's bodies (independent of the sign table)."""
    opensim = pytest.importorskip("opensim")
    model_path = shared_data / "opensim" / "opensim-models" / "Models" / "Gait2392_Simbody" / "gait2392_thelen2003muscle.osim"
    if not model_path.exists():
        pytest.skip(f"{model_path} is absent")
    poses = [("Rotation RHipFlex", 30.0), ("Rotation RKneeFlex", 40.0), ("Rotation RAnkleFlex", 20.0),
             ("Rotation RAnklePron", 15.0), ("Rotation PelvicTil", 10.0), ("Rotation PelvicObl", 8.0),
             ("Rotation PelvicRot", 10.0), ("Rotation LHipAbAd", 10.0), ("Rotation TrunkTilt", 15.0),
             ("Rotation LHipRot", 15.0), (None, 0.0)]
    angles = ("PelvicTil", "PelvicObl", "PelvicRot", "TrunkTilt", "RHipFlex", "RKneeFlex", "RAnkleFlex",
              "RAnklePron", "LHipAbAd", "LHipRot")
    data = {f"Rotation {a}": np.zeros(len(poses)) for a in angles}
    for k, (label, value) in enumerate(poses):
        if label:
            data[label][k] = value
    ch = {lab: Channel(lab, "deg", "", 100.0, x) for lab, x in data.items()}
    _, names, table = read_opensim_table(export_mot(make_trial_results("p", {}, ch, {}), tmp_path / "p.mot"))
    model = opensim.Model(str(model_path))
    state = model.initSystem()

    def pose(k):
        for name, value in zip(names[1:], table[k, 1:]):
            model.getCoordinateSet().get(name).setValue(state, np.radians(value), False)
        model.assemble(state)
        model.realizePosition(state)
        out = {}
        for body in ("pelvis", "femur_r", "tibia_r", "talus_r", "calcn_r", "toes_r", "femur_l", "tibia_l", "torso"):
            tr = model.getBodySet().get(body).getTransformInGround(state)
            p, R = tr.p(), tr.R()
            out[body] = (np.array([p.get(i) for i in range(3)]),
                         np.array([[R.get(i, j) for j in range(3)] for i in range(3)]))
        return out

    neutral = pose(10)
    b = pose(0)   # hip flexion: the knee moves forward of the hip (ground X forward)
    assert b["tibia_r"][0][0] - b["femur_r"][0][0] > 0.15
    b = pose(1)   # knee flexion: the ankle moves behind the knee
    assert b["talus_r"][0][0] - b["tibia_r"][0][0] < -0.15
    b = pose(2)   # dorsiflexion: the toes rise relative to the heel
    rise = lambda p: p["toes_r"][0][1] - p["calcn_r"][0][1]
    assert rise(b) - rise(neutral) > 0.03
    b = pose(3)   # pronation (eversion): the lateral border (calcn_r +Z, to the right) rises
    assert b["calcn_r"][1][1, 2] > 0.1
    b = pose(4)   # anterior pelvic tilt: the pelvis X axis points down
    assert b["pelvis"][1][1, 0] < -0.15
    b = pose(5)   # obliquity + : the right side of the pelvis rises
    assert b["pelvis"][1][1, 2] > 0.1
    b = pose(6)   # pelvic rotation + : turn to the left, X axis towards -Z (left)
    assert b["pelvis"][1][2, 0] < -0.15
    b = pose(7)   # left hip adduction: the left knee moves medially (towards +Z)
    assert (b["tibia_l"][0][2] - b["femur_l"][0][2]) - (neutral["tibia_l"][0][2] - neutral["femur_l"][0][2]) > 0.05
    b = pose(8)   # trunk forward lean: the torso's long axis tilts forward
    assert b["torso"][1][0, 1] > 0.2
    b = pose(9)   # left hip internal rotation: the left femur's anterior axis turns medially (+Z)
    assert b["femur_l"][1][2, 0] > 0.2
