"""Calibration and IK on real recordings (../shared/data; skipped where absent).

Figures asserted are facts of the files (SOURCES.md) or the issue's acceptance bounds; the
measured values are printed for the issue note (`pytest -s tests/realdata/test_model_real.py`).
"""
import warnings

import numpy as np
import pytest

from gaittool.io.read import read_trial
from gaittool.kinematics.angles import q_to_clinical
from gaittool.kinematics.solve import compute_kinematics
from gaittool.model.calibrate import calibrate_static, pelvis_frame
from tests.conftest import shared_file

QUALISYS = ("qualisys-cgm2", "ClinicalGaitExample__Static_CGM2_1.c3d")


def _calibrate(*parts, **subject):
    static = read_trial(shared_file(*parts))
    subj = {"sex": "male", "mass": 70.0, "height": 1.75, **static.subject, **subject}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return calibrate_static(static, subj)


def test_qualisys_static_calibration():
    model = _calibrate(*QUALISYS)
    g = model.geometry
    ihjc = np.linalg.norm(g.hip["R"] - g.hip["L"])
    # Harrington on this subject (SOURCES.md: PW 224.8 mm, PD 184.5 mm): hips 2 x 81.5 mm apart
    assert model.calibration["pelvic_width"] == pytest.approx(0.2248, abs=0.001)
    assert model.calibration["pelvic_depth"] == pytest.approx(0.1845, abs=0.001)
    assert ihjc == pytest.approx(0.163, abs=0.002)
    assert model.calibration["medial_markers"]
    # CGM2 clusters (LTHAP, LTIAD, ...) become tracking markers of the right segments
    seg = dict(zip(model.marker_names, model.marker_segment))
    assert seg["LTHAP"] == 4 and seg["RTIAD"] == 5
    for s in "RL":
        assert 0.38 < g.thigh_length[s] < 0.48 and 0.36 < g.shank_length[s] < 0.46
    print(f"\nQualisys: IHJC {ihjc * 1000:.1f} mm, thigh {g.thigh_length}, shank {g.shank_length}")


def test_qualisys_hip_centres_vs_pycgm2():
    model = _calibrate(*QUALISYS)
    trial = read_trial(shared_file("qualisys-cgm2", "ClinicalGaitExample__processed__Gait_CGM2_2.c3d"))
    if "LHJC" not in trial.markers:
        pytest.skip("processed file has no LHJC points")
    R, o = pelvis_frame({k: trial.markers[k] for k in ("LASIS", "RASIS", "LPSIS", "RPSIS")})
    dist = {}
    for s in "RL":
        theirs = np.nanmedian(np.einsum("tji,tj->ti", R, trial.markers[f"{s}HJC"] - o), axis=0)
        dist[s] = float(np.linalg.norm(theirs - model.geometry.hip[s]))
    # SOURCES.md: pyCGM2's points sit 35 mm anterior / 26 mm superior to mid-ASIS, ours ~54 mm
    # posterior and 78 mm inferior: they differ by ~ 130 mm, which is pyCGM2's misplacement.
    assert all(0.08 < d < 0.2 for d in dist.values())
    print(f"\ndistance of our HJC from pyCGM2's (pelvis frame): {dist}")


def test_fukuchi_static_y_up():
    model = _calibrate("fukuchi-wbds", "WBDS01static1.c3d")
    g = model.geometry
    assert model.calibration["methods"]["Rknee"] == "medial marker"
    assert not model.dof_active[6:9].any()     # no trunk markers in this marker set
    ihjc = np.linalg.norm(g.hip["R"] - g.hip["L"])
    assert 0.15 < ihjc < 0.23
    print(f"\nFukuchi: IHJC {ihjc * 1000:.1f} mm, thigh {g.thigh_length}, shank {g.shank_length}")


@pytest.mark.parametrize("walk", ["ClinicalGaitExample__Gait_CGM2_1.c3d", "ClinicalGaitExample__Gait_CGM2_2.c3d"])
def test_qualisys_walking_ik(walk):
    model = _calibrate(*QUALISYS)
    trial = read_trial(shared_file("qualisys-cgm2", walk))
    k = compute_kinematics(model, trial)
    rms = np.nanmean(k.frame_rms)
    assert rms < 0.010   # issue 5: mean per-frame marker RMS under 10 mm
    a = q_to_clinical(k.q)
    for s in "RL":
        assert 50 < np.nanmax(a[f"{s}KneeFlex"]) < 85   # swing knee flexion of a walking adult
    print(f"\n{walk}: marker RMS mean {rms * 1000:.1f} mm, max {np.nanmax(k.frame_rms) * 1000:.1f} mm, "
          f"peak knee flexion R {np.nanmax(a['RKneeFlex']):.1f} L {np.nanmax(a['LKneeFlex']):.1f} deg")


def test_fukuchi_treadmill_ik():
    model = _calibrate("fukuchi-wbds", "WBDS01static1.c3d")
    trial = read_trial(shared_file("fukuchi-wbds", "WBDS01walkT01.c3d"))
    k = compute_kinematics(model, trial)
    rms = np.nanmean(k.frame_rms)
    assert rms < 0.010
    a = q_to_clinical(k.q)
    print(f"\nFukuchi walk: {len(k.time)} frames, marker RMS mean {rms * 1000:.1f} mm, max "
          f"{np.nanmax(k.frame_rms) * 1000:.1f} mm, peak knee flexion R {np.nanmax(a['RKneeFlex']):.1f} "
          f"L {np.nanmax(a['LKneeFlex']):.1f} deg")
