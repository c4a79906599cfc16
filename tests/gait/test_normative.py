"""Normative file format, build_normative on known cycles, and format errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.gait.normative import (NormCurve, Normative, NormRange, build_normative, channel_key, read_normative,
                                     write_normative)
from gaittool.data import Channel, TrialResults


def _trial(name, knee_l, knee_r, pelvis_l, speed):
    ch = {
        "Rotation LKneeFlex": Channel("Rotation LKneeFlex", "deg", "L", 100.0, np.zeros(10), knee_l, "angle"),
        "Rotation RKneeFlex": Channel("Rotation RKneeFlex", "deg", "R", 100.0, np.zeros(10), knee_r, "angle"),
        "Rotation PelvicTil": Channel("Rotation PelvicTil", "deg", "", 100.0, np.zeros(10), None, "angle"),
        "L.Rotation PelvicTil": Channel("L.Rotation PelvicTil", "deg", "L", 100.0, np.empty(0), pelvis_l, "angle"),
        "Activation soleus_r": Channel("Activation soleus_r", "F/Fmax", "R", 100.0, np.zeros(10), knee_r / 100, "activation"),
    }
    side = {"parameters": {"walking_speed": {"": [speed, 0.01, 4]}, "stride_length": {"L": [1.3, 0.02, 2],
                                                                                     "R": [1.4, 0.02, 2]}}}
    return TrialResults(name=name, header={}, channels=ch, sidecar=side)


def test_channel_key():
    mk = lambda label, side, kind: Channel(label, "", side, 100.0, np.zeros(1), None, kind)
    assert channel_key(mk("Rotation LKneeFlex", "L", "angle")) == ("angle", "KneeFlex")
    assert channel_key(mk("R.Rotation PelvicTil", "R", "angle")) == ("angle", "PelvicTilt")
    assert channel_key(mk("Moment RHipAbAd", "R", "moment")) == ("moment", "HipAbAd")
    assert channel_key(mk("LProgression", "L", "angle")) == ("angle", "FootProgress")
    assert channel_key(mk("Activation glut_med1_l", "L", "activation")) == ("activation", "glut_med1")
    assert channel_key(mk("Walking.Speed", "", "parameter")) is None


def test_build_normative_statistics():
    rng = np.random.default_rng(3)
    k1l, k1r, k2l, k2r = (rng.normal(30, 5, (n, 101)) for n in (2, 3, 4, 1))
    p1, p2 = rng.normal(10, 2, (2, 101)), rng.normal(10, 2, (4, 101))
    norm = build_normative([_trial("a", k1l, k1r, p1, 1.2), _trial("b", k2l, k2r, p2, 1.4)])
    allk = np.vstack([k1l, k1r, k2l, k2r])
    c = norm.curve("angle", "KneeFlex")
    np.testing.assert_allclose(c.mean, allk.mean(axis=0))
    np.testing.assert_allclose(c.sd, allk.std(axis=0, ddof=1))
    assert c.n == 10 and c.cycles.shape == (10, 101)
    np.testing.assert_allclose(norm.curve("angle", "PelvicTilt").mean, np.vstack([p1, p2]).mean(axis=0))
    # the left cycles come before the right ones within a trial: stride alignment across channels
    np.testing.assert_array_equal(c.cycles[:2], k1l)
    assert norm.curve("activation", "soleus").n == 4
    ws = norm.parameters["walking_speed"]
    assert ws.mean == pytest.approx(1.3) and ws.sd == pytest.approx(np.std([1.2, 1.4], ddof=1))
    assert ws.low == pytest.approx(1.3 - ws.sd) and ws.high == pytest.approx(1.3 + ws.sd)
    assert norm.parameters["stride_length"].mean == pytest.approx(1.35)


def test_roundtrip_with_nan_and_cycles(tmp_path):
    mean = np.linspace(0, 10, 101)
    sd = np.full(101, 2.0)
    sd[5] = np.nan
    cyc = np.vstack([mean - 1, mean + 1])
    n = Normative(name="lab", source="me", curves={"angle:KneeFlex": NormCurve(mean, sd, "deg", 2, cyc)},
                  parameters={"cadence": NormRange(110.0, 5.0, 105.0, 115.0, "steps/min")})
    back = read_normative(write_normative(n, tmp_path / "lab.json"))
    np.testing.assert_allclose(back.curve("angle", "KneeFlex").mean, mean, atol=1e-6)
    assert np.isnan(back.curve("angle", "KneeFlex").sd[5])
    np.testing.assert_allclose(back.curve("angle", "KneeFlex").cycles, cyc, atol=1e-6)
    assert back.parameters["cadence"] == NormRange(110.0, 5.0, 105.0, 115.0, "steps/min")
    assert back.has_cycles("angle", "KneeFlex")


def test_range_defaults_from_sd(tmp_path):
    path = tmp_path / "n.json"
    path.write_text(json.dumps({"format": "gaittool-normative", "version": 1, "curves": {},
                                "parameters": {"cadence": {"mean": 100, "sd": 4}, "walking_speed": {"low": 1.0, "high": 1.4}}}))
    n = read_normative(path)
    assert (n.parameters["cadence"].low, n.parameters["cadence"].high) == (96, 104)
    assert n.parameters["walking_speed"].mean == pytest.approx(1.2)


@pytest.mark.parametrize("data, match", [
    ({"format": "other"}, "not a gaittool normative file"),
    ({"format": "gaittool-normative", "curves": {"KneeFlex": {"mean": [0] * 101, "sd": [0] * 101}}}, "kind:Base"),
    ({"format": "gaittool-normative", "curves": {"angle:KneeFlex": {"mean": [0] * 51, "sd": [0] * 101}}}, "101"),
    ({"format": "gaittool-normative", "curves": {"angle:KneeFlex": {"mean": [0] * 101}}}, "'sd'"),
])
def test_bad_files(tmp_path, data, match):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=match) as err:
        read_normative(path)
    assert str(path) in str(err.value)


def test_left_pelvic_obliquity_is_mirrored():
    # the results hold obliquity once ("right side up +"): a symmetric gait gives opposite signs on the
    # left and right cycles; per side "own side up +" they coincide
    x = np.sin(2 * np.pi * np.linspace(0, 1, 101))[None] * 5
    mk = lambda side, cyc: Channel(f"{side}.Rotation PelvicObl", "deg", side, 100.0, np.empty(0), cyc, "angle")
    tr = TrialResults("t", {}, {"L.Rotation PelvicObl": mk("L", -x), "R.Rotation PelvicObl": mk("R", x)}, {})
    c = build_normative([tr]).curve("angle", "PelvicObl")
    np.testing.assert_allclose(c.mean, x[0])
    np.testing.assert_allclose(c.sd, 0, atol=1e-12)
    from gaittool.gait.normative import side_sign
    assert side_sign("angle", "PelvicTilt", "L") == 1 and side_sign("angle", "PelvicRot", "L") == -1
    assert side_sign("angle", "PelvicRot", "R") == 1
