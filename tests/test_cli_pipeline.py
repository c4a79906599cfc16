"""The CLI stages end to end on a small simulated session: outputs, caching, errors, no clobbering."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from gaittool.cli import main
from gaittool.simulate.effects import Effects
from gaittool.simulate.session import SessionSpec, simulate_session


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        simulate_session(folder, SessionSpec(seed=2, functional=False, n_walks=1, effects=Effects.none()))
    return folder


def test_calibrate_solve_events(session, capsys):
    assert main(["calibrate", str(session)]) == 0
    out = capsys.readouterr().out
    assert "model written" in out and "inter-HJC distance" in out
    assert main(["solve", str(session), "--no-muscles"]) == 0
    mox = session / "gaittool" / "walk01.mox"
    side = json.loads((session / "gaittool" / "walk01.gaittool.json").read_text())
    assert mox.is_file() and len(side["events"]) >= 8
    assert main(["events", str(session)]) == 0
    table = capsys.readouterr().out
    speed = side["parameters"]["walking_speed"][""][0]
    truth = float(np.load(session / "walk01.truth.npz")["st_walking_speed"])
    assert speed == pytest.approx(truth, rel=0.01)
    assert f"{speed:.2f}" in table and "Walking speed" in table


def test_second_solve_reuses_the_stage_cache(session):
    assert main(["solve", str(session), "--no-muscles"]) == 0
    cache = session / "gaittool" / "walk01.solve.npz"
    before = cache.stat().st_mtime_ns
    assert main(["solve", str(session), "--no-muscles"]) == 0
    assert cache.stat().st_mtime_ns == before


def test_failed_solve_keeps_the_good_results(session, tmp_path, capsys):
    import shutil
    copy = tmp_path / "s"
    shutil.copytree(session, copy)
    assert main(["solve", str(copy), "--no-muscles"]) == 0
    mox = copy / "gaittool" / "walk01.mox"
    good = mox.read_bytes()
    (copy / "walk01.c3d").write_bytes(b"truncated")
    capsys.readouterr()
    assert main(["solve", str(copy), "--no-muscles"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "walk01.c3d" in err and err.count("\n") == 1
    assert mox.read_bytes() == good


def test_session_without_static_trial_is_one_sentence(tmp_path, capsys):
    (tmp_path / "walk.c3d").write_bytes(b"x")
    assert main(["calibrate", str(tmp_path)]) == 2
    assert "has no static trial" in capsys.readouterr().err
