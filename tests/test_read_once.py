"""Each fact once per run: the static trial is read once (load_session's read is the one calibration
uses), and the up-to-date test loads the model and hashes the shared inputs once for all trials."""
from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

import gaittool.io.trial
import gaittool.model.modelfile as modelfile
import gaittool.pipeline as pipeline
from gaittool.session import load_session

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "overground"


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """The overground sample, solved once (no muscles)."""
    folder = tmp_path_factory.mktemp("once")
    for f in SAMPLE.iterdir():
        if f.suffix in (".c3d", ".toml"):
            shutil.copy(f, folder / f.name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        session = load_session(folder)
        pipeline.solve_session(session, options=pipeline.session_options(session, muscles=False))
    return folder


def test_calibration_uses_the_static_read_by_load_session(solved, tmp_path, monkeypatch):
    shutil.copytree(solved, tmp_path / "s")
    session = load_session(tmp_path / "s")
    assert session.static_trial is not None and Path(session.static_trial.source) == session.static
    read = []
    real = pipeline.read_trial
    monkeypatch.setattr(pipeline, "read_trial", lambda path, **kw: read.append(Path(path)) or real(path, **kw))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pipeline.calibrate_session(session, force=True)
    assert read and session.static not in read          # the functional trials are read, the static is not


def test_up_to_date_loads_the_model_and_hashes_it_once_for_all_trials(solved, monkeypatch):
    session = load_session(solved)
    options = pipeline.session_options(session, muscles=False)
    loads, hashed = [], []
    real_load, real_hash = modelfile.load_model, pipeline.file_hash
    monkeypatch.setattr(modelfile, "load_model", lambda p: loads.append(p) or real_load(p))
    monkeypatch.setattr(pipeline, "file_hash", lambda p: hashed.append(Path(p)) or real_hash(p))
    current = pipeline.trials_up_to_date(session, options)
    assert len(session.walking) == 2 and current == {p: True for p in session.walking}
    assert len(loads) == 1
    assert hashed.count(pipeline.model_path(session)) == 1 and hashed.count(session.folder / "session.toml") == 2
    # (session.toml twice: once among the calibration inputs, once among the trials' shared inputs)


def test_a_changed_option_makes_every_trial_stale(solved):
    session = load_session(solved)
    current = pipeline.trials_up_to_date(session, pipeline.session_options(session, muscles=False, cutoff_hz=5.0))
    assert current == {p: False for p in session.walking}
    assert pipeline.trial_is_up_to_date(session, session.walking[0], pipeline.session_options(session, muscles=False))
