"""Issue 16's bad inputs, one by one: each ends as one sentence naming the file, or as a named warning."""
from __future__ import annotations

import errno
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from gaittool.errors import GaitWarning, InputError, OutputError
from gaittool.io.atomic import atomic_write_text
from gaittool.io.c3d import read_c3d, write_c3d
from gaittool.io.c3d_header import read_c3d_layout
from gaittool.io.mox import read_mox, write_mox
from gaittool.io.plausibility import check_unique_labels, check_vertical_force, marker_extent
from gaittool.io.read import read_trial
from gaittool.io.trc import read_trc

REPO = Path(__file__).resolve().parents[2]
WALK = REPO / "sample_data" / "overground" / "walk01.c3d"


def _records(data: bytes):
    """(group, name, data offset, type) of every parameter record (Intel files, test helper)."""
    start = (data[0] - 1) * 512
    pos, groups, out = start + 4, {}, []
    while True:
        nchar, gid = struct.unpack("bb", data[pos:pos + 2])
        if nchar == 0:
            return out
        name = data[pos + 2:pos + 2 + abs(nchar)].decode()
        off = struct.unpack("<h", data[pos + 2 + abs(nchar):pos + 4 + abs(nchar)])[0]
        body = pos + 4 + abs(nchar)
        if gid < 0:
            groups[-gid] = name
        else:
            typ, nd = struct.unpack("bb", data[body:body + 2])
            out.append((groups.get(gid), name, body + 2 + nd, typ))
        if off == 0:
            return out
        pos = pos + 2 + abs(nchar) + off


def _patched(tmp_path, name, group, param, raw: bytes, source: Path = WALK) -> Path:
    data = bytearray(source.read_bytes())
    at = next(d for g, n, d, _ in _records(bytes(data)) if g == group and n == param)
    data[at:at + len(raw)] = raw
    out = tmp_path / name
    out.write_bytes(bytes(data))
    return out


# ------------------------------------------------------------------------------------ 1. runaways
@pytest.mark.parametrize("cut", [600, 612, 1024, 2000, 3071])
def test_c3d_cut_inside_its_parameters_is_refused_from_the_header(tmp_path, cut):
    f = tmp_path / "cut.c3d"
    f.write_bytes(WALK.read_bytes()[:cut])
    # walk01: parameters in blocks 2-7 (bytes 512-3583), data from block 8
    with pytest.raises(InputError, match=rf"cut\.c3d: is truncated or corrupt: .*past its {cut} bytes"):
        read_c3d_layout(f)
    with pytest.raises(InputError, match="truncated"):
        read_c3d(f)


def test_c3d_cut_inside_its_data_names_the_missing_bytes(tmp_path):
    data = WALK.read_bytes()
    f = tmp_path / "cut.c3d"
    f.write_bytes(data[: len(data) // 2])
    layout = read_c3d_layout(WALK)
    need = (layout.data_start - 1) * 512 + layout.data_bytes()
    assert need <= len(data) < need + 512  # the promise is the file's own size, up to the last block's padding
    with pytest.raises(InputError, match=rf"has {len(data) // 2} bytes where its header promises {need}"):
        read_c3d(f)


def test_c3d_layout_of_the_sample(tmp_path):
    lay = read_c3d_layout(WALK)
    c = __import__("ezc3d").c3d(str(WALK))
    assert lay.n_points == c["parameters"]["POINT"]["USED"]["value"][0]
    assert lay.n_frames == c["data"]["points"].shape[2]
    assert lay.analog_used == c["data"]["analogs"].shape[1]
    assert lay.analog_rate == c["parameters"]["ANALOG"]["RATE"]["value"][0]
    assert lay.is_float


def test_c3d_char_parameter_without_dimensions_is_refused(tmp_path):
    # POINT:USED turned into a text scalar (a one-byte flip of its type): ezc3d segfaulted on it
    data = bytearray(WALK.read_bytes())
    at = next(d for g, n, d, _ in _records(bytes(data)) if g == "POINT" and n == "USED")
    data[at - 2] = 0xFF  # type byte (ndims 0 follows)
    f = tmp_path / "flip.c3d"
    f.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"flip\.c3d: is truncated or corrupt: parameter USED has data type -1"):
        read_c3d(f)


@pytest.mark.parametrize("used, words", [
    (17, "its header has 180 analog values a frame, not a multiple of ANALOG:USED 17"),
    (36, "ANALOG:SCALE has 18 values for 36 analog channels"),
    (9, r"its 180 analog values a frame make 20 samples of 9 channels \(ANALOG:USED\), which at 100 Hz is not "
        r"its ANALOG:RATE 1000 Hz")])
def test_c3d_analog_used_disagreeing_with_the_header_is_refused(tmp_path, used, words):
    # walk01: 18 channels x 10 samples a frame at 100 Hz = ANALOG:RATE 1000 Hz
    f = _patched(tmp_path, "aused.c3d", "ANALOG", "USED", struct.pack("<h", used))
    with pytest.raises(InputError, match=rf"aused\.c3d: is truncated or corrupt: {words}"):
        read_c3d(f)


def test_c3d_parameter_with_more_than_seven_dimensions_is_refused(tmp_path):
    # FORCE_PLATFORM:CORNERS (3 x 4 x 3) with its dimension count flipped from 3 to 19: ezc3d spun for > 10 s
    data = bytearray(WALK.read_bytes())
    at = next(d for g, n, d, _ in _records(bytes(data)) if g == "FORCE_PLATFORM" and n == "CORNERS")
    data[at - 4] = 19
    f = tmp_path / "dims.c3d"
    f.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"dims\.c3d: is truncated or corrupt: parameter CORNERS has data type 4 "
                                         r"and 19 dimensions"):
        read_c3d(f)


# ------------------------------------------------------------------------------------ 2. units
def test_c3d_millimetres_under_metres_is_refused_naming_the_unit(tmp_path):
    plain = tmp_path / "plain.c3d"  # not tagged as written by gaittool (whose own files skip the size check)
    write_c3d(plain, read_c3d(WALK), mark_canonical=False)
    f = _patched(tmp_path, "units.c3d", "POINT", "UNITS", b"m ", source=plain)
    with pytest.raises(InputError, match=r"units\.c3d: holds markers spanning 1\.\d+e\+03 m .*look like mm, not m"):
        read_c3d(f)


def _trc(path, *, unit="mm", scale=1.0, rate="100.00", labels=("R.ASIS", "L.ASIS", "V.Sacral", "R.Heel"), T=30,
         cut=None):
    pose = {"R.ASIS": (100.0, 950.0, 120.0), "L.ASIS": (100.0, 950.0, -120.0), "V.Sacral": (-80.0, 1000.0, 0.0),
            "R.Heel": (-50.0, 50.0, 100.0)}
    coords = list(pose.values())
    lines = ["PathFileType\t4\t(X/Y/Z)\tx.trc",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"{rate}\t{rate}\t{T}\t{len(labels)}\t{unit}\t{rate}\t1\t{T}",
             "Frame#\tTime\t" + "\t\t\t".join(labels) + "\t\t\t",
             "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(labels))), ""]
    for f in range(T):
        vals = [f"{(v + 12.0 * f * (k == 0)) * scale:.4f}" for k, c in enumerate(coords) for v in c]
        lines.append(f"{f + 1}\t{f / 100:.4f}\t" + "\t".join(vals))
    text = ("\n".join(lines) + "\n").encode()
    path.write_bytes(text[:cut] if cut else text)
    return path


@pytest.mark.parametrize("unit, scale, likely", [("m", 1.0, "mm, not m"), ("mm", 1e-3, "m, not mm"),
                                                 ("cm", 1.0, "mm, not cm")])
def test_trc_with_the_wrong_unit_is_refused(tmp_path, unit, scale, likely):
    f = _trc(tmp_path / "w.trc", unit=unit, scale=scale)
    with pytest.raises(InputError, match=rf"w\.trc: holds markers spanning .* with the unit {unit}: "
                                         rf"the numbers look like {likely}"):
        read_trc(f)


@pytest.mark.parametrize("unit, scale", [("mm", 1.0), ("cm", 0.1), ("m", 1e-3)])
def test_trc_in_its_declared_unit_reads(tmp_path, unit, scale):
    t = read_trc(_trc(tmp_path / "w.trc", unit=unit, scale=scale))
    np.testing.assert_allclose(t.markers["RASIS"][0], [0.1, -0.12, 0.95], atol=1e-6)


def test_marker_extent_is_the_median_frame_range():
    # 3 markers 1 m apart vertically, one frame with a 50 m outlier: the median ignores it
    m = {"a": np.zeros((5, 3)), "b": np.tile([0.0, 0.2, 1.0], (5, 1)), "c": np.tile([0.3, 0.0, 0.5], (5, 1))}
    m["a"][2] = [50.0, 0, 0]
    assert marker_extent(m) == pytest.approx(1.0)



def test_marker_extent_against_a_frame_by_frame_count():
    """Missing markers (one NaN coordinate hides the marker) are left out of their frame, frames with
    fewer than 3 markers left out of the median; the largest coordinate range per frame, by hand."""
    rng = np.random.default_rng(4)
    m = {f"m{i}": rng.normal(0, 0.4, (41, 3)) for i in range(5)}
    m["m0"][::3] = np.nan
    m["m1"][5:30, 1] = np.nan
    for name in ("m2", "m3", "m4"):
        m[name][35:] = np.nan          # frames 35.. keep at most two markers
    per_frame = []
    for k in range(41):
        seen = np.array([v[k] for v in m.values() if np.isfinite(v[k]).all()])
        if len(seen) >= 3:
            per_frame.append(max(seen[:, c].max() - seen[:, c].min() for c in range(3)))
    assert len(per_frame) == 35
    assert marker_extent(m) == float(np.median(per_frame))

def test_dflow_positions_times_1000_are_refused(tmp_path):
    from gaittool.io.dflow import read_dflow

    names = ["LASI", "RASI", "SACR", "LHEE"]
    pose = np.array([[0.1, 0.95, -0.12], [0.1, 0.95, 0.12], [-0.1, 1.0, 0.0], [-0.05, 0.05, -0.1]]) * 1000
    head = "TimeStamp\tFrameNumber\t" + "\t".join(f"{n}.Pos{a}" for n in names for a in "XYZ")
    rows = [f"{k / 100:.4f}\t{k}\t" + "\t".join(f"{v:.4f}" for v in (pose + [k * 10.0, 0, 0]).ravel()) for k in range(20)]
    f = tmp_path / "mocap.txt"
    f.write_text(head + "\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError, match=r"mocap\.txt: holds markers spanning .* the unit m: .*look like mm"):
        read_dflow(f)


def test_plate_forces_times_1000_are_refused():
    t = np.linspace(0, 1, 101)
    fz = np.where((t > 0.2) & (t < 0.8), 700.0 * np.sin(np.pi * (t - 0.2) / 0.6) + 100.0, 0.0)
    check_vertical_force(fz[:, None], "w.mot", mass=72.0)  # a normal stance passes
    with pytest.raises(InputError, match=r"w\.mot: has a mean vertical force of .* kN on plate 1 .*"
                                         r"look 1000 times too large"):
        check_vertical_force(1000 * fz[:, None], "w.mot", mass=72.0)
    with pytest.raises(InputError, match=r"look 1000 times too large"):
        check_vertical_force(1000 * fz[:, None], "w.mot", plate_names=["ground"])  # no mass: the 20 kN bound


def test_mot_forces_times_1000_beside_a_trc_are_refused(tmp_path):
    _trc(tmp_path / "w.trc")
    rows = ["g", "version=1", "nRows=300", "nColumns=10", "inDegrees=yes", "endheader",
            "time\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\t"
            "ground_force_pz\tground_torque_x\tground_torque_y\tground_torque_z"]
    fy = 1000 * np.clip(805.0 * np.sin(np.linspace(0, np.pi, 300)), 0, None)
    rows += [f"{i / 1000:.4f}\t10\t{f:.2f}\t-5\t0.3\t0\t0.1\t0\t1.5\t0" for i, f in enumerate(fy)]
    (tmp_path / "w_grf.mot").write_text("\n".join(rows) + "\n")
    with pytest.raises(InputError, match=r"w_grf\.mot: has a mean vertical force of .* kN on ground .*peak 805 kN"):
        read_trial(tmp_path / "w.trc")


# ------------------------------------------------------------------------------------ 3. labels
def test_trc_with_two_markers_of_one_name_is_refused(tmp_path):
    f = _trc(tmp_path / "w.trc", labels=("R.ASIS", "R.ASIS", "V.Sacral", "R.Heel"))
    with pytest.raises(InputError, match=r"w\.trc: names two markers R\.ASIS \(marker columns 1 and 2\)"):
        read_trc(f)


def test_c3d_with_rlek_relabelled_llek_is_refused(tmp_path):
    data = bytearray(WALK.read_bytes())
    at = next(d for g, n, d, _ in _records(bytes(data)) if g == "POINT" and n == "LABELS")
    block = bytes(data[at:at + 22 * 5 * 2])
    i = block.index(b"RLEK")
    data[at + i] = ord("L")
    f = tmp_path / "relabel.c3d"
    f.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"relabel\.c3d: names two markers LLEK"):
        read_c3d(f)


def test_two_aliases_of_equal_priority_warn_naming_both():
    with pytest.warns(GaitWarning, match=r"f\.c3d: markers LASI and LASIS both map onto the HBM-Gait marker LASIS"):
        check_unique_labels(["LASI", "LASIS", "RASI"], "f.c3d", {"LASI": "LASIS", "LASIS": "LASIS"})


# ---------------------------------------------------------------------- 4/5. one sentence, no traceback
def test_trc_rate_zero_is_refused(tmp_path):
    f = _trc(tmp_path / "w.trc", rate="0")
    with pytest.raises(InputError, match=r"w\.trc: has DataRate '0' on its 3rd line, not a positive rate"):
        read_trial(f)


def test_trc_cut_to_two_thirds_is_refused(tmp_path):
    full = _trc(tmp_path / "full.trc", T=151)
    n = len(full.read_bytes())
    f = _trc(tmp_path / "cut.trc", T=151, cut=2 * n // 3)
    rows = sum(1 for ln in f.read_text().splitlines()[6:] if ln.strip())
    with pytest.raises(InputError, match=rf"cut\.trc: has {rows} data rows where its header says NumFrames 151"):
        read_trc(f)


def test_a_flipped_digit_is_named_with_its_row(tmp_path):
    f = _trc(tmp_path / "w.trc", T=10)
    f.write_text(f.read_text().replace("\t112.0000\t", "\t11x.0000\t", 1))
    with pytest.raises(InputError, match=r"w\.trc: has '11x\.0000' on data row 2, which is not a number"):
        read_trc(f)


def test_mot_cut_short_is_refused(tmp_path):
    from gaittool.io.mot import read_grf_mot

    rows = ["g", "version=1", "nRows=50", "nColumns=10", "inDegrees=yes", "endheader",
            "time\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\t"
            "ground_force_pz\tground_torque_x\tground_torque_y\tground_torque_z"]
    rows += [f"{i / 600:.4f}\t10\t700\t-5\t0.3\t0\t0.1\t0\t1.5\t0" for i in range(30)]
    f = tmp_path / "w_grf.mot"
    f.write_text("\n".join(rows) + "\n")
    with pytest.raises(InputError, match=r"w_grf\.mot: has 30 data rows where its header says 50"):
        read_grf_mot(f)


def test_non_utf8_session_toml_is_one_sentence(tmp_path):
    from gaittool.session import parse_session_toml

    f = tmp_path / "session.toml"
    f.write_bytes('[subject]\nname = "Jos\xe9"\n'.encode("latin-1"))
    with pytest.raises(InputError, match=r"session\.toml: is not UTF-8 text \(byte 0xe9 at offset \d+\); save it as UTF-8"):
        parse_session_toml(f)


def test_toml_cutoff_above_the_filter_limit_is_refused_naming_the_file(tmp_path):
    from gaittool.session import parse_session_toml
    from gaittool.signal.butterworth import MAX_CUTOFF_HZ

    f = tmp_path / "session.toml"
    f.write_text(f"[filter]\ncutoff_hz = {MAX_CUTOFF_HZ}\n")
    assert parse_session_toml(f).filter.cutoff_hz == MAX_CUTOFF_HZ
    f.write_text("[filter]\ncutoff_hz = 100\n")
    with pytest.raises(InputError, match=r"session\.toml: has \[filter\] cutoff_hz = 100, outside the \(0, 20\] Hz the HBM filter allows; "
                                         r"choose a cutoff of at most 20 Hz"):
        parse_session_toml(f)


def test_huge_subject_name_gives_a_safe_model_file_name(tmp_path):
    from types import SimpleNamespace

    from gaittool.pipeline import _subject_name

    long = SimpleNamespace(subject={"name": "A" * 100_000 + "\ufffe/.."}, folder=tmp_path)
    other = SimpleNamespace(subject={"name": "A" * 100_000 + "B"}, folder=tmp_path)
    name = _subject_name(long)
    assert len(name) == 64 and name.isascii() and "/" not in name
    assert name != _subject_name(other)  # cut names stay distinct
    assert _subject_name(SimpleNamespace(subject={"name": "Jo Smith-2"}, folder=tmp_path)) == "Jo_Smith-2"


@pytest.mark.parametrize("code, words", [(errno.ENOSPC, "No space left on device"), (errno.EACCES, "Permission denied"),
                                         (errno.EROFS, "Read-only file system")])
def test_write_failures_are_output_errors_and_leave_no_partial_file(tmp_path, monkeypatch, code, words):
    import os

    target = tmp_path / "out" / "model.json"
    atomic_write_text(target, "good")

    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OutputError, match=rf"model\.json: cannot be written \({words}\); ") as info:
        atomic_write_text(target, "new")
    assert info.value.exit_code == 3
    assert target.read_text() == "good"
    assert sorted(p.name for p in target.parent.iterdir()) == ["model.json"]  # no temp file left


def test_cli_read_only_results_folder_exits_3(tmp_path, monkeypatch, capsys):
    import shutil
    import tempfile

    from gaittool.cli import main

    session = tmp_path / "s"
    shutil.copytree(REPO / "sample_data" / "overground", session)

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    assert main(["calibrate", str(session)]) == 3
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "cannot be written (Permission denied)" in err and "Traceback" not in err


# ------------------------------------------------------------------------------------ 7. XML
def test_non_characters_in_a_subject_name_give_well_formed_mox(tmp_path):
    from gaittool.data import Channel

    name = "Jo\ufffe\uffff\ud800\x01<&>\U0001F600"
    ch = {"LHipFlex": Channel("LHipFlex", "deg", "L", 100.0, np.linspace(0, 1, 50), None, "angle")}
    f = tmp_path / "t.mox"
    write_mox(f, {"patient": {"name": name}, "trial": {"name": "t"}}, ch)
    root = ET.parse(f).getroot()  # parses: well-formed XML 1.0
    text = "".join(root.itertext())
    assert "Jo<&>\U0001F600" in text and "\ufffe" not in text
    header, back = read_mox(f)
    assert "LHipFlex" in back


# ------------------------------------------------------------------------------------ 8. messages
def test_c3d_analog_rate_zero_is_named(tmp_path):
    # the data section still holds the 18 channels (ezc3d dropped them at rate 0; the NumPy reader keeps them)
    f = _patched(tmp_path, "arate.c3d", "ANALOG", "RATE", struct.pack("<f", 0.0))
    with pytest.raises(InputError, match=r"arate\.c3d: has 18 analog channels but ANALOG:RATE 0 Hz; set ANALOG:RATE"):
        read_c3d(f)


def test_c3d_type3_plate_on_six_channels_is_named(tmp_path):
    f = _patched(tmp_path, "typ3.c3d", "FORCE_PLATFORM", "TYPE", struct.pack("<h", 3))
    with pytest.raises(InputError, match=r"typ3\.c3d: has force plate 1 of FORCE_PLATFORM:TYPE 3, which needs 8 "
                                         r"analog channels, but FORCE_PLATFORM:CHANNEL lists 6"):
        read_c3d(f)


@pytest.mark.parametrize("fill", [np.nan, 0.0])
def test_all_empty_markers_name_the_file(tmp_path, fill):
    t = read_c3d(WALK)
    empty = t.with_markers({k: np.full_like(v, fill) for k, v in t.markers.items()})
    f = tmp_path / "empty.c3d"
    write_c3d(f, empty)
    with pytest.raises(InputError, match=r"empty\.c3d: has 22 markers but no recorded position in any frame"):
        read_trial(f)


def test_empty_pelvis_markers_name_the_file(tmp_path):
    t = read_c3d(WALK)
    markers = {k: (np.full_like(v, np.nan) if k in ("LASIS", "RASIS", "LPSIS", "RPSIS") else v)
               for k, v in t.markers.items()}
    f = tmp_path / "nopelvis.c3d"
    write_c3d(f, t.with_markers(markers))
    with pytest.raises(InputError, match=r"nopelvis\.c3d: has the pelvis markers LASIS, RASIS, LPSIS, RPSIS but none"):
        read_trial(f)


def test_implausible_pelvis_width_warns_naming_the_file(tmp_path):
    t = read_c3d(WALK)
    markers = dict(t.markers, RASIS=t.markers["RHEE"])  # the heel labelled as the right ASIS
    f = tmp_path / "swap.c3d"
    write_c3d(f, t.with_markers(markers))
    with pytest.warns(GaitWarning, match=r"swap\.c3d: the LASIS-RASIS distance is 0\.\d+ m, outside the 0\.08-0\.5 m"):
        read_trial(f)
