"""Template loading and validation."""
from __future__ import annotations

import pytest

from gaittool.errors import InputError
from gaittool.report.template import TEMPLATE_DIR, load_template, template_names


def test_bundled_templates():
    assert {"clinical", "summary"} <= set(template_names())
    clinical, summary = load_template("clinical"), load_template("summary")
    assert [p.title for p in clinical.pages] == ["Patient and session", "Spatio-temporal parameters", "Kinematics",
                                                 "Kinetics", "Ground reactions", "Muscle activations",
                                                 "Data quality"]
    assert len(summary.pages) < len(clinical.pages)
    knee = next(p for p in clinical.pages[2].panels if p.channel == "KneeFlex")
    assert (knee.kind, knee.sides, knee.statistic, knee.ylim, knee.normative) == ("angle", ("L", "R"), "mean_sd",
                                                                                  (-15.0, 75.0), True)
    assert all(p.kind == "moment" or p.kind == "power" for p in clinical.pages[3].panels)
    assert [p.channel for p in clinical.pages[4].panels] == ["Vertical", "AnteriorPosterior", "MedioLateral"]
    assert {p.kind for p in clinical.pages[4].panels} == {"grf"}
    assert load_template(TEMPLATE_DIR / "summary.toml").pages == summary.pages


def _write(tmp_path, body):
    path = tmp_path / "t.toml"
    path.write_text(body)
    return path


def test_unknown_channel_named(tmp_path):
    path = _write(tmp_path, '[[page]]\ntitle = "K"\npanel = [{ channel = "KneeFlexion", kind = "angle" }]\n')
    with pytest.raises(InputError) as err:
        load_template(path)
    msg = str(err.value)
    assert "KneeFlexion" in msg and str(path) in msg and "did you mean 'KneeFlex'" in msg


def test_unknown_muscle_and_kind(tmp_path):
    with pytest.raises(InputError, match="unknown activation channel 'soleus_x'"):
        load_template(_write(tmp_path, '[[page]]\ntitle = "M"\npanel = [{ channel = "soleus_x", kind = "activation" }]\n'))
    with pytest.raises(InputError, match="unknown kind 'angles'"):
        load_template(_write(tmp_path, '[[page]]\ntitle = "M"\npanel = [{ channel = "KneeFlex", kind = "angles" }]\n'))
    # a pelvis DOF has no moment: the pelvis loads are residuals
    with pytest.raises(InputError, match="unknown moment channel 'PelvicTilt'"):
        load_template(_write(tmp_path, '[[page]]\ntitle = "M"\npanel = [{ channel = "PelvicTilt", kind = "moment" }]\n'))


@pytest.mark.parametrize("body, match", [
    ('titel = "x"\n[[page]]\ntitle = "a"\n', "unknown key 'titel'.*did you mean 'title'"),
    ('[[page]]\ntitle = "a"\ncolums = 2\n', "page 1 has unknown key 'colums'.*'columns'"),
    ('[[page]]\ntitle = "a"\ntables = ["spatiotemporal", "qualiti"]\n', "unknown key 'qualiti'.*'quality'"),
    ('[[page]]\ntitle = "a"\npanel = [{ channel = "KneeFlex", ylim = [5, 1] }]\n', "ylim"),
    ('[[page]]\ntitle = "a"\npanel = [{ channel = "KneeFlex", sides = ["X"] }]\n', "sides"),
    ('[[page]]\ntitle = "a"\npanel = [{ channel = "KneeFlex", statistic = "median" }]\n', "statistic 'median'"),
    ('[[page]]\ntitle = "a"\npanel = [{ channel = "KneeFlex", colour = "red" }]\n', "unknown key 'colour'"),
    ('[[page]]\n', "page 1 has no title"),
    ('name = "x"\n', "no \\[\\[page\\]\\]"),
    ('[[page]\n', "not valid TOML"),
])
def test_bad_templates(tmp_path, body, match):
    with pytest.raises(InputError, match=match):
        load_template(_write(tmp_path, body))


def test_unknown_name():
    with pytest.raises(InputError, match="clinical, summary"):
        load_template("clinicl")
