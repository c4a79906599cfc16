"""session.toml [treadmill] enabled steers the plate assignment and the gait analysis alike; without
it both follow the one auto-detection (gait/parameters.is_treadmill), made once per trial."""
from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import gaittool.dynamics.forceplates as forceplates
import gaittool.gait.parameters as parameters
from gaittool.pipeline import _read, calibrate_session, session_options, solve_trial, trial_on_treadmill
from gaittool.session import load_session

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "overground"
SUBJECT = "\n".join(line for line in (SAMPLE / "session.toml").read_text().splitlines()
                    if line.startswith(("name", "mass", "height", "sex", "marker_diameter", "left_", "right_")))


def _session(tmp_path, treadmill_toml: str):
    for name in ("static.c3d", "walk01.c3d"):
        shutil.copy(SAMPLE / name, tmp_path / name)
    (tmp_path / "session.toml").write_text(f'[subject]\n{SUBJECT}\n\n[trials]\nstatic = "static.c3d"\n'
                                           f'walking = ["walk01.c3d"]\n\n[treadmill]\n{treadmill_toml}\n')
    return load_session(tmp_path)


def _solve_spied(session, monkeypatch):
    """Solve the walking trial; return what the plate assignment and the gait analysis were told."""
    seen = {}
    real_grf, real_gait = forceplates.ground_reactions, parameters.analyse_gait

    def grf(*args, **kwargs):
        seen["plates_by_belt"] = kwargs["assign_by_belt"]
        return real_grf(*args, **kwargs)

    def gait(*args, **kwargs):
        seen["gait_treadmill"] = kwargs["treadmill"]
        return real_gait(*args, **kwargs)

    monkeypatch.setattr(forceplates, "ground_reactions", grf)
    monkeypatch.setattr(parameters, "analyse_gait", gait)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, mfile, _ = calibrate_session(session)
        out = solve_trial(session, model, mfile, session.walking[0],
                          options=session_options(session, muscles=False))
    return seen, out


def test_auto_detection_says_overground_for_the_overground_sample(tmp_path):
    session = _session(tmp_path, "")
    trial = _read(session, session.walking[0])
    assert not parameters.is_treadmill(trial.markers, rate_hz=trial.rate, belt_speeds=trial.belt_speeds)
    assert trial_on_treadmill(session, trial) is False


def test_toml_treadmill_wins_over_an_overground_detection(tmp_path, monkeypatch):
    seen, out = _solve_spied(_session(tmp_path, "enabled = true"), monkeypatch)
    assert seen == {"plates_by_belt": True, "gait_treadmill": True}
    # the gait analysis acted on it: a treadmill trial without belt speed gets one estimated
    assert any(n.startswith("treadmill trial without belt speed") for n in out.gait.notes)


def test_toml_overground_wins_over_a_treadmill_detection(tmp_path, monkeypatch):
    # a belt speed makes the auto-detection say treadmill; enabled = false overrules it
    session = _session(tmp_path, "enabled = false\nbelt_speed = 1.0")
    trial = _read(session, session.walking[0])
    assert parameters.is_treadmill(trial.markers, rate_hz=trial.rate, belt_speeds=trial.belt_speeds)
    seen, out = _solve_spied(session, monkeypatch)
    assert seen == {"plates_by_belt": False, "gait_treadmill": False}
    assert not any("treadmill" in n for n in out.gait.notes)
