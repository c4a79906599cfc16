"""Static calibration: joint centres from the manual's rules, masses, mirror and rotation invariance."""
import numpy as np
import pytest

from gaittool.dofs import SEGMENT
from gaittool.errors import InputError
from gaittool.io.trial import Trial
from gaittool.model.calibrate import calibrate_static, harrington_hip
from gaittool.model.fk import forward_kinematics
from gaittool.model.rotations import rot_z
from tests.model.standing import SUBJECT, standing_markers, standing_trial


def test_harrington_matches_published_example():
    # SOURCES.md: PW 224.8 mm, PD 184.5 mm -> right HJC about (-54, -82, -78) mm (x, y, z in our pelvis frame)
    hip = harrington_hip(0.2248, 0.1845)["R"] * 1000
    np.testing.assert_allclose(hip, [-54.2, -81.5, -78.3], atol=0.1)


def test_joint_centres_follow_the_manual():
    m = standing_markers()
    model = calibrate_static(standing_trial(), SUBJECT)
    jc = model.calibration["joint_centres_static"]
    np.testing.assert_allclose(jc["RKJC"], 0.5 * (m["RLEK"] + m["RMEK"]), atol=1e-12)
    np.testing.assert_allclose(jc["LAJC"], 0.5 * (m["LLM"] + m["LMM"]), atol=1e-12)
    np.testing.assert_allclose(jc["T10T11"], m["T10"] + 0.26 * (m["XIPH"] - m["T10"]), atol=1e-12)
    tibia = np.linalg.norm(m["RLEK"] - m["RLM"])
    d = np.linalg.norm(np.array(jc["RSTJ"]) - np.array(jc["RAJC"]))
    assert d == pytest.approx(0.012 * tibia / 0.375, rel=1e-9)


def test_masses_sum_to_body_mass():
    model = calibrate_static(standing_trial(), SUBJECT)
    assert model.mass.sum() == pytest.approx(SUBJECT["mass"], rel=1e-12)
    female = calibrate_static(standing_trial(), {**SUBJECT, "sex": "female"})
    assert female.mass.sum() == pytest.approx(SUBJECT["mass"], rel=1e-12)
    # de Leva Table 4: male thigh 14.16 %, female 14.78 % (before the 99.99 % renormalisation)
    assert model.mass[3] / SUBJECT["mass"] == pytest.approx(0.1416, abs=1e-4)
    assert female.mass[3] / SUBJECT["mass"] == pytest.approx(0.1478 / 0.9999, abs=1e-4)


def test_foot_centre_of_mass_lies_at_de_levas_fraction_of_the_heel_to_toe_tip_length():
    """de Leva 1996: the foot segment runs heel (HEEL) to toe tip (TTIP), mean length 258.1 mm at stature
    1741 mm (male, Table 1), CM 44.15 % of it from the heel (Table 4); the markers end at MT2."""
    m = standing_markers()
    for sex, length, cm in (("male", 258.1 / 1741, 0.4415), ("female", 228.3 / 1735, 0.4014)):
        model = calibrate_static(standing_trial(), {**SUBJECT, "sex": sex})
        P = forward_kinematics(model, model.q_static[None])
        foot = SEGMENT["RFoot"]
        com = P.o[0, foot] + P.R[0, foot] @ model.com[foot]
        heel_end = P.o[0, foot] + P.R[0, foot] @ np.array([0.0, 0.0, model.geometry.heel_toe["R"][0]])
        toward_mt2 = (m["RMT2"] - m["RHEE"]) @ P.R[0, foot][:, 2] * P.R[0, foot][:, 2]
        expect = heel_end + cm * length * SUBJECT["height"] * toward_mt2 / np.linalg.norm(toward_mt2)
        np.testing.assert_allclose(com, expect, atol=1e-9)
        assert np.linalg.norm(com - heel_end) > 0.09      # heel-to-MT2 alone put it ~84 mm from the heel


def test_widths_without_medial_markers():
    m = standing_markers()
    model = calibrate_static(standing_trial(medial=False), SUBJECT)
    jc = model.calibration["joint_centres_static"]
    # knee centre: half knee width + marker radius medial (horizontal ASIS direction) of the lateral marker
    expect = m["RLEK"] + (0.05 + 0.007) * np.array([0, 1.0, 0])
    np.testing.assert_allclose(jc["RKJC"], expect, atol=1e-12)
    assert model.calibration["methods"]["Rknee"] == "knee width"


def test_facing_direction_does_not_matter():
    a = calibrate_static(standing_trial(), SUBJECT)
    b = calibrate_static(standing_trial(rotation=rot_z(np.pi / 2)), SUBJECT)
    for key in ("thigh_length", "shank_length", "stj_offset"):
        for s in "RL":
            assert getattr(a.geometry, key)[s] == pytest.approx(getattr(b.geometry, key)[s], abs=1e-12)
    np.testing.assert_allclose(a.marker_local, b.marker_local, atol=1e-12)
    np.testing.assert_allclose(a.q_static[6:], b.q_static[6:], atol=1e-12)


def test_mirrored_static_gives_mirrored_model():
    m = standing_markers()
    m["RLEK"] = m["RLEK"] + [0.01, -0.005, 0.0]   # make the sides differ
    swap = {k: (("L" + k[1:]) if k[0] == "R" else ("R" + k[1:]) if k[0] == "L" else k) for k in m}
    mirrored = {swap[k]: v * [1, -1, 1] for k, v in m.items()}
    ta = Trial(markers={k: np.tile(v, (5, 1)) for k, v in m.items()}, rate=100.0)
    tb = Trial(markers={k: np.tile(v, (5, 1)) for k, v in mirrored.items()}, rate=100.0)
    a, b = calibrate_static(ta, SUBJECT), calibrate_static(tb, SUBJECT)
    for key in ("thigh_length", "shank_length"):
        assert a.geometry.__dict__[key]["R"] == pytest.approx(b.geometry.__dict__[key]["L"], abs=1e-12)
    np.testing.assert_allclose(a.geometry.hip["R"] * [1, -1, 1], b.geometry.hip["L"], atol=1e-12)
    # the same anatomical angles on the swapped sides
    from gaittool.dofs import DOF
    for dof in ("HipFlex", "HipAbAd", "HipRot", "KneeFlex", "AnkleFlex"):
        assert a.q_static[DOF["R" + dof]] == pytest.approx(b.q_static[DOF["L" + dof]], abs=1e-12)


def test_missing_required_marker_is_a_clear_error():
    t = standing_trial()
    markers = {k: v for k, v in t.markers.items() if k != "RASIS"}
    with pytest.raises(InputError, match="lacks the marker\\(s\\) RASIS"):
        calibrate_static(t.with_markers(markers), SUBJECT)


def test_no_trunk_markers_disables_trunk_dofs():
    model = calibrate_static(standing_trial(trunk=False), SUBJECT)
    assert not model.dof_active[6:9].any() and model.dof_active[9:].all()
    assert "not tracked" in model.calibration["methods"]["trunk"]


def test_extra_markers_assigned_automatically_or_by_the_map():
    t = standing_trial()
    markers = dict(t.markers)
    markers["RTH1"] = np.tile([0.03, -0.12, 0.70], (len(t.time), 1))      # on the right thigh
    markers["CLUSTER9"] = np.tile([0.05, -0.10, 0.30], (len(t.time), 1))  # on the right shank
    auto = calibrate_static(t.with_markers(markers), SUBJECT)
    seg = dict(zip(auto.marker_names, auto.marker_segment))
    assert seg["RTH1"] == 3 and seg["CLUSTER9"] == 5
    mapped = calibrate_static(t.with_markers(markers), SUBJECT, extra_segments={"RTH1": "Pelvis"})
    assert dict(zip(mapped.marker_names, mapped.marker_segment))["RTH1"] == 0


def test_chord_centre_is_on_the_thales_circle_in_the_wand_plane():
    from gaittool.model.calibrate import chord_centre
    lateral, proximal, wand = np.array([0.0, -0.1, 0.5]), np.array([0.02, 0.0, 0.9]), np.array([0.05, -0.12, 0.7])
    j = chord_centre(wand, proximal, lateral, 0.057, medial=np.array([0.0, 1.0, 0.0]))
    assert np.linalg.norm(j - lateral) == pytest.approx(0.057, abs=1e-12)     # half width + radius
    assert (j - lateral) @ (proximal - j) == pytest.approx(0.0, abs=1e-12)      # right angle at J
    normal = np.cross(wand - lateral, proximal - lateral)
    assert (j - lateral) @ normal == pytest.approx(0.0, abs=1e-12)              # in the wand plane
    assert j[1] > lateral[1]                                                    # medial side


def _wand_trial(degrees: float) -> Trial:
    """Standing trial without medial markers, thigh markers rotated ``degrees`` internally (anteriorly)."""
    markers = standing_markers(trunk=False, medial=False)
    a = np.radians(degrees)
    for s, sign in (("R", 1.0), ("L", -1.0)):
        markers[f"{s}LTHI"] = markers[f"{s}LEK"] + np.array([0.1 * np.sin(a), -sign * 0.1 * np.cos(a), 0.22])
    return Trial(markers={k: np.tile(v, (20, 1)) for k, v in markers.items()}, rate=100.0, source="wand.c3d")


def test_pig_convention_rotates_the_knee_centre_with_the_thigh_wand():
    # PiG's knee centre turns with the thigh wand (half width + radius = 57 mm from LEK, issue 17's
    # cadop static: 48 mm posterior); the manual's centre stays horizontally medial to LEK
    hbm = calibrate_static(_wand_trial(30), SUBJECT)
    straight, rotated = (calibrate_static(_wand_trial(d), SUBJECT, convention="pig") for d in (0, 30))
    assert rotated.calibration["methods"]["Rknee"].startswith("Plug-in Gait chord")
    lek = standing_markers()["RLEK"]
    kjc = {name: np.array(m.calibration["joint_centres_static"]["RKJC"]) for name, m in
           (("hbm", hbm), ("straight", straight), ("rotated", rotated))}
    assert kjc["hbm"][0] == pytest.approx(lek[0], abs=1e-9)
    assert np.linalg.norm(kjc["rotated"] - lek) == pytest.approx(0.057, abs=1e-9)
    # a 30 deg wand rotation moves the centre posteriorly by ~57 mm x (sin 30 deg) x cos(hip-knee tilt)
    assert -0.035 < kjc["rotated"][0] - kjc["straight"][0] < -0.020
    # the knee reads straighter with the posterior knee centre
    assert np.degrees(rotated.q_static[15]) < np.degrees(straight.q_static[15]) - 2.0


def test_pig_convention_needs_the_wand_markers():
    trial = standing_trial(medial=False)
    del trial.markers["RLSHA"]
    with pytest.raises(InputError, match="RLSHA"):
        calibrate_static(trial, SUBJECT, convention="pig")
    with pytest.raises(InputError, match="angle convention"):
        calibrate_static(standing_trial(), SUBJECT, convention="vicon")


def test_session_option_selects_the_pig_convention_and_recalibrates(tmp_path):
    from gaittool.io.c3d import write_c3d
    from gaittool.pipeline import calibrate_session

    write_c3d(tmp_path / "static.c3d", _wand_trial(30))
    subject = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in SUBJECT.items())
    toml = tmp_path / "session.toml"
    toml.write_text(f"[subject]\n{subject}[trials]\nstatic = \"static.c3d\"\n")
    default, _, ran = calibrate_session(tmp_path)
    assert ran and default.calibration["methods"]["Rknee"] == "knee width"
    toml.write_text(toml.read_text() + '[options]\nangle_convention = "pig"\n')
    pig, _, ran = calibrate_session(tmp_path)
    assert ran and pig.calibration["methods"]["Rknee"].startswith("Plug-in Gait chord")
    toml.write_text(toml.read_text().replace('"pig"', '"nexus"'))
    with pytest.raises(InputError, match="'hbm', 'pig'"):
        calibrate_session(tmp_path)
