"""Levels against the reference tools' outputs (issue 17; docs/validity.md), skipped where absent.

Nexus Plug-in Gait's static angles and joint centres are stored in cadop-pyCGM/Static_trial.c3d;
OpenSim's reference IK and the scaled gait2392 (markers placed in the static pose) are in the
tutorial's OutputReference. Bounds are the issue's targets or the documented causes' figures.
"""
import warnings

import numpy as np
import pytest

from gaittool.io.c3d import read_c3d_model_outputs
from gaittool.io.read import read_trial
from gaittool.kinematics.angles import q_to_clinical
from gaittool.kinematics.solve import compute_kinematics
from gaittool.model.calibrate import FunctionalCentres, calibrate_static
from gaittool.io.mot import read_storage
from tests.conftest import shared_file

TUTORIAL = ("opensim", "opensim-models", "Pipelines", "Gait2392_Simbody")
TOE_TIP = {"R.Toe.Tip": "RMT2", "L.Toe.Tip": "LMT2"}
#: gait2392's scaled hip centres in gaittool's pelvis frame (ASIS / sacral marker), m, from
#: OutputReference/subject01_simbody.osim placed by its markers in the static pose (docs/validity.md).
GAIT2392_HIP = {"R": np.array([-0.092, -0.084, -0.106]), "L": np.array([-0.096, 0.087, -0.101])}


def _calibrate(static, subject, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return calibrate_static(static, subject, **kw)


@pytest.fixture(scope="module")
def cadop():
    path = shared_file("cadop-pyCGM", "Static_trial.c3d")
    static = read_trial(path)
    return static, {"sex": "male", **static.subject}, read_c3d_model_outputs(path)


def _static_levels(model, ref):
    a = q_to_clinical(model.q_static[None])
    return {(s, j): a[f"{s}{dof}"][0] - np.nanmedian(ref[f"{s}{j}Angles"][:, 0])
            for s in "RL" for j, dof in (("Hip", "HipFlex"), ("Knee", "KneeFlex"), ("Ankle", "AnkleFlex"))}


def test_cadop_static_pig_convention_within_3_deg_of_nexus(cadop):
    static, subject, ref = cadop
    default = _static_levels(_calibrate(static, subject), ref)
    pig = _static_levels(_calibrate(static, subject, convention="pig"), ref)
    print("\nlevels vs Nexus (hbm | pig):", {k: (round(default[k], 1), round(pig[k], 1)) for k in pig})
    # the manual's knee centre lies ~48 mm anterior to PiG's wand-rotated chord centre: knee 10-13 deg
    assert all(10.0 < default[(s, "Knee")] < 13.0 for s in "RL")
    assert all(abs(v) < 3.0 for v in pig.values())


def test_cadop_knee_centre_offset_is_the_chord_direction(cadop):
    static, subject, _ = cadop
    model = _calibrate(static, subject)
    for s in "RL":
        ours = np.array(model.calibration["joint_centres_static"][f"{s}KJC"])
        pig = np.nanmedian(static.markers[f"{s}FEO"], axis=0)          # Nexus's knee centre
        lek = np.nanmedian(static.markers[f"{s}LEK"], axis=0)
        # same distance from the knee marker (half width + radius), different direction
        assert np.linalg.norm(ours - lek) == pytest.approx(np.linalg.norm(pig - lek), abs=0.001)
        assert 0.04 < (ours - pig)[0] < 0.06                              # 40-60 mm anterior
        pig_model = _calibrate(static, subject, convention="pig")
        assert np.linalg.norm(np.array(pig_model.calibration["joint_centres_static"][f"{s}KJC"]) - pig) < 0.012


def _opensim_knee_levels(functional=None):
    static = read_trial(shared_file(*TUTORIAL, "subject01_static.trc"), label_map=TOE_TIP)
    walk = read_trial(shared_file(*TUTORIAL, "subject01_walk1.trc"), label_map=TOE_TIP)
    ik_path = shared_file(*TUTORIAL, "OutputReference", "subject01_walk1_ik.mot")
    lines = ik_path.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip() == "endheader")
    cols = lines[i + 1].split("\t")
    data = np.array([[float(v) for v in line.split()] for line in lines[i + 2:] if line.strip()])
    ik = {c: data[:, k] for k, c in enumerate(cols)}
    model = _calibrate(static, {"sex": "male", "mass": 72.6, "height": 1.8034}, functional=functional)
    k = compute_kinematics(model, walk)
    a = q_to_clinical(k.q)
    inside = (ik["time"] >= k.time[0]) & (ik["time"] <= k.time[-1])    # the IK runs past the TRC's end
    return {s: float(np.mean(np.interp(ik["time"][inside], k.time, a[f"{s.upper()}KneeFlex"])
                             + ik[f"knee_angle_{s}"][inside])) for s in "rl"}


def test_opensim_knee_level_is_the_hip_centre():
    harrington = _opensim_knee_levels()
    gait2392 = _opensim_knee_levels(FunctionalCentres(hip=GAIT2392_HIP, knee_axis={}, report={}))
    print(f"\nknee level vs OpenSim IK: Harrington {harrington}, gait2392 hip centre {gait2392}")
    # Harrington's centre, 34-39 mm anterior to gait2392's, tips the thigh 4-5 deg (docs/validity.md)
    assert all(-6.0 < v < -3.5 for v in harrington.values())
    assert all(abs(v) < 2.0 for v in gait2392.values())


def test_pig_foot_subtalar_range_under_15_deg(cadop):
    static, subject, _ = cadop
    model = _calibrate(static, subject)
    walk = read_trial(shared_file("cadop-pyCGM", "Movement_trial.c3d"))
    a = q_to_clinical(compute_kinematics(model, walk).q)
    for s in "RL":
        lo, hi = np.nanpercentile(a[f"{s}AnklePron"], [5, 95])
        print(f"\n{s} subtalar 5-95 % range {hi - lo:.1f} deg")
        assert hi - lo < 15.0          # 24.3 / 15.6 deg before the prior (issue 17 item 3)


@pytest.mark.parametrize("hip", ["harrington", "gait2392"])
def test_opensim_hip_moment_difference_is_the_hip_centre(hip):
    from gaittool.dynamics.forceplates import foot_wrenches, ground_reactions
    from gaittool.dynamics.inverse import inverse_dynamics
    from gaittool.kinematics.angles import tau_to_clinical
    from gaittool.pipeline import _foot_points

    static = read_trial(shared_file(*TUTORIAL, "subject01_static.trc"), label_map=TOE_TIP)
    walk = read_trial(shared_file(*TUTORIAL, "subject01_walk1.trc"), label_map=TOE_TIP)
    ref = read_storage(shared_file(*TUTORIAL, "OutputReference", "ResultsInverseDynamics", "InverseDynamicsOutput.sto"))
    functional = FunctionalCentres(hip=GAIT2392_HIP, knee_axis={}, report={}) if hip == "gait2392" else None
    model = _calibrate(static, {"sex": "male", "mass": 72.6, "height": 1.8034}, functional=functional)
    k = compute_kinematics(model, walk)
    loads, valid = foot_wrenches(ground_reactions(walk, foot_points=_foot_points(walk)))
    moments = tau_to_clinical(inverse_dynamics(model, k.q, k.qd, k.qdd, foot_loads=loads, kinetics_valid=valid).tau,
                              mass=72.6)
    # OpenSim's ID runs from 0.40 s but its coordinates file starts at 0.517 s: compare where it has data
    keep = ref["time"] >= 0.5167
    for s in "rl":
        ours = np.interp(ref["time"][keep], k.time, moments[f"{s.upper()}HipFlex"])
        theirs = -ref[f"hip_flexion_{s}_moment"][keep] / 72.6
        r, rms = np.corrcoef(ours, theirs)[0, 1], np.sqrt(np.mean((ours - theirs) ** 2))
        print(f"\n{hip} {s} hip moment vs OpenSim ID: r {r:.3f}, RMS {rms:.3f} N m/kg")
        if hip == "gait2392":
            assert r > 0.9 and rms < 0.15            # issue 17 item 2 target, with the same hip centre
        else:
            assert r > 0.85 and 0.15 < rms < 0.25    # Harrington's centre 35 mm anterior (docs/validity.md)
