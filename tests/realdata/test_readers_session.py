"""Sessions over the real recordings: discovery by name, subject values from the static C3D, conflicts."""
from __future__ import annotations

import pytest

from gaittool.session import load_session
from tests.conftest import shared_file


def test_vicon_session_discovery_and_subject():
    folder = shared_file("cadop-pyCGM")
    s = load_session(folder)
    assert s.static.name == "Static_trial.c3d"
    assert [p.name for p in s.walking] == ["Movement_trial.c3d"]      # the .csv and .vsk are not trials
    for k, v in {"mass": 85.0, "height": 1.679, "left_knee_width": 0.144, "right_ankle_width": 0.089}.items():
        assert s.subject[k] == pytest.approx(v)
    assert s.conflicts == []


def test_toml_values_win_and_conflicts_are_reported(tmp_path):
    static = shared_file("cadop-pyCGM", "Static_trial.c3d")
    walk = shared_file("cadop-pyCGM", "Movement_trial.c3d")
    (tmp_path / "session.toml").write_text(
        f'[subject]\nmass = 80.0\nheight = 1.679\nsex = "male"\n[trials]\nstatic = "{static}"\nwalking = ["{walk}"]\n')
    s = load_session(tmp_path / "session.toml")
    assert s.static == static.resolve() and s.walking == (walk.resolve(),)
    assert s.subject["mass"] == 80.0 and s.subject["sex"] == "male"
    assert s.subject["left_leg_length"] == pytest.approx(0.877)        # filled from PROCESSING
    assert s.conflicts == ["subject mass: session.toml says 80, Static_trial.c3d says 85 (session.toml used)"]
    assert s.out_dir == tmp_path.resolve() / "gaittool"


def test_fukuchi_static_and_treadmill_walk_share_up_and_forward():
    s = load_session(shared_file("fukuchi-wbds"))
    from gaittool.io.read import read_trial

    st, wk = read_trial(s.static), read_trial(s.walking[0])
    assert (st.rotation == wk.rotation).all()                           # Y-up, both facing file +X


# ------------------------------------------------- real sessions with what a lab has (issue 15 part 3)

OPENSIM = ("opensim", "opensim-models", "Pipelines", "Gait2392_Simbody")


def _linked(folder, files: dict):
    """A session folder of symbolic links {link name: real file} (the real data are read-only)."""
    folder.mkdir()
    for name, target in files.items():
        (folder / name).symlink_to(target)
    return folder


def _opensim(tmp_path):
    return _linked(tmp_path / "opensim", {n: shared_file(*OPENSIM, n) for n in
                                         ("subject01_static.trc", "subject01_walk1.trc", "subject01_walk1_grf.mot")})


def _vicon_functional_static(tmp_path):
    return _linked(tmp_path / "vicon", {"FunctionalStatic.c3d": shared_file("cadop-pyCGM", "Static_trial.c3d"),
                                        "Movement_trial.c3d": shared_file("cadop-pyCGM", "Movement_trial.c3d")})


def test_vicon_static_named_functional_static_is_found_by_content(tmp_path):
    s = load_session(_vicon_functional_static(tmp_path))
    assert s.static.name == "FunctionalStatic.c3d" and [p.name for p in s.walking] == ["Movement_trial.c3d"]
    assert s.notes[0].startswith("FunctionalStatic.c3d taken as the static trial by its content (pelvis moves over 0.01 m")
    assert s.subject["mass"] == 85.0 and s.warnings == []


@pytest.mark.parametrize("parts, height, rel", [
    (OPENSIM + ("subject01_static.trc",), 1.8034, 0.01),       # Setup_Scale.xml: 1803.4 mm (head-top marker)
    (("fukuchi-wbds", "WBDS01static1.c3d"), 1.725, 0.06),      # Fukuchi 2018: 172.5 cm (lower-limb regression)
    (("cadop-pyCGM", "Static_trial.c3d"), 1.679, 0.02),        # PROCESSING:Height 1679 mm
    (("qualisys-cgm2", "ClinicalGaitExample__Static_CGM2_1.c3d"), 1.76, 0.02),   # session.xml: 1.76 m
])
def test_height_estimate_on_real_statics(parts, height, rel):
    from gaittool.io.read import read_trial
    from gaittool.model.stature import estimate_stature

    t = read_trial(shared_file(*parts))
    e = estimate_stature(t, {k: v for k, v in t.subject.items() if k != "height"})
    assert e.height == pytest.approx(height, rel=rel)
    assert e.height < height      # every estimate here falls short of the stated stature (docs/decisions.md)


def test_opensim_session_needs_only_the_mass(tmp_path):
    folder = _opensim(tmp_path)
    (folder / "session.toml").write_text("[subject]\nmass = 72.6\n")
    s = load_session(folder)
    assert s.subject["height"] == pytest.approx(1.789, abs=0.001)
    assert [w.split(":")[0] for w in s.warnings[1:]] == ["LMT2 is taken from L.Toe.Tip", "RMT2 is taken from R.Toe.Tip"]


@pytest.mark.slow
def test_report_runs_on_opensim_with_only_the_mass_and_on_vicon_with_no_toml(tmp_path):
    import json

    from gaittool.pipeline import model_path, report_session

    folder = _opensim(tmp_path)
    (folder / "session.toml").write_text("[subject]\nmass = 72.6\n")
    assert report_session(folder).is_file()
    cal = json.loads(model_path(load_session(folder)).read_text())["calibration"]
    assert cal["warnings"][0].startswith("height 1.789 m estimated from the height of the head-top marker Top.Head")
    assert cal["subject_estimates"]["height"]["value"] == pytest.approx(1.789, abs=0.001)
    # the tutorial's thigh and shank clusters land on their segments, and rigidity across the walk confirms them
    seg = {m: a["segment"] for m, a in cal["extra_markers"].items()}
    assert {seg[f"{s}.{p}.{q}"] for s in "RL" for p in ("Thigh",) for q in ("Upper", "Front", "Rear")} == {"RFemur", "LFemur"}
    assert all(seg[f"{s}.Shank.{q}"] == f"{s}Shank" for s in "RL" for q in ("Upper", "Front", "Rear"))
    assert all(seg[f"{s}.Thigh.{q}"] == f"{s}Femur" for s in "RL" for q in ("Upper", "Front", "Rear"))
    assert all(max(a["rigidity_mm"].values()) > 5 * a["rigidity_mm"][a["segment"]]
               for a in cal["extra_markers"].values() if a["segment"])
    assert report_session(_vicon_functional_static(tmp_path)).is_file()


@pytest.mark.parametrize("session", ["opensim", "vicon", "fukuchi"])
def test_init_on_real_sessions(tmp_path, session):
    from typer.testing import CliRunner

    from gaittool.cli import app
    from gaittool.session import parse_session_toml

    folder = {"opensim": _opensim, "vicon": _vicon_functional_static,
              "fukuchi": lambda p: _linked(p / "fukuchi", {n: shared_file("fukuchi-wbds", n) for n in
                                                          ("WBDS01static1.c3d", "WBDS01walkT01.c3d")})}[session](tmp_path)
    r = CliRunner().invoke(app, ["init", str(folder)])
    assert r.exit_code == 0, r.output
    c = parse_session_toml(folder / "session.toml")
    todo = [ln for ln in r.output.splitlines() if ln.startswith("fill in")]
    if session == "vicon":      # mass and height are in the C3D: nothing to fill in
        assert todo == [] and "`gaittool report` can run on it as it is." in r.output
        assert c.trials.static == "FunctionalStatic.c3d"
    else:                       # no file gives the mass, and the static stands on no plate
        assert todo == [f"fill in {folder / 'session.toml'} line 6: write the body mass in kg (mass = 72.5) "
                        "and remove the '#'"]
        assert (folder / "session.toml").read_text().splitlines()[5].startswith("# mass =")
        assert c.subject.mass is None and c.subject.height is None    # the estimate stays an estimate
