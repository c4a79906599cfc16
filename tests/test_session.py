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
