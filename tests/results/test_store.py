"""TRIAL.mox + TRIAL.gaittool.json: round trip, sidecar content, atomic pair, staleness."""
from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from gaittool._version import __version__
from gaittool.data import Quality
from gaittool.errors import InputError
from gaittool.io.mox import read_mox
from gaittool.results.channels import build_channels
from gaittool.results.store import (is_stale, make_sidecar, make_trial_results, read_results, result_paths,
                                    write_results)
from tests.results.synthetic import MASS, make_stages

# The MoXie schema (VUmc) carries no licence, so it is not shipped: validated where ../shared has it.
SPEC = Path(__file__).resolve().parents[2] / ".." / "shared" / "spec" / "mox"
XSD = SPEC / "moxie_viewer.xsd"

INPUTS = {"session/walk01.c3d": "a" * 64, "session/static.c3d": "b" * 64, "session/S01.model.json": "c" * 64}
OPTIONS = {"cutoff_hz": 6.0, "hjc": "harrington", "filter": "zero-lag"}


def make_results(name="walk01"):
    kin, dyn, mus, grf, gait = make_stages()
    channels = build_channels(kinematics=kin, dynamics=dyn, muscles=mus, grf=grf, gait=gait, mass=MASS,
                              belt_speeds={"belt": np.full(300, 1.2)})
    sidecar = make_sidecar(subject={"mass": MASS, "height": 1.78, "sex": "F"}, inputs=INPUTS, options=OPTIONS,
                           model_file="session/S01.model.json", model_sha256="c" * 64,
                           gait=gait, kinematics=kin, dynamics=dyn, muscles=mus)
    header = {"videofile": "", "original_datafile": "walk01.c3d", "walking_velocity": 1.2,
              "patient": {"name": "A. Tester", "id": "P1", "birth_date": "1970-01-01", "sex": "F"},
              "trial": {"date": "2026-12-13", "number": 1}}
    return make_trial_results(name, header, channels, sidecar)


@pytest.fixture(scope="module")
def results():
    return make_results()


def test_pair_is_written(tmp_path, results):
    path = write_results(tmp_path, results)
    assert path == tmp_path / "walk01.mox"
    assert json.loads((tmp_path / "walk01.gaittool.json").read_text())["subject"]["mass"] == MASS
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk01.gaittool.json", "walk01.mox"]


def test_written_mox_is_schema_valid(tmp_path, results):
    xmlschema = pytest.importorskip("xmlschema")
    if not XSD.exists():
        pytest.skip(f"{XSD} is absent (the MoXie schema has no licence to ship it)")
    xmlschema.XMLSchema(str(XSD)).validate(str(write_results(tmp_path, results)))


def test_round_trip_restores_values_nan_and_rates(tmp_path, results):
    write_results(tmp_path, results)
    back = read_results(tmp_path / "walk01")
    assert list(back.channels) == list(results.channels)
    for label, ch in results.channels.items():
        got = back.channels[label]
        assert (got.unit, got.side, got.kind, got.rate) == (ch.unit, ch.side, ch.kind, ch.rate), label
        np.testing.assert_array_equal(np.isnan(got.data), np.isnan(ch.data))
        from gaittool.io.mox import channel_decimals
        tol = 0.5 * 10.0 ** -channel_decimals(label) * 1.0001
        np.testing.assert_allclose(got.data, ch.data, atol=tol, rtol=0, equal_nan=True)
        if ch.cycles is None:
            assert got.cycles is None
        else:
            np.testing.assert_allclose(got.cycles, ch.cycles, atol=tol, rtol=0, equal_nan=True)
    # the marker gap (frames 10..13 of LHEE) and the COP below threshold came back as NaN
    assert np.isnan(back.channels["Residual Marker.LHEE"].data[10:14]).all()
    assert back.header["patient"]["sex"] == "F"      # kept through the sidecar (MoXie has no field)


def test_sidecar_content(tmp_path, results):
    write_results(tmp_path, results)
    side = json.loads((tmp_path / "walk01.gaittool.json").read_text())
    assert side["subject"] == {"mass": MASS, "height": 1.78, "sex": "F"}
    assert {"label": "Foot Off", "side": "R", "time": 0.7, "method": "zeni"} in side["events"]
    excluded = [c for c in side["cycles"] if c["reason"]]
    assert [(c["side"], c["start"], c["reason"]) for c in excluded] == [
        ("R", 1.1, "no clean plate contact"), ("L", 1.6, "gap in LHEE")]
    assert side["parameters"]["step_length"]["L"] == [0.61, 0.01, 2]
    prov = side["provenance"]
    assert prov["gaittool_version"] == __version__ and prov["inputs"] == INPUTS and prov["options"] == OPTIONS
    assert prov["model_file"] == {"path": "session/S01.model.json", "sha256": "c" * 64}
    typed = read_results(tmp_path / "walk01")                    # events and cycles, typed, as written
    assert typed.events == results.events and len(typed.cycles) == len(results.cycles)
    for got, want in zip(typed.cycles, results.cycles):
        assert (got.side, got.start, got.end, got.valid_kinematics, got.valid_kinetics, got.reason) == \
            (want.side, want.start, want.end, want.valid_kinematics, want.valid_kinetics, want.reason)
        assert got.foot_off == want.foot_off or (math.isnan(got.foot_off) and math.isnan(want.foot_off))
    back = read_results(tmp_path / "walk01").provenance          # the typed form, read back as written
    assert back == results.provenance and back.model_file == "session/S01.model.json"
    assert back.inputs == INPUTS and back.created == prov["created"] and "provenance" not in read_results(
        tmp_path / "walk01").sidecar
    q = side["quality"]
    assert q["bridged_frames"]["RKneeFlex"] == 5 and q["missing_frames"]["RKneeFlex"] == 0
    assert q["marker_residuals_mm"]["LHEE"]["missing_frames"] == 4
    assert q["reserves_Nm"]["R"]["RKneeFlex"]["rms"] == pytest.approx(0.25)
    assert q["notes"] == ["left cycle 2 excluded"]
    entry = side["mox"]["channels"]["Rotation RKneeFlex"]
    assert entry["cycle_times"] == [[0.1, 1.1], [1.1, 2.1]] and entry["rate"] == 100.0
    # the .mox cycle boundaries agree with the sidecar cycle times (25 Hz VITC)
    header, _ = read_mox(tmp_path / "walk01.mox")
    assert header["cycles"]["Rotation RKneeFlex"]["vitc"] == [[2, 28], [28, 52]]
    assert header["cycles"]["Moment RKneeFlex"]["vitc"] == [[2, 28]]
    assert "NaN" not in (tmp_path / "walk01.gaittool.json").read_text()


def test_read_by_any_of_the_three_paths(tmp_path, results):
    write_results(tmp_path, results)
    for p in ("walk01", "walk01.mox", "walk01.gaittool.json"):
        back = read_results(tmp_path / p)
        assert back.name == "walk01" and back.path == str(tmp_path / "walk01.mox")
    assert result_paths(tmp_path / "walk01.gaittool.json") == (tmp_path / "walk01.mox", tmp_path / "walk01.gaittool.json")


def test_foreign_mox_without_sidecar(tmp_path):
    mox = SPEC / "nwalk02.mox"
    if not mox.exists():
        pytest.skip(f"{mox} is absent")
    back = read_results(mox)
    assert back.sidecar == {} and len(back.channels) == 15


def test_failed_rename_keeps_the_old_pair(tmp_path, results, monkeypatch):
    write_results(tmp_path, results)
    old = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    real_replace = os.replace

    def failing(src, dst):
        if str(dst).endswith(".gaittool.json") and str(src).endswith(".tmp"):
            raise OSError("disk full")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", failing)
    newer = make_results()
    newer.channels["Rotation RKneeFlex"].data[:] = 1.0
    with pytest.raises(OSError, match="disk full"):
        write_results(tmp_path, newer)
    monkeypatch.setattr(os, "replace", real_replace)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == old
    assert is_stale(tmp_path / "walk01", inputs=INPUTS, options=OPTIONS) is False


def test_mismatched_pair_is_detected(tmp_path, results):
    write_results(tmp_path, results)
    mox = tmp_path / "walk01.mox"
    mox.write_text(mox.read_text().replace("<trial_number>1</trial_number>", "<trial_number>2</trial_number>"))
    with pytest.raises(InputError, match="walk01.mox: is not the file its sidecar walk01.gaittool.json was written with"):
        read_results(mox)
    assert is_stale(mox, inputs=INPUTS, options=OPTIONS) == "walk01.mox is not the file its sidecar was written with"


def test_staleness(tmp_path, results):
    assert is_stale(tmp_path / "walk01", inputs=INPUTS, options=OPTIONS) == "walk01.mox does not exist"
    write_results(tmp_path, results)
    assert is_stale(tmp_path / "walk01.mox", inputs=INPUTS, options=OPTIONS) is False
    changed = dict(INPUTS, **{"session/walk01.c3d": "d" * 64})
    assert is_stale(tmp_path / "walk01", inputs=changed, options=OPTIONS) == "input session/walk01.c3d has changed"
    fewer = {k: v for k, v in INPUTS.items() if "static" not in k}
    assert is_stale(tmp_path / "walk01", inputs=fewer, options=OPTIONS) == "input session/static.c3d is no longer used"
    moved = {k.replace("session/", "/elsewhere/"): v for k, v in INPUTS.items()}
    assert is_stale(tmp_path / "walk01", inputs=moved, options=OPTIONS) is False
    swapped = dict(INPUTS, **{"session/walk01.c3d": "b" * 64, "session/static.c3d": "a" * 64})
    assert is_stale(tmp_path / "walk01", inputs=swapped, options=OPTIONS) == "input session/static.c3d has changed"
    assert is_stale(tmp_path / "walk01", inputs=INPUTS, options=dict(OPTIONS, cutoff_hz=8.0)) == \
        "option cutoff_hz changed from 6.0 to 8.0"
    assert is_stale(tmp_path / "walk01", inputs=INPUTS, options=dict(OPTIONS, medial=True)) == "option medial was added"
    (tmp_path / "walk01.gaittool.json").unlink()
    assert is_stale(tmp_path / "walk01", inputs=INPUTS, options=OPTIONS) == "walk01.gaittool.json does not exist"


def test_other_version_is_stale(tmp_path, results):
    write_results(tmp_path, results)
    side_path = tmp_path / "walk01.gaittool.json"
    side = json.loads(side_path.read_text())
    side["provenance"]["gaittool_version"] = "0.0.1"
    side_path.write_text(json.dumps(side))
    assert is_stale(tmp_path / "walk01", inputs=INPUTS, options=OPTIONS) == \
        f"made by gaittool 0.0.1, this is gaittool {__version__}"


def test_bad_sidecar(tmp_path, results):
    write_results(tmp_path, results)
    (tmp_path / "walk01.gaittool.json").write_text("{not json")
    with pytest.raises(InputError, match="walk01.gaittool.json: is not a readable gaittool sidecar"):
        read_results(tmp_path / "walk01")
    (tmp_path / "walk01.gaittool.json").write_text('{"hello": 1}')
    with pytest.raises(InputError, match="is JSON but not a gaittool results sidecar"):
        read_results(tmp_path / "walk01")


def test_make_trial_results_checks_labels():
    from gaittool.data import Channel
    ch = Channel("Rotation RKneeFlex", "deg", "R", 100.0, np.zeros(3))
    with pytest.raises(ValueError, match="differs from its label"):
        make_trial_results("t", {}, {"wrong": ch}, {})
    tr = make_trial_results("t", {}, {ch.label: ch}, {})
    assert tr.header["nr_of_samples"] == 3 and tr.events == () and tr.quality == Quality() and \
        tr.provenance.gaittool_version == __version__


def test_non_integer_rate_is_kept_in_the_sidecar(tmp_path):
    from gaittool.data import Channel
    ch = Channel("Rotation RKneeFlex", "deg", "R", 119.88, np.linspace(0, 10, 12))
    write_results(tmp_path, make_trial_results("odd", {}, {ch.label: ch}, {}))
    assert "<sampling_frequency>120</sampling_frequency>" in (tmp_path / "odd.mox").read_text()
    assert read_results(tmp_path / "odd").channels[ch.label].rate == 119.88


def test_quality_is_typed_and_round_trips_with_sections_it_does_not_know(tmp_path, results):
    """The store alone turns Quality into the sidecar's JSON and back; another tool's section is kept in ``other``."""
    q = dataclasses.replace(results.quality, muscle_solver_paths={"active_set_certified": 0.75, "piqp": 0.25},
                            other={"toe_clearance_min_mm": 12.0})
    write_results(tmp_path, dataclasses.replace(results, quality=q))
    side = json.loads((tmp_path / "walk01.gaittool.json").read_text())
    assert list(side["quality"])[-2:] == ["notes", "toe_clearance_min_mm"]        # print order, unknown last
    back = read_results(tmp_path / "walk01").quality
    assert back == q and back.notes == ("left cycle 2 excluded",) and "quality" not in read_results(tmp_path / "walk01").sidecar
    assert back.reserves_Nm["R"]["RKneeFlex"]["rms"] == pytest.approx(0.25)
    assert dict(back.sections())["toe_clearance_min_mm"] == 12.0
