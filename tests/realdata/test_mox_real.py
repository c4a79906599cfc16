"""The MoXie sample nwalk02.mox (../shared/spec/mox/): facts of the file, and a faithful rewrite."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaittool.io.mox import read_mox, write_mox

SPEC = (Path(__file__).resolve().parents[2] / ".." / "shared" / "spec" / "mox").resolve()
SAMPLE = SPEC / "nwalk02.mox"
EMG = ("glumx_R", "ABd_R", "rfem_R", "ADd_R", "semtn_R", "bifem_R", "valat_R", "vamed_R")
FP = ("FP - Force X", "FP - Force Y", "FP - Force Z", "FP - Moment X", "FP - Moment Y", "FP - Moment Z")


@pytest.fixture(scope="module")
def sample():
    if not SAMPLE.exists():
        pytest.skip(f"{SAMPLE} is absent")
    return read_mox(SAMPLE)


def test_channels_and_rates(sample):
    header, ch = sample
    assert header["nr_of_channels"] == 15 and len(ch) == 15
    assert list(ch) == ["Timecode"] + [f"EMG {m}" for m in EMG] + list(FP)
    assert all(c.rate == 100.0 for c in ch.values())
    assert len(ch["Timecode"].data) == 1130
    assert all(len(ch[k].data) == 1129 for k in list(ch)[1:])
    assert all(ch[f"EMG {m}"].side == "R" for m in EMG)          # from the short label's "_R"
    assert header["filename"] == "nwalk02.mox" and header["videofile"] == "nwalk02.AVI"
    assert header["original_datafile"] == "nwalk02.mdf" and header["vitc_start"] == 332585
    assert len(header["dlt_matrices"]) == 2 and header["dlt_matrices"][0][3] == pytest.approx(119.884916)


def test_emg_cycles(sample):
    header, ch = sample
    for m in EMG:
        label = f"EMG {m}"
        cycles = ch[label].cycles
        assert cycles.shape == (3, 101)
        stats = header["cycles"][label]
        assert stats["vitc"] == [[332597, 332625], [332625, 332652], [332652, 332681]]
        # the file's mean and SD (ddof = 1) are whole numbers truncated from those of the cycles
        assert np.all(np.abs(cycles.mean(axis=0) - stats["mean"]) < 1.0)
        assert np.all(np.abs(cycles.std(axis=0, ddof=1) - stats["sd"]) <= 1.0)
    assert ch["EMG glumx_R"].cycles[0, :5].tolist() == [2, 2, 3, 3, 3]


def test_timecode_is_25hz_vitc(sample):
    _, ch = sample
    tc = ch["Timecode"].data
    assert tc[0] == 332468 and np.all(np.diff(tc) >= 0)
    # 1130 samples at 100 Hz = 11.3 s = about 282 fields of 25 Hz video
    assert tc[-1] - tc[0] == pytest.approx(1130 / 100 * 25, abs=2)


def test_rewrite_is_schema_valid_and_equal(sample, tmp_path):
    xmlschema = pytest.importorskip("xmlschema")
    header, ch = sample
    path = write_mox(tmp_path / "nwalk02.mox", header, ch)
    xmlschema.XMLSchema(str(SPEC / "moxie_viewer.xsd")).validate(str(path))
    header2, ch2 = read_mox(path)
    assert list(ch2) == list(ch)
    for label in ch:
        np.testing.assert_allclose(ch2[label].data, ch[label].data, atol=5e-7)
        if ch[label].cycles is not None:
            np.testing.assert_array_equal(ch2[label].cycles, ch[label].cycles)
    assert header2["original_datafile"] == "nwalk02.mdf" and header2["vitc_start"] == 332585
    assert header2["cycles"]["EMG rfem_R"]["vitc"] == header["cycles"]["EMG rfem_R"]["vitc"]
    np.testing.assert_allclose(header2["dlt_matrices"], header["dlt_matrices"], atol=5e-7)
