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


def test_inspect_mot_shows_its_trc_trial(tmp_path):
    T = 30
    rows = "\n".join(f"{i + 1}\t{i / 60:.4f}\t{100 + 20 * i}\t950\t120\t{100 + 20 * i}\t950\t-120" for i in range(T))
    (tmp_path / "walk.trc").write_text(
        "PathFileType\t4\t(X/Y/Z)\twalk.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        f"OrigDataStartFrame\tOrigNumFrames\n60\t60\t{T}\t2\tmm\t60\t1\t{T}\n"
        "Frame#\tTime\tL.ASIS\t\t\tR.ASIS\t\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n" + rows + "\n")
    rows = "\n".join(f"{i / 600:.4f}\t0\t700\t0\t0.1\t0\t0.2\t0\t0\t0" for i in range(T * 10))
    (tmp_path / "walk_grf.mot").write_text(
        "walk_grf.mot\nversion=1\nnRows=300\nnColumns=10\ninDegrees=yes\nendheader\n"
        "time\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\t"
        "ground_force_pz\tground_torque_x\tground_torque_y\tground_torque_z\n" + rows + "\n")
    r = CliRunner().invoke(app, ["inspect", str(tmp_path / "walk_grf.mot")])
    assert r.exit_code == 0, r.output
    assert r.output.startswith(f"{tmp_path / 'walk_grf.mot'} is the force file of the TRC trial walk.trc")
    assert re.search(r"LASIS\s+L\.ASIS\s+100\.0", r.output)
    (tmp_path / "walk_ik.mot").write_text("Coordinates\nversion=1\nendheader\ntime\tknee_angle_r\n0\t1\n")
    assert main(["inspect", str(tmp_path / "walk_ik.mot")]) == 2
    (tmp_path / "lone_grf.mot").write_text((tmp_path / "walk_grf.mot").read_text())
    assert main(["inspect", str(tmp_path / "lone_grf.mot")]) == 2


def test_inspect_reads_a_dflow_record_module(tmp_path, capsys):
    f = tmp_path / "belts.txt"
    f.write_text("Time\tLeftBeltSpeed\tRightBeltSpeed\n10.0\t1.0\t1.2\n#\n# EVENT A - COUNT 1\n#\n"
                 "12.0\t1.0\t1.2\n14.0\t1.0\t1.2\n")
    assert main(["inspect", str(f), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["kind"] == "D-Flow record module" and info["duration_s"] == 4.0
    assert info["belts"] == {"left": 1.0, "right": 1.2} and info["events"] == [{"label": "A", "time_s": 12.0}]


def test_inspect_session_prints_roles_and_notes(tmp_path):
    _file(tmp_path)
    (tmp_path / "walk02.c3d").symlink_to(tmp_path / "missing.c3d")
    r = CliRunner().invoke(app, ["inspect", str(tmp_path)])
    assert "  walk.c3d: walking\n" in r.output
    assert f"note: walk02.c3d left out: a symbolic link to {tmp_path / 'missing.c3d'}, which does not exist" in r.output


def test_init_writes_a_session_toml_that_loads_and_refuses_to_overwrite(tmp_path):
    from gaittool.session import load_session, parse_session_toml

    T = 50
    still = {n: np.tile(p, (T, 1)) for n, p in {"LASI": [0.1, 0.12, 0.95], "RASI": [0.1, -0.12, 0.95],
                                                 "LPSI": [-0.1, 0.05, 0.97], "RPSI": [-0.1, -0.05, 0.97]}.items()}
    write_c3d(tmp_path / "Capture.c3d", Trial(markers=still, rate=100.0))
    walk = {n: xyz + np.linspace(0, 3, T)[:, None] * [1, 0, 0] for n, xyz in still.items()}
    write_c3d(tmp_path / "Walk 1.c3d", Trial(markers=walk, rate=100.0))
    r = CliRunner().invoke(app, ["init", str(tmp_path)])
    assert r.exit_code == 0, r.output
    text = (tmp_path / "session.toml").read_text()
    c = parse_session_toml(tmp_path / "session.toml")
    assert c.trials.static == "Capture.c3d" and c.trials.walking == ("Walk 1.c3d",)
    assert c.subject.mass is None and '# "LASI" = "LASIS"' in text
    n = text.splitlines().index(next(ln for ln in text.splitlines() if ln.startswith("# mass =")))
    assert f"fill in {tmp_path / 'session.toml'} line {n + 1}: write the body mass in kg" in r.output
    assert "note: Capture.c3d taken as the static trial by its content" in r.output
    assert load_session(tmp_path).static.name == "Capture.c3d"
    assert main(["init", str(tmp_path)]) == 2                               # kept without --force
    (tmp_path / "session.toml").write_text("[subject]\nmass = 70\n")
    assert main(["init", "--force", str(tmp_path)]) == 0
    assert parse_session_toml(tmp_path / "session.toml").trials.static == "Capture.c3d"
