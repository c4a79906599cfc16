"""MoXie writer and tolerant reader: schema validity, round trip within the printed precision,
missing samples, namespaces, element order, bad files."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.io.decimal_text import format_decimal_lists
from gaittool.io.mox import NAMESPACE, format_decimals, missing_runs, read_mox, restore_missing, write_mox
from gaittool.data import Channel

xmlschema = pytest.importorskip("xmlschema")
SPEC = Path(__file__).resolve().parents[2] / ".." / "shared" / "spec" / "mox"
XSD = SPEC / "moxie_viewer.xsd"


@pytest.fixture(scope="module")
def schema():
    if not XSD.exists():
        pytest.skip(f"{XSD} is absent")
    return xmlschema.XMLSchema(str(XSD))


def _channels(seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(250) / 100.0
    knee = 30 * np.sin(2 * np.pi * t) + rng.normal(0, 1, 250)
    knee[20:25] = np.nan
    return {
        "Rotation RKneeFlex": Channel("Rotation RKneeFlex", "deg", "R", 100.0, knee, rng.normal(20, 5, (3, 101)), "angle"),
        "FP1.Force.Z": Channel("FP1.Force.Z", "N", "", 100.0, rng.uniform(-5, 900, 250), None, "grf"),
        "Activation soleus_l": Channel("Activation soleus_l", "F/Fmax", "L", 100.0, rng.uniform(0, 1, 250),
                                       rng.uniform(0, 1, (2, 101)), "activation"),
        "L.Step.Length": Channel("L.Step.Length", "m", "L", 0.0, np.array([0.612345]), None, "parameter"),
        "Odd <label> & co": Channel("Odd <label> & co", "", "", 100.0, np.full(250, np.nan), None, "other"),
    }


HEADER = {"videofile": "walk01.avi", "original_datafile": "walk01.c3d", "walking_velocity": 1.23,
          "patient": {"name": "A. Tester", "id": "P-001", "birth_date": "1970-05-04"},
          "trial": {"date": "2026-12-13", "time": "14:05:00", "number": 2, "condition": "barefoot", "body_side": "L"}}


def test_written_file_is_schema_valid(tmp_path, schema):
    path = write_mox(tmp_path / "walk01.mox", HEADER, _channels(),
                     cycle_times={"Rotation RKneeFlex": [(0.1, 1.1), (1.1, 2.1), (2.1, 2.45)]})
    schema.validate(str(path))          # raises on any violation


def test_round_trip_within_printed_precision(tmp_path):
    chans = _channels()
    path = write_mox(tmp_path / "walk01.mox", HEADER, chans)
    header, back = read_mox(path)
    assert list(back) == list(chans)
    for label, ch in chans.items():
        got = back[label]
        assert (got.unit, got.side, got.rate) == (ch.unit, ch.side, ch.rate)
        ok = np.isfinite(ch.data)
        # angles 3 decimals, forces 2, activations 5, parameters 4 (labels.py)
        tol = {"Rotation RKneeFlex": 5e-4, "FP1.Force.Z": 5e-3, "Activation soleus_l": 5e-6, "L.Step.Length": 5e-5}.get(label, 5e-7)
        np.testing.assert_allclose(got.data[ok], ch.data[ok], atol=tol * 1.0001, rtol=0)
        if ch.cycles is not None:
            np.testing.assert_allclose(got.cycles, ch.cycles, atol=tol * 1.0001, rtol=0)
    assert back["Rotation RKneeFlex"].kind == "angle" and back["Odd <label> & co"].kind == "other"
    assert header["patient"] == HEADER["patient"]
    assert header["trial"] == HEADER["trial"]
    assert header["walking_velocity"] == 1.23 and header["filename"] == "walk01.mox"
    assert header["nr_of_channels"] == 5 and header["nr_of_samples"] == 250


def test_missing_samples_are_interpolated_and_recoverable(tmp_path):
    chans = _channels()
    knee = chans["Rotation RKneeFlex"].data
    path = write_mox(tmp_path / "m.mox", HEADER, chans)
    _, back = read_mox(path)
    got = back["Rotation RKneeFlex"].data
    # the gap 20..24 holds the straight line between frames 19 and 25 (as printed, 3 decimals)
    line = np.interp(np.arange(20, 25), [19, 25], [knee[19], knee[25]])
    np.testing.assert_allclose(got[20:25], line, atol=1e-3)
    assert missing_runs(knee) == [[20, 25]]
    restored = restore_missing(got, missing_runs(knee))
    np.testing.assert_array_equal(np.isnan(restored), np.isnan(knee))
    # an all-missing channel: zeros and <show>false</show>
    assert np.all(back["Odd <label> & co"].data == 0)
    assert "<show>false</show>" in path.read_text()


def test_missing_runs_edges():
    assert missing_runs(np.array([np.nan, 1, 2, np.nan, np.nan])) == [[0, 1], [3, 5]]
    assert missing_runs(np.array([1.0, np.inf])) == [[1, 2]]
    assert missing_runs(np.ones(3)) == []
    x = np.arange(6.0).reshape(2, 3)
    assert np.isnan(restore_missing(x, [[2, 4]])).tolist() == [[False, False, True], [True, False, False]]


def test_cycle_boundaries_are_25hz_vitc(tmp_path):
    path = write_mox(tmp_path / "v.mox", HEADER, _channels(),
                     cycle_times={"Rotation RKneeFlex": [(0.1, 1.1), (1.1, 2.1), (2.1, 2.45)]})
    header, _ = read_mox(path)
    assert header["vitc_start"] == 0
    assert header["cycles"]["Rotation RKneeFlex"]["vitc"] == [[2, 28], [28, 52], [52, 61]]   # round(25 t)


def test_cycle_boundaries_round_half_to_even_and_fall_back(tmp_path):
    """The VITC of all cycles at once equals Python's round(25 t) per time (ties to even), the
    header's vitc_start for a time that is not finite, and consecutive fields past the times given."""
    chans = _channels()
    chans["Rotation RKneeFlex"] = Channel("Rotation RKneeFlex", "deg", "R", 100.0, chans["Rotation RKneeFlex"].data,
                                          np.random.default_rng(3).normal(20, 5, (4, 101)), "angle")
    times = [(0.02, 0.06), (np.nan, 0.1), (0.3, np.inf)]   # 25 t = 0.5, 1.5, 2.5: ties
    path = write_mox(tmp_path / "t.mox", {**HEADER, "vitc_start": 100}, chans,
                     cycle_times={"Rotation RKneeFlex": times})
    header, _ = read_mox(path)
    expected = [[100 + round(0.02 * 25), 100 + round(0.06 * 25)], [100, 100 + round(0.1 * 25)],
                [100 + round(0.3 * 25), 100], [103, 104]]
    assert expected == [[100, 102], [100, 102], [108, 100], [103, 104]]
    assert header["cycles"]["Rotation RKneeFlex"]["vitc"] == expected


def test_stored_mean_and_sd(tmp_path):
    chans = _channels()
    path = write_mox(tmp_path / "s.mox", HEADER, chans)
    header, _ = read_mox(path)
    cyc = chans["Rotation RKneeFlex"].cycles
    np.testing.assert_allclose(header["cycles"]["Rotation RKneeFlex"]["mean"], cyc.mean(axis=0), atol=5e-4)
    np.testing.assert_allclose(header["cycles"]["Rotation RKneeFlex"]["sd"], cyc.std(axis=0, ddof=1), atol=5e-4)


def test_decimal_lists_never_use_exponents():
    text = format_decimals(np.array([1e-9, -1e-9, 1e12, -0.00049]), 3)
    assert "e" not in text.lower()
    assert text.split() == ["0.000", "0.000", "1000000000000.000", "0.000"]   # no negative zero


def test_decimal_lists_match_python_formatting():
    """Against Python's correctly rounded %.df on values of every magnitude, many lists at once."""
    rng = np.random.default_rng(7)
    lists = [rng.normal(0, 10.0 ** rng.integers(-3, 8), rng.integers(0, 300)) for _ in range(40)]
    for decimals in (0, 1, 3, 6):
        for values, text in zip(lists, format_decimal_lists(lists, decimals)):
            expected = [f"{v:.{decimals}f}" for v in values]
            expected = [e[1:] if e.startswith("-") and float(e) == 0 else e for e in expected]
            assert text.split() == expected


@pytest.mark.parametrize("namespace", ["http://www.smalll.nl/vumc/rev/moxy", "http://www.small.nl/vumc/rev/moxie", None])
def test_reader_ignores_the_namespace(tmp_path, namespace):
    path = write_mox(tmp_path / "a.mox", HEADER, _channels())
    text = path.read_text()
    if namespace is None:
        text = text.replace(f' xmlns="{NAMESPACE}"', "")
    else:
        text = text.replace(f'xmlns="{NAMESPACE}"', f'xmlns="{namespace}"')
    other = tmp_path / "b.mox"
    other.write_text(text)
    _, a = read_mox(path)
    _, b = read_mox(other)
    assert list(a) == list(b)
    np.testing.assert_array_equal(a["FP1.Force.Z"].data, b["FP1.Force.Z"].data)


def test_reader_takes_prefixed_elements_in_any_order(tmp_path):
    text = f"""<?xml version="1.0"?>
<m:moxie_viewer_datafile xmlns:m="{NAMESPACE}">
  <m:viewer_data>
    <m:viewer_channel>
      <m:raw_channel_data><m:channel_data>1.5 2.5 3.5</m:channel_data><m:sampling_frequency>50</m:sampling_frequency></m:raw_channel_data>
      <m:channel_engineering_units>deg</m:channel_engineering_units>
      <m:channel_label>Rotation LKneeFlex</m:channel_label>
    </m:viewer_channel>
    <m:viewer_channel>
      <m:channel_label>Vendor.Thing</m:channel_label>
      <m:future_element>kept going</m:future_element>
      <m:processed_channel_data><m:sampling_frequency>10</m:sampling_frequency><m:channel_data>7</m:channel_data></m:processed_channel_data>
    </m:viewer_channel>
  </m:viewer_data>
  <m:viewer_header><m:videofile>x.avi</m:videofile><m:filename>x.mox</m:filename><m:new_field>5</m:new_field></m:viewer_header>
</m:moxie_viewer_datafile>"""
    path = tmp_path / "x.mox"
    path.write_text(text)
    header, ch = read_mox(path)
    assert ch["Rotation LKneeFlex"].data.tolist() == [1.5, 2.5, 3.5]
    assert ch["Rotation LKneeFlex"].rate == 50 and ch["Rotation LKneeFlex"].side == "L"   # side from the label table
    assert ch["Vendor.Thing"].data.tolist() == [7.0] and ch["Vendor.Thing"].kind == "other"
    assert header["filename"] == "x.mox" and header["other"] == {"new_field": "5"}


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        read_mox(tmp_path / "absent.mox")
    text = tmp_path / "text.mox"
    text.write_text("time,knee\n0,1\n")
    with pytest.raises(InputError, match=r"text\.mox: is not an XML file"):
        read_mox(text)
    other = tmp_path / "other.mox"
    other.write_text('<?xml version="1.0"?><svg xmlns="http://www.w3.org/2000/svg"/>')
    with pytest.raises(InputError, match=r"root element <svg>, not a MoXie viewer file"):
        read_mox(other)
    broken = tmp_path / "broken.mox"
    broken.write_text("<moxie_viewer_datafile><viewer_data><viewer_channel><channel_label>K</channel_label>"
                      "<raw_channel_data><sampling_frequency>100</sampling_frequency>"
                      "<channel_data>1 2 x3</channel_data></raw_channel_data></viewer_channel></viewer_data>"
                      "</moxie_viewer_datafile>")
    with pytest.raises(InputError, match="channel K holds 'x3', which is not a number"):
        read_mox(broken)


@pytest.mark.parametrize("field, value, message", [
    (("patient", "birth_date"), "04/05/1970", "patient.birth_date is '04/05/1970', not a date YYYY-MM-DD"),
    (("trial", "time"), "2pm", "trial.time is '2pm', not a time HH:MM:SS"),
    (("trial", "number"), "two", "trial.number is 'two', not a whole number"),
    (("trial", "body_side"), "both", "trial.body_side is 'both'"),
])
def test_header_values_the_schema_cannot_hold(tmp_path, field, value, message):
    header = {"patient": dict(HEADER["patient"]), "trial": dict(HEADER["trial"])}
    header[field[0]][field[1]] = value
    with pytest.raises(InputError, match=message):
        write_mox(tmp_path / "h.mox", header, _channels())
    assert not (tmp_path / "h.mox").exists()


def test_write_is_atomic_on_failure(tmp_path):
    path = write_mox(tmp_path / "keep.mox", HEADER, _channels())
    before = path.read_bytes()
    with pytest.raises(InputError):
        write_mox(path, {"patient": {"birth_date": "yesterday"}}, _channels())
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["keep.mox"]


@pytest.mark.slow
def test_property_round_trip_with_nan_masks(tmp_path_factory):
    hypothesis = pytest.importorskip("hypothesis")
    from hypothesis import given, settings
    from hypothesis import strategies as st
    from hypothesis.extra.numpy import arrays

    values = arrays(np.float64, st.integers(1, 60),
                    elements=st.one_of(st.floats(-1e6, 1e6, allow_nan=False), st.just(np.nan)))

    @settings(max_examples=40, deadline=None)
    @given(data=values, decimals_label=st.sampled_from(["Rotation LHipFlex", "FP1.Force.X", "Activation soleus_r",
                                                         "Vendor.Channel"]))
    def check(data, decimals_label):
        from gaittool.io.mox import channel_decimals
        path = tmp_path_factory.mktemp("p") / "p.mox"
        write_mox(path, {}, {decimals_label: Channel(decimals_label, "", "", 100.0, data)})
        _, back = read_mox(path)
        got = restore_missing(back[decimals_label].data, missing_runs(data))
        np.testing.assert_array_equal(np.isnan(got), np.isnan(data))
        tol = 0.5 * 10.0 ** -channel_decimals(decimals_label)
        ok = np.isfinite(data)
        # printed precision: half a unit of the last decimal (plus float64 rounding of large values)
        assert np.all(np.abs(got[ok] - data[ok]) <= tol + 1e-12 * np.abs(data[ok]) + 1e-12)

    assert hypothesis is not None
    check()
