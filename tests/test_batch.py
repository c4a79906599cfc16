"""Batch runs over a folder of sessions with an injected per-session stage (the real one is the pipeline's)."""
from __future__ import annotations

import datetime as dt
import json
import os
from pathlib import Path

import pytest

import gaittool.batch as batch
from gaittool.batch import SUMMARY_FILE, find_sessions, run_batch
from gaittool.cli import main
from gaittool.errors import InputError


def fake_stage(session, *, template, normative, force, progress):
    """Stand-in for pipeline.report_session: fails on a session holding CORRUPT, crashes on CRASH."""
    session = Path(session)
    progress("reading trials", 0.1)
    if (session / "CORRUPT").exists():
        raise InputError(session / "walk01.c3d", "is not a C3D file (bad header)", "re-export it")
    if (session / "CRASH").exists():
        os._exit(11)  # a worker dying in native code
    if (session / "NOSTATIC").exists():
        raise InputError(session, "has no static trial", "name it in session.toml [trials] static")
    out = session / "gaittool" / f"report-{template}.pdf"
    out.parent.mkdir(exist_ok=True)
    out.write_bytes(b"%PDF-1.4 fake")
    progress("report written", 1.0)
    return out


def fake_up_to_date(session, *, template, normative=None):
    """Up to date when the report exists and is newer than every input file of the session."""
    session = Path(session)
    pdf = session / "gaittool" / f"report-{template}.pdf"
    if not pdf.exists():
        return False
    return all(p.stat().st_mtime <= pdf.stat().st_mtime for p in session.iterdir() if p.is_file())


def _lab(tmp_path, n=4, corrupt=(2,), crash=(), visit="2026-12-01"):
    root = tmp_path / "lab"
    for i in range(n):
        s = root / f"patient{i}" / visit
        s.mkdir(parents=True)
        if i % 2:
            (s / "session.toml").write_text("[subject]\nmass = 70.0\n")
        else:
            (s / "Static 1.c3d").write_bytes(b"")
        (s / "walk01.c3d").write_bytes(b"")
        if i in corrupt:
            (s / "CORRUPT").write_text("")
        if i in crash:
            (s / "CRASH").write_text("")
    (root / "notes").mkdir()
    (root / "notes" / "walk_only.c3d").write_bytes(b"")   # trials but no static and no session.toml: not a session
    return root


def test_find_sessions(tmp_path):
    root = _lab(tmp_path)
    found = find_sessions(root)
    assert [p.parent.name for p in found] == ["patient0", "patient1", "patient2", "patient3"]
    with pytest.raises(InputError, match="is not a folder"):
        find_sessions(tmp_path / "nope")


def test_corrupt_session_and_second_run(tmp_path):
    root = _lab(tmp_path)
    seen = []
    s1 = run_batch(root, jobs=2, stage=fake_stage, is_up_to_date=fake_up_to_date, on_outcome=seen.append)
    assert [o.status for o in s1.outcomes] == ["done", "done", "failed", "done"]
    assert len(seen) == 4 and s1.failed
    bad = s1.outcomes[2]
    assert "patient2" in bad.session and "is not a C3D file" in bad.reason
    log = Path(bad.log).read_text()
    assert "FAILED" in log and "reading trials" in log
    assert "report written" in Path(s1.outcomes[0].log).read_text()
    summary = json.loads((root / SUMMARY_FILE).read_text())
    assert summary["counts"] == {"done": 3, "skipped": 0, "failed": 1}
    assert summary["sessions"][2]["status"] == "failed"
    # second run: the three good sessions are up to date, the corrupt one is tried again
    s2 = run_batch(root, jobs=2, stage=fake_stage, is_up_to_date=fake_up_to_date)
    assert [o.status for o in s2.outcomes] == ["skipped", "skipped", "failed", "skipped"]
    assert s2.outcomes[0].reason == "report up to date"
    # force reruns everything; a changed input makes its session out of date
    s3 = run_batch(root, force=True, stage=fake_stage, is_up_to_date=fake_up_to_date)
    assert s3.count("done") == 3
    walk = root / "patient1" / "2026-12-01" / "walk01.c3d"
    later = (root / "patient1" / "2026-12-01" / "gaittool" / "report-clinical.pdf").stat().st_mtime + 5
    os.utime(walk, (later, later))
    s4 = run_batch(root, stage=fake_stage, is_up_to_date=fake_up_to_date)
    assert [o.status for o in s4.outcomes] == ["skipped", "done", "failed", "skipped"]


def test_since(tmp_path):
    root = _lab(tmp_path, corrupt=())
    old = dt.datetime(2020, 1, 1).timestamp()
    for p in (root / "patient0" / "2026-12-01").iterdir():
        os.utime(p, (old, old))
    s = run_batch(root, since=dt.datetime(2025, 1, 1), stage=fake_stage, is_up_to_date=fake_up_to_date)
    assert s.outcomes[0].status == "skipped" and "not changed since 2025-01-01" in s.outcomes[0].reason
    assert s.count("done") == 3


def test_crashing_worker_is_pinned_to_its_session(tmp_path):
    root = _lab(tmp_path, corrupt=(), crash=(1,))
    s = run_batch(root, jobs=2, stage=fake_stage, is_up_to_date=fake_up_to_date)
    assert [o.status for o in s.outcomes] == ["done", "failed", "done", "done"]
    assert "crashed" in s.outcomes[1].reason


def test_cli_exit_code_and_table(tmp_path, monkeypatch, capsys):
    root = _lab(tmp_path)
    monkeypatch.setattr(batch, "_default_stage", lambda: fake_stage)
    monkeypatch.setattr(batch, "_default_up_to_date", lambda: fake_up_to_date)
    assert main(["batch", str(root), "--jobs", "2"]) == 1
    out = capsys.readouterr().out
    assert "3 done, 0 skipped, 1 failed" in out and "is not a C3D file" in out
    assert main(["batch", str(root)]) == 1            # the corrupt one still fails
    assert "0 done, 3 skipped, 1 failed" in capsys.readouterr().out
    (root / "patient2" / "2026-12-01" / "CORRUPT").unlink()
    assert main(["batch", str(root)]) == 0
    assert main(["batch", str(root), "--since", "yesterday"]) == 2
    assert "--since 'yesterday' is not a date" in capsys.readouterr().err


@pytest.mark.slow
def test_real_pipeline_batch(tmp_path, shared_data, capsys):
    """The real pipeline on a Qualisys session plus a corrupt one: the good session is reported, the corrupt
    one fails with its one-sentence error, the exit code is 1; a second run skips the up-to-date session."""
    src = shared_data / "qualisys-cgm2"
    root = tmp_path / "lab"
    good, bad = root / "good", root / "bad"
    good.mkdir(parents=True)
    bad.mkdir()
    (good / "Static.c3d").symlink_to(src / "ClinicalGaitExample__Static_CGM2_1.c3d")
    (good / "Walk01.c3d").symlink_to(src / "ClinicalGaitExample__Gait_CGM2_1.c3d")
    (bad / "Static.c3d").write_bytes(b"\x00" * 2048)
    (bad / "Walk01.c3d").write_bytes(b"\x00" * 2048)
    assert main(["batch", str(root), "--jobs", "2", "--template", "summary"]) == 1
    summary = json.loads((root / SUMMARY_FILE).read_text())
    status = {Path(s["session"]).name: s for s in summary["sessions"]}
    assert status["good"]["status"] == "done" and Path(status["good"]["pdf"]).is_file()
    assert status["bad"]["status"] == "failed" and "Static.c3d" in status["bad"]["reason"]
    # the report prints every spatio-temporal value of the real results (gait/parameters.py display units)
    from pypdf import PdfReader

    from gaittool.gait.parameters import SPATIOTEMPORAL
    from gaittool.results.store import read_results

    text = PdfReader(status["good"]["pdf"]).pages[0].extract_text()
    results = read_results(next((good / "gaittool").glob("*.mox")))
    assert results.sidecar["parameters"]
    for name, per_side in results.sidecar["parameters"].items():
        if name not in SPATIOTEMPORAL:
            continue
        _, _, unit, factor = SPATIOTEMPORAL[name]
        dec = {"m/s": 2, "m": 3, "s": 3, "%": 1, "deg": 1, "steps/min": 1}[unit]
        for side, (m, sd, n) in per_side.items():
            if m is not None and sd is not None:
                assert f"{m * factor:.{dec}f} ± {sd * factor:.{dec}f} ({n})" in text, (name, side)
    assert main(["batch", str(root), "--template", "summary"]) == 1
    summary = json.loads((root / SUMMARY_FILE).read_text())
    status = {Path(s["session"]).name: s for s in summary["sessions"]}
    assert status["good"]["status"] == "skipped" and status["bad"]["status"] == "failed"


def test_cli_names_each_session_by_its_path_below_root_and_keeps_brackets(tmp_path, monkeypatch, capsys):
    """Every patient's visit folder is called v1: the lines say patient0/v1 ..., and rich markup eats nothing."""
    root = _lab(tmp_path, n=3, corrupt=(), visit="v1")
    (root / "patient1" / "v1" / "NOSTATIC").write_text("")
    monkeypatch.setattr(batch, "_default_stage", lambda: fake_stage)
    monkeypatch.setattr(batch, "_default_up_to_date", lambda: fake_up_to_date)
    assert main(["batch", str(root)]) == 1
    out = capsys.readouterr().out
    for i, status in enumerate(("done", "failed", "done")):
        assert f"{status:>7}  patient{i}/v1" in out
    assert "name it in session.toml [trials] static" in out          # the progress line
    assert out.count("[trials]") == 2                               # ... and the table's reason cell


def test_cli_json_and_quiet(tmp_path, monkeypatch, capsys):
    root = _lab(tmp_path, n=2, corrupt=(1,))
    monkeypatch.setattr(batch, "_default_stage", lambda: fake_stage)
    monkeypatch.setattr(batch, "_default_up_to_date", lambda: fake_up_to_date)
    assert main(["batch", str(root), "--json"]) == 1
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc["schema_version"] == 1 and doc["command"] == "batch" and doc["root"] == str(root.resolve())
    assert doc["counts"] == {"done": 1, "skipped": 0, "failed": 1}
    assert [(Path(s["session"]).parent.name, s["status"]) for s in doc["sessions"]] == [
        ("patient0", "done"), ("patient1", "failed")]
    assert "is not a C3D file" in doc["sessions"][1]["reason"]
    assert doc["summary_file"] == str(root.resolve() / SUMMARY_FILE)
    assert cap.err.startswith("error: ") and cap.err.count("\n") == 1
    assert main(["batch", str(root), "--quiet"]) == 1
    cap = capsys.readouterr()
    assert cap.out == "" and "1 of 2 sessions failed" in cap.err


def test_two_patients_v1_sessions_get_distinct_report_names(tmp_path):
    """Issue 14: every patient's first visit is a folder v1; the reports must not both be v1_report.pdf.
    The name is the subject id, else name, else the patient folder, then the session folder."""
    from types import SimpleNamespace

    from gaittool.pipeline import default_report_path

    def name(folder, **subject):
        return default_report_path(SimpleNamespace(subject=subject, folder=folder, out_dir=folder / "gaittool")).name

    assert name(tmp_path / "patient1" / "v1") == "patient1_v1_report.pdf"
    assert name(tmp_path / "patient2" / "v1") == "patient2_v1_report.pdf"
    assert name(tmp_path / "x" / "v1", name="Jane Doe", id="P-0042") == "P-0042_v1_report.pdf"
    assert name(tmp_path / "x" / "v1", name="Jane Doe") == "Jane_Doe_v1_report.pdf"
    assert name(tmp_path / "v1" / "v1") == "v1_report.pdf"
