"""The browser over results written to disk by the real store: discovery, broken and stale files,
and running the report from the UI (the pipeline function replaced by a fake that writes a file)."""
from __future__ import annotations

import asyncio
import hashlib
import os
import sys
import threading
import time
import types
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from textual.widgets import DataTable, Label, ProgressBar, Tree

from gaittool.errors import InputError, SolveError
from gaittool.io.atomic import atomic_write_bytes
from gaittool.results.store import read_results, write_results
from gaittool.tui.app import GaitBrowser
from gaittool.tui.sessions import discover, provenance_stale, read_trial
from gaittool.tui.widgets import CurvePlot
from tests.tui.synthetic import make_trial


def write_session(root: Path, name: str, seeds=(1, 2), *, inputs: bool = True) -> Path:
    """A session folder with stand-in C3D files and results written by the store."""
    session = root / name
    session.mkdir(parents=True)
    for i, seed in enumerate(seeds):
        trial = make_trial(f"walk0{i + 1}", seed=seed)
        if inputs:
            content = b"not a real c3d " + trial.name.encode()
            (session / f"{trial.name}.c3d").write_bytes(content)
            trial = replace(trial, provenance=replace(trial.provenance, inputs={
                f"{trial.name}.c3d": hashlib.sha256(content).hexdigest()}))
        old = time.time() - 100
        if inputs:
            os.utime(session / f"{trial.name}.c3d", (old, old))
        write_results(session / "gaittool", trial)
    return session


async def settle(app, pilot):
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()


# ------------------------------------------------------------------------- discovery
def test_discover_session_folder_of_sessions_and_results_file(tmp_path):
    s1 = write_session(tmp_path / "lab", "S01")
    write_session(tmp_path / "lab" / "patientB", "visit1", seeds=(3,))
    tree = discover(s1)
    assert [s.name for s in tree.sessions] == ["S01"]
    assert [t.key for t in tree.trials] == ["S01/walk01", "S01/walk02"]
    assert tree.trials[0].path == s1 / "gaittool" / "walk01.mox" and tree.trials[0].stale == ""
    lab = discover(tmp_path / "lab")
    assert [s.name for s in lab.sessions] == ["S01", "patientB/visit1"]   # two levels down
    assert [t.name for t in lab.sessions[1].trials] == ["walk01"]
    single = discover(s1 / "gaittool" / "walk02.gaittool.json")
    assert [t.key for t in single.trials] == ["S01/walk02"] and single.sessions[0].path == s1
    assert [t.key for t in discover(s1 / "gaittool").trials] == ["S01/walk01", "S01/walk02"]


def test_discover_rejects_what_is_not_results(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        discover(tmp_path / "nowhere")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(InputError, match="is not a results file"):
        discover(tmp_path / "notes.txt")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="holds no gait session"):
        discover(tmp_path / "empty")


def test_stale_when_input_is_newer_or_changed(tmp_path):
    session = write_session(tmp_path, "S01")
    assert all(t.stale == "" for t in discover(session).trials)
    c3d = session / "walk01.c3d"
    future = time.time() + 50
    os.utime(c3d, (future, future))
    tree = discover(session)
    assert "walk01.c3d changed after these results were written" in tree.trials[0].stale
    assert tree.trials[1].stale == ""
    # provenance: an input recorded by hash whose contents changed (times untouched)
    results = read_results(session / "gaittool" / "walk02.mox")
    recorded = replace(results, provenance=replace(results.provenance, inputs={"walk02.c3d": "0" * 64}))
    stale = provenance_stale(recorded, session)
    assert stale.startswith("input walk02.c3d has changed")
    other = replace(results, provenance=replace(results.provenance, gaittool_version="0.0.1", inputs={}))
    assert "written by gaittool 0.0.1" in provenance_stale(other, session)


# ------------------------------------------------------------------------- on disk in the app
def test_app_reads_sessions_from_disk_and_plots_the_stored_curve(tmp_path):
    session = write_session(tmp_path, "S01")
    tree = discover(session)

    async def go():
        app = GaitBrowser(tree)
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            assert sorted(app.results) == ["S01/walk01", "S01/walk02"] and not app.errors
            await pilot.press("down")
            await pilot.pause()
            plot = app.query_one(CurvePlot)
            stored = read_trial(tree.trials[1]).channels["Rotation LKneeFlex"]
            assert app.current_key == "S01/walk02" and plot.curve.labels[0] == "Rotation LKneeFlex"
            np.testing.assert_allclose(plot.curve.side("L").mean, np.mean(stored.cycles, axis=0), atol=1e-12)
            # and the file holds the fixture's curve to the 3 decimals the .mox keeps
            fixture = make_trial("walk02", seed=2).channels["Rotation LKneeFlex"]
            np.testing.assert_allclose(plot.curve.side("L").mean, fixture.cycles_mean, atol=6e-4)

    asyncio.run(go())


def test_broken_and_mismatched_results_show_error_rows(tmp_path):
    session = write_session(tmp_path, "S01")
    results_dir = session / "gaittool"
    (results_dir / "broken.mox").write_text("<viewer_data><channel>truncated", encoding="utf-8")
    # a pair that does not belong together: walk02's .mox rewritten with another trial's data
    other = make_trial("walk02", seed=9)
    write_results(tmp_path / "elsewhere", other)
    (results_dir / "walk02.mox").write_bytes((tmp_path / "elsewhere" / "walk02.mox").read_bytes())
    tree = discover(session)
    assert [t.name for t in tree.trials] == ["broken", "walk01", "walk02"]

    async def go():
        app = GaitBrowser(tree)
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            assert sorted(app.errors) == ["S01/broken", "S01/walk02"]
            assert "broken.mox" in app.errors["S01/broken"]
            assert "is not the file its sidecar walk02.gaittool.json was written with" in app.errors["S01/walk02"]
            assert sorted(app.results) == ["S01/walk01"]
            labels = {str(n.data[1]): str(n.label) for n in app.query_one("#trials", Tree).root.children[0].children}
            assert labels["S01/broken"].startswith("✗") and labels["S01/walk02"].startswith("✗")
            assert [s for s, m in app.notices if "broken.mox" in m] == ["error"]
            # the broken trial is selected first: its problem is on screen, in the quality table
            assert app.current_key == "S01/broken"
            row = app.query_one("#quality-table", DataTable).get_row_at(0)
            assert str(row[0]) == "problem" and "broken.mox" in str(row[1])
            assert app.query_one(CurvePlot).curve is None
            await pilot.press("down")  # the good trial still works
            await pilot.pause()
            assert app.current_key == "S01/walk01" and app.query_one(CurvePlot).curve is not None

    asyncio.run(go())


# ------------------------------------------------------------------------- running the report
@pytest.fixture()
def fake_pipeline(monkeypatch):
    """Replace gaittool.pipeline's report_session with a fake that reports progress, waits for the
    test's go-ahead, then writes SESSION/gaittool/<session>.pdf."""
    calls, go_on = [], threading.Event()

    def report_session(session_dir, *, out_pdf=None, template="clinical", force=False, progress=None):
        calls.append((Path(session_dir), force))
        progress("events", 0.5)
        if not go_on.wait(10):
            raise SolveError(session_dir, "the test never let the fake report finish", "")
        out = Path(session_dir) / "gaittool" / f"{Path(session_dir).name}.pdf"
        atomic_write_bytes(out, b"%PDF-1.4 fake report\n")
        progress("report", 1.0)
        return out

    try:
        import gaittool.pipeline as pipeline
        monkeypatch.setattr(pipeline, "report_session", report_session)
    except ModuleNotFoundError:
        module = types.ModuleType("gaittool.pipeline")
        module.report_session = report_session
        monkeypatch.setitem(sys.modules, "gaittool.pipeline", module)
    return calls, go_on


def test_report_runs_in_a_worker_with_progress_and_notifies(tmp_path, fake_pipeline):
    calls, go_on = fake_pipeline
    session = write_session(tmp_path, "S01")

    async def go():
        app = GaitBrowser(discover(session))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            await pilot.press("r")
            for _ in range(100):  # wait for the progress message of the running stage
                await pilot.pause(0.02)
                if app.query_one(ProgressBar).progress == 0.5:
                    break
            assert app.running == "report" and app.query_one("#statusbar").has_class("-running")
            assert "events 50%" in str(app.query_one("#stage-label", Label).render())
            await pilot.press("r")  # a second run is refused while one is going
            assert app.notices[-1] == ("warning", "report is still running: wait for it to finish")
            go_on.set()
            await settle(app, pilot)
            await settle(app, pilot)
            pdf = session / "gaittool" / "S01.pdf"
            assert calls == [(session, False)]
            assert pdf.read_bytes().startswith(b"%PDF")
            assert ("information", f"S01: report written: {pdf}") in app.notices
            assert app.running is None and not app.query_one("#statusbar").has_class("-running")
            assert app.session_tree.sessions[0].report == pdf          # the tree was looked at again
            assert sorted(app.results) == ["S01/walk01", "S01/walk02"]  # and the results re-read

    asyncio.run(go())


def test_failed_stage_is_shown_not_raised(tmp_path, monkeypatch):
    session = write_session(tmp_path, "S01", seeds=(1,))

    def solve_session(session_dir, *, force=False, progress=None):
        raise SolveError(Path(session_dir) / "walk01.c3d", "inverse kinematics did not converge", "check the markers")

    async def go():
        app = GaitBrowser(discover(session), stages={"solve": solve_session})
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            await pilot.press("S")
            await settle(app, pilot)
            severity, text = app.notices[-1]
            assert severity == "error"
            assert text == f"{session / 'walk01.c3d'}: inverse kinematics did not converge; check the markers."
            assert app.running is None and app.is_running

    asyncio.run(go())


def test_stale_result_is_marked_in_the_list_and_the_quality_tab(tmp_path):
    session = write_session(tmp_path, "S01", seeds=(1,))
    future = time.time() + 50
    os.utime(session / "walk01.c3d", (future, future))

    async def go():
        app = GaitBrowser(discover(session))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            assert app.stale["S01/walk01"].startswith("walk01.c3d changed after these results were written")
            label = str(app.query_one("#trials", Tree).root.children[0].children[0].label)
            assert label.startswith("! ")
            first = app.query_one("#quality-table", DataTable).get_row_at(0)
            assert str(first[0]) == "stale" and str(first[1]).replace("\n", " ") == app.stale["S01/walk01"]
            assert ("warning", "1 stale result(s): S01/walk01; the quality tab says why, r re-runs the report") \
                in app.notices
            assert app.query_one(CurvePlot).curve is not None          # stale results are still shown

    asyncio.run(go())


def test_session_without_results_says_so_and_can_be_reported(tmp_path):
    session = tmp_path / "S09"
    session.mkdir()
    (session / "walk01.c3d").write_bytes(b"not a real c3d")
    calls = []

    def report_session(session_dir, *, force=False, progress=None):
        calls.append(Path(session_dir))
        progress("report", 1.0)
        return None

    async def go():
        app = GaitBrowser(discover(session), stages={"report": report_session})
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            assert app.query_one(CurvePlot).message == "no results yet: press r to run the report"
            assert app.current_session == "S09"
            await pilot.press("r")
            await settle(app, pilot)
            assert calls == [session]
            assert ("information", "S09: report written") in app.notices

    asyncio.run(go())
