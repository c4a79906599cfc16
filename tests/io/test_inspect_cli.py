"""``gaittool inspect`` through typer's CliRunner and through cli.main (exit codes)."""
from __future__ import annotations

import json
import re

import numpy as np
from typer.testing import CliRunner

from gaittool.cli import app, main
from gaittool.io.c3d import write_c3d
from gaittool.io.trial import Event, Trial


def _file(tmp_path):
    T = 50
    m = {"LASI": np.tile([0.1, 0.12, 0.95], (T, 1)), "RASI": np.tile([0.1, -0.12, 0.95], (T, 1)),
         "LHEE": np.tile([0.0, 0.1, 0.05], (T, 1))}
    m["LHEE"][10:17] = np.nan
    f = tmp_path / "walk.c3d"
    write_c3d(f, Trial(markers=m, rate=100.0, events=(Event("Foot Strike", "L", 0.2),), subject={"mass": 70.0}))
    return f


def test_inspect_json(tmp_path):
    r = CliRunner().invoke(app, ["inspect", str(_file(tmp_path)), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.output)
    assert info["frames"] == 50 and info["rate_hz"] == 100.0 and info["up_axis"] == "+z"
    assert info["markers"]["LASIS"]["label"] == "LASI"
    assert info["markers"]["LHEE"] == {"label": "LHEE", "valid_pct": 86.0, "longest_gap_frames": 7}
    assert "RPSIS" in info["missing_markers"]
    assert info["events"] == [{"label": "Foot Strike", "side": "L", "time_s": 0.2}]
    assert info["subject"]["mass"] == 70.0


def test_inspect_table_and_session(tmp_path):
    f = _file(tmp_path)
    r = CliRunner().invoke(app, ["inspect", str(f)])
    assert r.exit_code == 0 and re.search(r"LHEE\s+LHEE\s+86\.0\s+7\n", r.output)
    r = CliRunner().invoke(app, ["inspect", str(tmp_path)])
    assert r.exit_code == 0 and "1 walking trial(s)" in r.output
    (tmp_path / "walk_broken.c3d").write_bytes(f.read_bytes()[:-600])   # one bad trial: reported, others still shown
    r = CliRunner().invoke(app, ["inspect", str(tmp_path)])
    assert r.exit_code == 2 and "2 walking trial(s)" in r.output and re.search(r"LASIS\s+LASI\s+100\.0", r.output)
    assert "walk_broken.c3d: is truncated" in r.output
    (tmp_path / "walk_broken.c3d").unlink()


def test_bad_inputs_exit_non_zero(tmp_path, capsys):
    bad = tmp_path / "junk.c3d"
    bad.write_text("not a c3d\n" * 100)
    assert main(["inspect", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (f"error: {bad}: is not a C3D file (its header lacks the C3D signature); "
                           "check that you picked the right file, or re-export it as C3D.")
    (tmp_path / "session.toml").write_text("[subject]\nmass = -3\n")
    assert main(["inspect", str(tmp_path)]) == 2
    assert "mass = -3" in capsys.readouterr().err
    (tmp_path / "session.toml").write_text("[subject]\nhieght = 1.8\n")
    assert main(["inspect", str(tmp_path)]) == 2
    assert "did you mean 'height'" in capsys.readouterr().err
    empty = tmp_path / "e.trc"
    empty.write_text("")
    assert main(["inspect", str(empty)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {empty}: is empty or has no TRC header;")
    dflow = tmp_path / "d.txt"
    dflow.write_text("TimeStamp\tLASIS.PosX\tLASIS.PosZ\n1.0\t0.1\t0.2\n1.01\t0.1\t0.2\n")
    assert main(["inspect", str(dflow)]) == 2
    assert "without its LASIS.PosY column" in capsys.readouterr().err
    good = _file(tmp_path)
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(good.read_bytes()[:-600])
    assert main(["inspect", str(cut)]) == 2
    assert "is truncated" in capsys.readouterr().err
    assert main(["inspect", str(tmp_path / "missing.c3d")]) == 2
