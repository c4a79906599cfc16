"""The NumPy C3D data reader against ezc3d's own reading of the same files (sample data, written files,
an integer-format file), and its routing of the formats it leaves to ezc3d."""
from __future__ import annotations

import struct
from dataclasses import replace
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.io.c3d import _load, write_c3d
from gaittool.io.c3d_data import decodable
from gaittool.io.c3d_header import read_c3d_layout
from gaittool.io.trial import Event, ForcePlate, Trial
from tests.io.test_bad_input import _records

REPO = Path(__file__).resolve().parents[2]
SAMPLE_C3D = sorted((REPO / "sample_data").glob("*/*.c3d"))
WALK = REPO / "sample_data" / "overground" / "walk01.c3d"


def assert_same_as_ezc3d(path: Path) -> None:
    """``_load(path)`` equals ``ezc3d.c3d(path)`` bit for bit: points (NaN where ezc3d has NaN), analogs,
    header rates and first frame, and every parameter but POINT:FRAMES (set to 1 in the one-frame copy)."""
    got, ref = _load(path), ezc3d.c3d(str(path))
    points = np.transpose(np.asarray(ref["data"]["points"])[:3], (1, 2, 0))
    analogs = np.asarray(ref["data"]["analogs"])
    analogs = analogs[0] if analogs.ndim == 3 else np.zeros((0, 0))
    assert got["points"].shape == points.shape
    np.testing.assert_array_equal(got["points"], points)  # NaN at the same places
    assert got["analogs"].shape == analogs.shape
    np.testing.assert_array_equal(got["analogs"], analogs)
    for part in ("points", "analogs"):
        for key in ("frame_rate", "first_frame", "size"):
            assert got["header"][part][key] == ref["header"][part][key], (part, key)
    for group in ref["parameters"]:
        for name, entry in ref["parameters"][group].items():
            if name == "__METADATA__" or (group, name) == ("POINT", "FRAMES"):
                continue
            a, b = got["parameters"][group][name]["value"], entry["value"]
            assert (a == b) if isinstance(b, list) else np.array_equal(a, b), (group, name)


@pytest.mark.parametrize("path", SAMPLE_C3D, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_sample_data_reads_as_ezc3d_reads_it(path):
    assert_same_as_ezc3d(path)


def test_written_trial_reads_as_ezc3d_reads_it(tmp_path):
    rng = np.random.default_rng(7)
    T, ratio = 60, 10
    markers = {n: rng.normal(scale=0.4, size=(T, 3)) + [0, 0, 1.0] for n in ("LASIS", "RASIS", "LHEE")}
    markers["LHEE"][[2, 9, 10]] = np.nan
    corners = np.array([[0.6, 0.4, 0.0], [0.6, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.4, 0.0]])
    plate = ForcePlate(type=2, corners=corners, origin=np.array([0.0, 0.0, -0.04]),
                       channels=rng.normal(size=(T * ratio, 6)), analog_rate=100.0 * ratio,
                       units=("N", "N", "N", "N.m", "N.m", "N.m"), name="FP1")
    trial = Trial(markers=markers, rate=100.0, analogs={"EMG": rng.normal(size=T * ratio)},
                  analog_rate=100.0 * ratio, force_plates=(plate,), events=(Event("Foot Strike", "L", 0.1),))
    f = tmp_path / "w.c3d"
    write_c3d(f, trial)
    assert_same_as_ezc3d(f)
    got = _load(f)
    np.testing.assert_array_equal(np.isnan(got["points"][2]), np.isnan(markers["LHEE"]))  # residual -1 -> NaN
    np.testing.assert_allclose(got["points"][0], markers["LASIS"] * 1000.0, rtol=1e-6)  # float32 mm
    np.testing.assert_allclose(got["analogs"][0], trial.analogs["EMG"], rtol=1e-6, atol=1e-6)


def _as_integer_file(src: Path, dst: Path, scale: float) -> None:
    """Rewrite an Intel float C3D as an integer one (C3D user guide ch. 4): POINT:SCALE ``scale`` > 0 in
    the header and the parameter, int16 words (coordinates / scale, residual word 0 or -1, analogs rounded)."""
    data = bytearray(src.read_bytes())
    layout = read_c3d_layout(src)
    start = (layout.data_start - 1) * 512
    words = np.frombuffer(bytes(data[start:start + layout.data_bytes()]), dtype="<f4")
    words = words.reshape(layout.n_frames, -1).astype(np.float64)
    n = layout.n_points
    pts = words[:, : 4 * n].reshape(layout.n_frames, n, 4)
    pts[:, :, :3] /= scale
    pts[:, :, 3] = np.where(pts[:, :, 3] < 0, -1.0, 0.0)
    words[:, : 4 * n] = pts.reshape(layout.n_frames, -1)
    assert np.abs(words).max() < 32767
    struct.pack_into("<f", data, 12, scale)
    at = next(d for g, n, d, typ in _records(bytes(data)) if (g, n, typ) == ("POINT", "SCALE", 4))
    struct.pack_into("<f", data, at, scale)
    dst.write_bytes(bytes(data[:start]) + np.rint(words).astype("<i2").tobytes())


def test_integer_file_reads_as_ezc3d_reads_it(tmp_path):
    rng = np.random.default_rng(3)
    T = 50
    markers = {n: rng.normal(scale=0.5, size=(T, 3)) + [0, 0, 1.0] for n in ("LASIS", "RASIS", "LHEE")}
    markers["RASIS"][[4, 5]] = np.nan
    trial = Trial(markers=markers, rate=100.0, analogs={"EMG": 300.0 * rng.normal(size=T * 4)}, analog_rate=400.0)
    src, f = tmp_path / "float.c3d", tmp_path / "int.c3d"
    write_c3d(src, trial)
    _as_integer_file(src, f, 0.25)
    layout = read_c3d_layout(f)
    assert not layout.is_float and layout.point_scale == 0.25
    assert_same_as_ezc3d(f)
    got, float_file = _load(f), _load(src)
    np.testing.assert_allclose(got["analogs"], float_file["analogs"], atol=0.5 + 1e-9)  # rounded to integers
    # coordinates within half a scale step (0.125 mm) of the float file's, missing markers at the same places
    np.testing.assert_array_equal(np.isnan(got["points"]), np.isnan(float_file["points"]))
    np.testing.assert_allclose(got["points"], float_file["points"], atol=0.125 + 1e-9)


def test_formats_left_to_ezc3d():
    layout = read_c3d_layout(WALK)
    params = ezc3d.c3d(str(WALK))["parameters"]
    assert decodable(layout, params)
    assert not decodable(replace(layout, processor=85), params)  # DEC floats
    assert not decodable(replace(layout, processor=86), params)  # MIPS, big-endian
    params["ANALOG"]["FORMAT"] = {"value": ["UNSIGNED"]}
    assert not decodable(layout, params)


def test_intel_file_marked_dec_is_refused_by_name(tmp_path):
    # the same bytes read as DEC floats give rates of 1e-42 Hz: refused by the header check, naming the file
    data = bytearray(WALK.read_bytes())
    data[(data[0] - 1) * 512 + 3] = 85
    f = tmp_path / "dec.c3d"
    f.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"dec\.c3d: is truncated or corrupt: .*ANALOG:RATE"):
        _load(f)


def test_more_than_32767_frames_read_as_ezc3d_reads_them(tmp_path):
    # POINT:FRAMES 33000 is stored as the int16 -32536; ezc3d crashed (SIGSEGV) on a one-frame copy that kept
    # it with 140 analog values a frame: the copy sets it to 1
    T = 33000
    rng = np.random.default_rng(5)
    trial = Trial(markers={"LASIS": np.column_stack([np.arange(T) * 1e-4, np.zeros(T), np.ones(T)])}, rate=100.0,
                  analogs={f"A{i}": rng.normal(size=10 * T) for i in range(14)}, analog_rate=1000.0)
    f = tmp_path / "long.c3d"
    write_c3d(f, trial)
    assert read_c3d_layout(f).frame_counts  # POINT:FRAMES is there to be patched in the copy
    assert_same_as_ezc3d(f)
    np.testing.assert_allclose(_load(f)["points"][0, :, 0], np.arange(T) * 0.1, rtol=1e-6)
