"""TRC, OpenSim .mot and D-Flow readers on the real files in ../shared/data."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.io.plates import plate_loads
from gaittool.io.dflow import read_dflow, read_dflow_record
from gaittool.io.mot import read_grf_mot
from gaittool.io.read import read_trial
from tests.conftest import shared_file

PIPE = ("opensim", "opensim-models", "Pipelines", "Gait2392_Simbody")


def test_opensim_walk_trc_with_grf():
    trc = shared_file(*PIPE, "subject01_walk1.trc")
    mot = shared_file(*PIPE, "subject01_walk1_grf.mot")
    t = read_trial(trc, grf=mot)
    assert (t.n_frames, t.rate, len(t.markers)) == (151, 60.0, 41 + 2)  # + LPSIS/RPSIS from V.Sacral
    np.testing.assert_allclose(t.rotation[2], [0, 1, 0])                # OpenSim is Y-up
    np.testing.assert_allclose(t.rotation[0], [1, 0, 0])                # walks along +X
    assert {"RASIS", "LASIS", "RHEE", "LHEE", "RMT5", "LMT5"} <= set(t.markers)
    raw = np.loadtxt(mot, skiprows=7)                                   # independent parse of the .mot
    assert [p.name for p in t.force_plates] == ["ground", "1_ground"]
    for p, col in zip(t.force_plates, (2, 8)):
        assert p.type == 0 and p.analog_rate == 600.0
        fz = plate_loads(p)["force"][:, 2]
        assert np.nanmax(fz) == pytest.approx(raw[:, col].max(), rel=1e-9)
    # the canonical COP of the right foot is the file's (x, -z) on the floor
    w = plate_loads(t.force_plates[0])
    k = int(np.argmax(raw[:, 2]))
    np.testing.assert_allclose(w["cop"][k], [raw[k, 4], -raw[k, 6], raw[k, 5]])


def test_opensim_so_tutorial_mot_prefixes():
    plates = read_grf_mot(shared_file("opensim", "opensim-models", "Tutorials", "Estimating_Joint_Reaction_Loads",
                                      "subject01_walk1_grf.mot"))
    assert [p.name for p in plates] == ["right_foot", "left_foot"]
    assert len(plates[0].lab_forces["force"]) == 9009


def test_dflow_hbm_rawdata():
    t = read_dflow(shared_file("csu-hmc-gaitanalysistoolkit", "rawdata.txt"))
    assert (t.n_frames, t.rate) == (301, 100.0)
    np.testing.assert_allclose(t.timestamps[[0, -1]], [7.0, 10.0])
    np.testing.assert_allclose(t.rotation[2], [0, 1, 0])                # D-Flow is Y-up
    assert set(t.markers) == {"RSHO", "RGTRO", "RLEK", "RLM", "RHEE", "RMT5"}
    raw = np.loadtxt(shared_file("csu-hmc-gaitanalysistoolkit", "rawdata.txt"), comments="%")
    np.testing.assert_allclose(t.markers["RLEK"][:, [0, 2]], raw[:, [5, 6]])  # file (X, Y) -> canonical (X, Z)
    (fp,) = t.force_plates
    assert fp.name == "FP2" and fp.type == 0
    np.testing.assert_allclose(plate_loads(fp)["force"][:, 2], raw[:, 14])


def test_dflow_record_module_events_and_belts():
    rec = read_dflow_record(shared_file("csu-hmc-gaitanalysistoolkit", "example_extract_events_from_record_module.txt"))
    assert [e[0] for e in rec.events] == ["A", "B", "C", "D", "E"]
    np.testing.assert_allclose([e[1] for e in rec.events], [208.041583, 228.049868, 288.055003, 528.059453, 768.064318])
    assert rec.speeds["left"][4] == pytest.approx(1.202302) and rec.speeds["right"][4] == pytest.approx(1.199201)
    ramp = read_dflow_record(shared_file("csu-hmc-gaitanalysistoolkit", "treadmill-speed.csv"))
    assert len(ramp.time) == 3100 and set(ramp.speeds) == {"belt"}
    assert ramp.speeds["belt"][-500:].mean() == pytest.approx(1.0, abs=0.05)
