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
