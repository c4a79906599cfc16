"""``gaittool browse``: the command resolves the path and hands the tree to the app."""
from __future__ import annotations

from gaittool import cli
from gaittool.tui import app as tui_app
from tests.tui.test_disk import write_session


def test_browse_missing_path_is_one_line_and_exit_code_2(tmp_path, capsys):
    code = cli.main(["browse", str(tmp_path / "nowhere")])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (f"error: {tmp_path / 'nowhere'}: does not exist; give a session folder, a folder of sessions "
                   "or a TRIAL.mox file.\n")


def test_browse_hands_the_discovered_tree_to_the_app(tmp_path, monkeypatch):
    session = write_session(tmp_path, "S01")
    seen = {}
    monkeypatch.setattr(tui_app, "run_browser", lambda tree, **kw: seen.update(tree=tree, **kw))
    assert cli.main(["browse", str(session)]) == 0
    assert [t.key for t in seen["tree"].trials] == ["S01/walk01", "S01/walk02"]
    assert seen["normative"] is None and seen["normative_path"] is None


def test_browse_two_sessions_compares_the_first_trial_of_the_second(tmp_path, monkeypatch):
    before = write_session(tmp_path / "before", "S01")
    after = write_session(tmp_path / "after", "S01", seeds=(5,))
    seen = {}
    monkeypatch.setattr(tui_app, "run_browser", lambda tree, **kw: seen.update(tree=tree, **kw))
    assert cli.main(["browse", str(before), str(after)]) == 0
    assert [t.key for t in seen["tree"].trials] == ["S01/walk01", "S01/walk02", "S01 (2)/walk01"]
    assert seen["compare"] == "S01 (2)/walk01"
    assert seen["tree"].trial("S01 (2)/walk01").path == after / "gaittool" / "walk01.mox"


def test_browse_normative_default_none_and_file(tmp_path, monkeypatch, capsys):
    from gaittool.gait import normative as norm_module
    from gaittool.gait.normative import write_normative
    from gaittool.tui.sessions import normative_for_browse
    from tests.tui.synthetic import make_normative

    session = write_session(tmp_path, "S01")
    seen = {}
    monkeypatch.setattr(tui_app, "run_browser", lambda tree, **kw: seen.update(**kw))
    assert cli.main(["browse", str(session)]) == 0                      # default: loaded later, in the worker
    assert seen["normative"] is None and callable(seen["load_normative"])
    default = make_normative()
    monkeypatch.setattr(norm_module, "load_default", lambda: default, raising=False)
    assert seen["load_normative"]() is default and normative_for_browse(None) is default
    assert cli.main(["browse", str(session), "--normative", "none"]) == 0
    assert seen["normative"] is None and seen["load_normative"] is None and seen["normative_path"] is None
    path = write_normative(make_normative(), tmp_path / "norm.json")
    assert cli.main(["browse", str(session), "--normative", str(path)]) == 0
    assert seen["normative"].name == "synthetic norm" and seen["normative_path"] == path
    assert seen["load_normative"] is None
    assert cli.main(["browse", str(session), "--normative", str(tmp_path / "nope.json")]) == 2
    assert "nope.json: does not exist" in capsys.readouterr().err
