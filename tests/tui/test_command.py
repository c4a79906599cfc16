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
