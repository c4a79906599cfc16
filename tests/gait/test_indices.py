"""GVS/GPS/MAP (Baker 2009) and GDI (Schwartz & Rozumalski 2008) on analytic cases."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.gait.indices import (GPS_VARIABLES, gait_deviation_index, gait_profile, gait_variable_score, gdi_model)
from gaittool.gait.normative import NormCurve, Normative

T = np.linspace(0, 1, 101)


def _norm(cycles_per_var=None):
    curves = {}
    for i, v in enumerate(GPS_VARIABLES):
        mean = 10 * np.sin(2 * np.pi * T + i)
        cyc = None if cycles_per_var is None else cycles_per_var[v]
        curves[f"angle:{v}"] = NormCurve(mean if cyc is None else cyc.mean(axis=0), np.full(101, 3.0), "deg",
                                         cycles=cyc)
    return Normative(name="test", curves=curves)


def test_gvs_constant_offset():
    ref = 20 * np.sin(2 * np.pi * T)
    assert gait_variable_score(ref + 4.0, ref) == pytest.approx(4.0)
    assert gait_variable_score(ref - 2.5, ref) == pytest.approx(2.5)
    np.testing.assert_allclose(gait_variable_score(np.vstack([ref + 1, ref + 3]), ref), [1, 3])


def test_gvs_sampled_every_2_percent():
    # a deviation at odd samples only (1 %, 3 %, ...) is invisible at Baker's 51 points
    ref = np.zeros(101)
    x = np.zeros(101)
    x[1::2] = 7.0
    assert gait_variable_score(x, ref) == 0.0
    # a sine of amplitude a has RMS a / sqrt(2) over whole periods (51 points include both ends: exact formula)
    a = 6.0
    x = a * np.sin(2 * np.pi * T)
    expected = np.sqrt(np.mean((a * np.sin(2 * np.pi * np.linspace(0, 1, 51))) ** 2))
    assert gait_variable_score(x, ref) == pytest.approx(expected)


def test_gvs_nan_ignored():
    ref = np.zeros(101)
    x = np.full(101, 2.0)
    x[:20] = np.nan
    assert gait_variable_score(x, ref) == pytest.approx(2.0)
    assert np.isnan(gait_variable_score(np.full(101, np.nan), ref))


def test_gps_and_map():
    norm = _norm()
    offsets = {v: float(i + 1) for i, v in enumerate(GPS_VARIABLES)}     # GVS_i = i + 1
    cycles = {s: {v: np.vstack([norm.curve("angle", v).mean + offsets[v]] * 3) for v in GPS_VARIABLES}
              for s in ("L", "R")}
    cycles["R"]["KneeFlex"] = cycles["R"]["KneeFlex"] + 10.0              # right knee GVS 17
    prof = gait_profile(cycles, norm)
    gl = np.array([offsets[v] for v in GPS_VARIABLES])
    gr = gl.copy()
    gr[GPS_VARIABLES.index("KneeFlex")] += 10
    assert prof.gvs["L"]["HipRot"] == pytest.approx(6.0)
    assert prof.gvs["R"]["KneeFlex"] == pytest.approx(17.0)
    assert prof.gps["L"] == pytest.approx(np.sqrt(np.mean(gl ** 2)))
    assert prof.gps["R"] == pytest.approx(np.sqrt(np.mean(gr ** 2)))
    # overall: 15 GVS, the pelvis counted once (left side)
    overall = np.concatenate([gl, gr[3:]])
    assert prof.gps["overall"] == pytest.approx(np.sqrt(np.mean(overall ** 2)))
    assert prof.n_cycles == {"L": 3, "R": 3} and prof.missing == ()


def test_gps_missing_variable():
    norm = _norm()
    cycles = {"L": {v: norm.curve("angle", v).mean[None] + 2.0 for v in GPS_VARIABLES if v != "FootProgress"}, "R": {}}
    prof = gait_profile(cycles, norm)
    assert prof.gps["L"] == pytest.approx(2.0)
    assert np.isnan(prof.gps["R"])
    assert "L FootProgress" in prof.missing and "R KneeFlex" in prof.missing


def _normal_cycles(rng, k):
    return {v: 10 * np.sin(2 * np.pi * T + i) + rng.normal(0, 2, (k, 1)) + rng.normal(0, 0.5, (k, 101))
            + rng.normal(0, 1, (k, 1)) * np.cos(2 * np.pi * T) for i, v in enumerate(GPS_VARIABLES)}


def test_gdi_controls_are_100_sd_10():
    rng = np.random.default_rng(7)
    cyc = _normal_cycles(rng, 40)
    model = gdi_model(_norm(cyc))
    assert model is not None and model.basis.shape == (459, 15)
    # the basis is orthonormal
    np.testing.assert_allclose(model.basis.T @ model.basis, np.eye(15), atol=1e-10)
    gdi = gait_deviation_index(cyc, model)
    # by construction (Schwartz 2008 eq. 4) the controls' GDI has mean 100 and SD 10
    assert gdi.mean() == pytest.approx(100.0)
    assert gdi.std(ddof=1) == pytest.approx(10.0)


def test_gdi_decreases_with_deviation():
    rng = np.random.default_rng(8)
    cyc = _normal_cycles(rng, 30)
    model = gdi_model(_norm(cyc))
    mean = {v: c.mean(axis=0, keepdims=True) for v, c in cyc.items()}
    values = [gait_deviation_index({v: m + (d if v == "KneeFlex" else 0.0) * np.sin(np.pi * T) for v, m in mean.items()},
                                   model)[0] for d in (2.0, 8.0, 20.0)]
    assert values[0] > values[1] > values[2]
    # a cycle at twice the feature-space distance from the control mean scores 10 ln 2 / sd(ln d_c) lower
    a_mean = model.control_mean_features
    direction = model.basis[:, 0] * 3.0
    x1 = model.basis @ a_mean + direction
    x2 = model.basis @ a_mean + 2 * direction
    split = lambda x: {v: np.repeat(x[i * 51:(i + 1) * 51], 2)[None, :101] for i, v in enumerate(GPS_VARIABLES)}
    g1, g2 = gait_deviation_index(split(x1), model)[0], gait_deviation_index(split(x2), model)[0]
    assert g1 - g2 == pytest.approx(10 * np.log(2) / model.ln_d_sd)


def test_gdi_needs_cycles():
    assert gdi_model(_norm()) is None
    rng = np.random.default_rng(9)
    cyc = _normal_cycles(rng, 10)
    cyc["KneeFlex"] = cyc["KneeFlex"][:5]       # not the same strides: no joint feature vectors
    assert gdi_model(_norm(cyc)) is None
    small = gdi_model(_norm(_normal_cycles(rng, 6)))
    assert small.basis.shape[1] == 5 and any("5 features" in n for n in small.notes)
