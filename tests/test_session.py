"""session.toml parsing and session discovery."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.io.c3d import write_c3d
from gaittool.io.trial import Trial
from gaittool.session import load_session, parse_session_toml


def test_full_toml(tmp_path):
    f = tmp_path / "session.toml"
    f.write_text('[subject]\nmass = 72.5\nheight = 1.78\nsex = "female"\nleft_knee_width = 0.1\nbirth_date = 1990-05-17\n'
                 '[trials]\nstatic = "s.c3d"\nwalking = ["a.c3d"]\n[filter]\ncutoff_hz = 8\n[frame]\nvertical = "y"\n'
                 '[labels]\n"KNEE_L" = "LLEK"\n[options]\nhip_method = "functional"\nmuscles = false\n')
    c = parse_session_toml(f)
    assert (c.subject.mass, c.subject.height, c.subject.sex, c.subject.left_knee_width) == (72.5, 1.78, "female", 0.1)
    assert c.subject.birth_date == "1990-05-17"
    assert c.trials.walking == ("a.c3d",) and c.filter.cutoff_hz == 8.0 and c.filter.mode == "zero-lag"
    assert c.frame.vertical == "y" and c.labels == {"KNEE_L": "LLEK"}
    assert c.options.hip_method == "functional" and c.options.muscles is False


def test_typo_names_the_closest_key(tmp_path):
    f = tmp_path / "session.toml"
    f.write_text("[subject]\nmas = 70\n")
    with pytest.raises(InputError, match=r"session\.toml: has an unknown key 'mas' in \[subject\]; did you mean 'mass'\.$"):
        parse_session_toml(f)
    f.write_text("[subjet]\nmass = 70\n")
    with pytest.raises(InputError, match="did you mean 'subject'"):
        parse_session_toml(f)


@pytest.mark.parametrize("body, match", [
    ("[subject]\nmass = -70\n", r"mass = -70, outside the plausible range"),
    ("[subject]\nheight = 178\n", r"height = 178, outside .* \(SI units, not mm or cm\)"),
    ('[subject]\nsex = "m"\n', r"use one of 'male', 'female'"),
    ("[options]\nmuscles = 1\n", r"not true or false"),
    ('[frame]\nvertical = "up"\n', r"\[frame\] vertical: has the axis 'up', which is not one of x, y, z"),
])
def test_bad_values(tmp_path, body, match):
    f = tmp_path / "session.toml"
    f.write_text(body)
    with pytest.raises(InputError, match=match):
        parse_session_toml(f)


def _c3d(path, subject):
    T = 5
    m = {"LASIS": np.tile([0.1, 0.12, 0.95], (T, 1)), "LHEE": np.tile([0.0, 0.1, 0.05], (T, 1))}
    write_c3d(path, Trial(markers=m, rate=100.0, subject=subject))


def test_discovery_fill_and_conflicts(tmp_path):
    _c3d(tmp_path / "Static01.c3d", {"mass": 80.0, "height": 1.80, "left_knee_width": 0.11})
    for n in ("Walk01.c3d", "Walk02.c3d", "Hip_Star_L.c3d", "Knee_R.c3d", "ClinicalGait__1.c3d"):
        _c3d(tmp_path / n, {})
    (tmp_path / "session.toml").write_text("[subject]\nmass = 75.0\nheight = 1.80\n")
    s = load_session(tmp_path)
    assert s.static.name == "Static01.c3d"
    assert s.functional_hip_left.name == "Hip_Star_L.c3d" and s.functional_hip_right is None
    assert s.functional_knee_right.name == "Knee_R.c3d"
    assert [p.name for p in s.walking] == ["ClinicalGait__1.c3d", "Walk01.c3d", "Walk02.c3d"]
    assert s.subject["mass"] == 75.0 and s.subject["left_knee_width"] == pytest.approx(0.11)
    assert s.conflicts == ["subject mass: session.toml says 75, Static01.c3d says 80 (session.toml used)"]
    assert s.out_dir == tmp_path.resolve() / "gaittool"


def test_named_trial_must_exist(tmp_path):
    (tmp_path / "session.toml").write_text('[trials]\nstatic = "nope.c3d"\n')
    with pytest.raises(InputError, match="names the static trial 'nope.c3d'"):
        load_session(tmp_path)


def test_segments_table_assigns_extra_markers(tmp_path):
    from gaittool.session import parse_session_toml
    p = tmp_path / "session.toml"
    p.write_text('[segments]\n"RTH1" = "RFemur"\n')
    assert parse_session_toml(p).segments == {"RTH1": "RFemur"}
    p.write_text('[segments]\n"RTH1" = "RFemr"\n')
    with pytest.raises(InputError, match="unknown segment 'RFemr'; use 'RFemur'"):
        parse_session_toml(p)


# ---------------------------------------------------------------- sessions with what a lab has

import shutil  # noqa: E402

from gaittool.io.read import read_trial  # noqa: E402
from gaittool.simulate.session import SessionSpec, simulate_session  # noqa: E402

SIM_HEIGHT, SIM_MASS = 1.68, 64.0


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """A simulated session (static, four functional trials, one walk) of known height and mass."""
    folder = tmp_path_factory.mktemp("sim")
    simulate_session(folder, SessionSpec(seed=3, n_walks=1, walk_duration=3.0, height=SIM_HEIGHT, mass=SIM_MASS))
    return folder


def _renamed(sim, dest, names: dict, toml: str = ""):
    dest.mkdir()
    for src, dst in names.items():
        shutil.copy(sim / src, dest / dst)
    if toml:
        (dest / "session.toml").write_text(toml)
    return dest


def test_roles_by_content_with_odd_names(sim, tmp_path):
    folder = _renamed(sim, tmp_path / "s", {"static.c3d": "FunctionalStatic.c3d", "hip_right.c3d": "capture01.c3d",
                                            "knee_left.c3d": "capture02.c3d", "walk01.c3d": "capture03.c3d"})
    s = load_session(folder)
    assert s.static.name == "FunctionalStatic.c3d"                     # a name with two role words: content decides
    assert s.functional_hip_right.name == "capture01.c3d" and s.functional_hip_left is None
    assert s.functional_knee_left.name == "capture02.c3d" and s.functional_knee_right is None
    assert [p.name for p in s.walking] == ["capture03.c3d"]
    taken = {n.split(" ")[0]: n for n in s.notes}
    assert "taken as the static trial by its content" in taken["FunctionalStatic.c3d"]
    assert "taken as the R functional hip trial" in taken["capture01.c3d"]
    assert "taken as the L functional knee trial" in taken["capture02.c3d"]
    assert "taken as a walking trial" in taken["capture03.c3d"]


def test_height_estimated_from_the_static_within_two_percent(sim, tmp_path):
    from dataclasses import replace

    folder = _renamed(sim, tmp_path / "s", {"walk01.c3d": "walk01.c3d"}, f"[subject]\nmass = {SIM_MASS}\n")
    write_c3d(folder / "static.c3d", replace(read_trial(sim / "static.c3d"), subject={}))   # no height in the file
    s = load_session(folder)
    # the simulator builds its legs from Winter's proportions, the estimate inverts them (docs/decisions.md)
    assert s.subject["height"] == pytest.approx(SIM_HEIGHT, rel=0.02)
    assert s.estimates["height"]["value"] == s.subject["height"]
    assert s.warnings[0].startswith(f"height {s.subject['height']:.3f} m estimated from the thigh + shank length")
    assert "give [subject] height in session.toml" in s.warnings[0]


def _on_plates(static_path, dest, mass):
    """The simulated static standing on two type-2 plates, one under each foot, loaded with m g."""
    from gaittool.io.trial import ForcePlate
    from gaittool.simulate.session import plate_channels

    t = read_trial(static_path)
    ratio, T = 10, t.n_frames
    plates = []
    for s in "RL":
        heel, toe = np.nanmedian(t.markers[f"{s}HEE"], 0), np.nanmedian(t.markers[f"{s}MT2"], 0)
        cx, cy = 0.5 * (heel[0] + toe[0]), 0.5 * (heel[1] + toe[1])
        corners = np.array([[cx + 0.25, cy - 0.15, 0], [cx - 0.25, cy - 0.15, 0], [cx - 0.25, cy + 0.15, 0],
                            [cx + 0.25, cy + 0.15, 0]])
        Ta = T * ratio
        force = np.zeros((Ta, 1, 3))
        force[:, 0, 2] = 0.5 * mass * 9.80665 * (1 + 0.01 * np.sin(np.arange(Ta) / 50.0))   # gentle sway
        cop = np.tile([[cx, cy, 0.0]], (Ta, 1, 1))
        ch = plate_channels(corners, np.array([0, 0, -0.04]), force, cop, np.zeros((Ta, 1)))
        plates.append(ForcePlate(type=2, corners=corners, origin=np.array([0, 0, -0.04]), channels=ch,
                                 analog_rate=t.rate * ratio, units=("N", "N", "N", "Nm", "Nm", "Nm"), name=s))
    from dataclasses import replace
    write_c3d(dest, replace(t, force_plates=tuple(plates), analog_rate=t.rate * ratio, subject={}))


def test_mass_from_the_plates_under_the_static(sim, tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    _on_plates(sim / "static.c3d", folder / "static.c3d", SIM_MASS)
    shutil.copy(sim / "walk01.c3d", folder / "walk01.c3d")
    (folder / "session.toml").write_text(f"[subject]\nheight = {SIM_HEIGHT}\n")
    s = load_session(folder)
    assert s.subject["mass"] == pytest.approx(SIM_MASS, rel=0.005)
    assert s.warnings[0].startswith(f"body mass {SIM_MASS:.1f} kg estimated from the mean vertical force 628 N")
    # the same static beside the plates (one foot off) gives no estimate
    from gaittool.dynamics.bodyweight import mass_from_plates
    t = read_trial(folder / "static.c3d")
    shifted = {k: v + np.array([0.0, 0.5, 0.0]) if k.startswith("L") else v for k, v in t.markers.items()}
    assert mass_from_plates(t.with_markers(shifted)) is None


def test_files_left_out_are_named(tmp_path):
    _c3d(tmp_path / "static1.c3d", {})
    _c3d(tmp_path / "static2.c3d", {})
    _c3d(tmp_path / "walk01.c3d", {})
    (tmp_path / "walk02.c3d").symlink_to(tmp_path / "gone.c3d")
    (tmp_path / "record-module-001.txt").write_text("Time\tLeftBeltSpeed\tRightBeltSpeed\n1.0\t1.2\t1.2\n")
    s = load_session(tmp_path)
    assert s.static.name == "static1.c3d" and [p.name for p in s.walking] == ["walk01.c3d"]
    assert s.notes == [
        "record-module-001.txt left out: a D-Flow record-module file (belt speeds and events, no markers)",
        f"walk02.c3d left out: a symbolic link to {tmp_path / 'gone.c3d'}, which does not exist",
        "static2.c3d left out: a second static trial (static1.c3d is used); name the one to use in session.toml "
        "[trials] static"]


def test_symlinked_trials_keep_their_own_names(tmp_path):
    src = tmp_path / "elsewhere"
    src.mkdir()
    _c3d(src / "Static_trial.c3d", {})
    _c3d(src / "Movement_trial.c3d", {})
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "walk.c3d").symlink_to(src / "Static_trial.c3d")        # the link's name says walking
    (folder / "cal.c3d").symlink_to(src / "Movement_trial.c3d")
    s = load_session(folder)
    assert s.static == folder.resolve() / "cal.c3d" and s.walking == (folder.resolve() / "walk.c3d",)


def test_belt_speed_key(tmp_path):
    from gaittool.session import with_belt_speed

    p = tmp_path / "session.toml"
    p.write_text("[treadmill]\nbelt_speed = 0.49\n")
    c = parse_session_toml(p)
    assert c.treadmill.belt_speed == 0.49
    t = Trial(markers={"LHEE": np.zeros((4, 3))}, rate=100.0)
    assert with_belt_speed(t, c).belt_speeds["belt"].tolist() == [0.49] * 4
    own = Trial(markers={"LHEE": np.zeros((4, 3))}, rate=100.0, belt_speeds={"left": np.ones(4)})
    assert with_belt_speed(own, c).belt_speeds.keys() == {"left"}      # the file's own belt speeds win
    p.write_text("[treadmill]\nbelt_speed = 490\n")
    with pytest.raises(InputError, match=r"belt_speed = 490, outside the plausible range \(0.0, 10.0\] m/s"):
        parse_session_toml(p)


def test_extra_marker_moves_to_the_segment_it_moves_with(sim):
    """A marker halfway between RLSHA and RLM rides on the shank; pinned on the femur by the static
    assignment, rigidity across the walk moves it to the shank."""
    import warnings as _w

    from gaittool.model.calibrate import calibrate_static
    from gaittool.model.extra_markers import assign_by_rigidity

    def with_x(t):
        return t.with_markers({**t.markers, "XSH": 0.5 * (t.markers["RLSHA"] + t.markers["RLM"])})

    static, walk = with_x(read_trial(sim / "static.c3d")), with_x(read_trial(sim / "walk01.c3d"))
    with _w.catch_warnings():
        _w.simplefilter("ignore")
        model = calibrate_static(static, {"mass": SIM_MASS, "height": SIM_HEIGHT}, extra_segments={"XSH": "RFemur"})
    a = assign_by_rigidity(model, [walk])["XSH"]
    assert a["static_segment"] == "RFemur" and a["segment"] == "RShank"
    assert a["rigidity_mm"]["RShank"] < 3.0 and a["rigidity_mm"]["RFemur"] > 3 * a["rigidity_mm"]["RShank"]
    assert a["method"] == "rigidity (moves with RShank, not with RFemur as the static pose suggests)"
