"""The CLI stages end to end on a small simulated session: outputs, caching, errors, no clobbering."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from gaittool.cli import main
from gaittool.results.store import read_results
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
    fresh = read_results(session / "gaittool" / "walk01.mox")
    assert main(["solve", str(session), "--no-muscles"]) == 0
    assert cache.stat().st_mtime_ns == before
    reused = read_results(session / "gaittool" / "walk01.mox")   # the cached stages give the same results
    assert fresh.channels.keys() == reused.channels.keys()
    for label, ch in fresh.channels.items():
        np.testing.assert_array_equal(ch.data, reused.channels[label].data, err_msg=label)
    assert fresh.quality == reused.quality


def test_a_changed_muscle_model_is_not_served_from_the_cache(session, tmp_path, monkeypatch):
    """The stage cache's key holds the muscle model's hash: cached muscle forces of an older model
    (e.g. before the subtalar sign fix of 2026-12-18) are recomputed, not reused."""
    import shutil

    import gaittool.pipeline as pipeline
    copy = tmp_path / "s"
    shutil.copytree(session, copy)
    assert main(["solve", str(copy)]) == 0
    cache = copy / "gaittool" / "walk01.solve.npz"
    first = cache.stat().st_mtime_ns
    assert main(["solve", str(copy)]) == 0
    assert cache.stat().st_mtime_ns == first                        # same model: reused
    monkeypatch.setattr(pipeline, "muscle_model_hash", lambda: "0" * 64)
    assert main(["solve", str(copy)]) == 0
    assert cache.stat().st_mtime_ns > first                         # another model: solved again


def test_changed_mass_properties_are_not_served_from_the_cache(session, tmp_path, monkeypatch):
    """The stage cache's key holds the model's mass properties as computed now: a model file calibrated
    before the foot's de Leva length (2026-12-25) has the same bytes but other dynamics, so it is solved again."""
    import shutil

    import gaittool.pipeline as pipeline
    copy = tmp_path / "s"
    shutil.copytree(session, copy)
    assert main(["solve", str(copy), "--no-muscles"]) == 0
    cache = copy / "gaittool" / "walk01.solve.npz"
    first = cache.stat().st_mtime_ns
    assert main(["solve", str(copy), "--no-muscles"]) == 0
    assert cache.stat().st_mtime_ns == first                        # same mass properties: reused
    monkeypatch.setattr(pipeline, "mass_properties_hash", lambda model: "0" * 64)
    assert main(["solve", str(copy), "--no-muscles"]) == 0
    assert cache.stat().st_mtime_ns > first                         # other mass properties: solved again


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


def test_events_prints_each_note_once_and_json_matches_the_sidecar(session, capsys):
    assert main(["solve", str(session), "--no-muscles", "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["events", str(session)]) == 0
    cap = capsys.readouterr()
    side = json.loads((session / "gaittool" / "walk01.gaittool.json").read_text())
    notes = side["quality"]["notes"]
    assert notes and all(cap.out.count(n) == 1 for n in notes) and not any(n in cap.err for n in notes)
    assert main(["events", str(session), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema_version"] == 1 and doc["command"] == "events" and doc["session"] == str(session)
    (trial,) = doc["trials"]
    assert trial["trial"] == "walk01" and trial["notes"] == notes and trial["rate_hz"] == 100.0
    assert [(e["side"], e["label"], e["method"]) for e in trial["events"]] == [
        (e["side"], e["label"], e["method"]) for e in side["events"]]
    assert [e["time"] for e in trial["events"]] == pytest.approx([e["time"] for e in side["events"]], abs=1e-9)
    speed = trial["parameters"]["walking_speed"]
    assert speed["unit"] == "m/s" and speed["both"]["mean"] == pytest.approx(side["parameters"]["walking_speed"][""][0])
    assert len(trial["cycles"]) == len(side["cycles"])


def test_solve_json_reports_the_fit_in_si_units(session, capsys):
    assert main(["solve", str(session), "--no-muscles", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["command"] == "solve" and doc["options"]["muscles"] is False
    (trial,) = doc["trials"]
    assert trial["frames"] == len(np.load(session / "walk01.truth.npz")["time"])
    assert 0 < trial["marker_rms_m"]["mean"] <= trial["marker_rms_m"]["max"] < 0.02   # metres: a few mm
    assert trial["largest_reserve_nm"] is None and trial["valid_cycles"]["total"] == len(trial["cycles"])


def test_disagreement_is_a_sentence():
    from gaittool.commands.events import describe_disagreement

    d = ("L", "Foot Off", 1.8954305022831048, ("plate", "velocity"), -3.78)
    assert describe_disagreement(d, 100.0) == (
        "Left foot off at 1.895 s: velocity puts it 3.8 frames (38 ms) earlier than plate.")
    assert describe_disagreement(("R", "Foot Strike", 0.5, ("file", "zeni"), 2.0), 200.0) == (
        "Right foot strike at 0.500 s: zeni puts it 2.0 frames (10 ms) later than file.")


def test_second_report_leaves_the_pdf_as_it_is(session, capsys):
    import hashlib

    assert main(["report", str(session), "--template", "summary"]) == 0
    from gaittool.pipeline import default_report_path
    from gaittool.session import load_session

    pdf = default_report_path(load_session(session))
    assert pdf.name == f"{load_session(session).subject['name']}_{session.name}_report.pdf"
    assert capsys.readouterr().out == f"wrote {pdf}\n"
    first, stamp = hashlib.sha256(pdf.read_bytes()).hexdigest(), pdf.stat().st_mtime_ns
    assert main(["report", str(session), "--template", "summary", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reports"] == [{"session": str(session), "status": "up to date", "pdf": str(pdf), "error": None}]
    assert hashlib.sha256(pdf.read_bytes()).hexdigest() == first and pdf.stat().st_mtime_ns == stamp
    from gaittool.pipeline import report_session   # the library call (batch, terminal UI) skips it too
    assert report_session(session, template="summary") == pdf and pdf.stat().st_mtime_ns == stamp
    # another template is a change: the report is made again
    assert main(["report", str(session), "--template", "clinical", "-q"]) == 0
    assert capsys.readouterr().out == "" and pdf.stat().st_mtime_ns != stamp
