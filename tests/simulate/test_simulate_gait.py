"""Gait patterns: Fourier representation and the typical amplitudes of adult walking."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.simulate.gait import default_cadence, fourier_eval, fourier_fit, make_pattern

PH = np.arange(1000) / 1000


def test_fourier_fit_recovers_a_trigonometric_polynomial_and_its_derivatives():
    y = 3.0 + 2.0 * np.cos(2 * np.pi * PH) - 1.5 * np.sin(2 * np.pi * 3 * PH)
    c = fourier_fit(y, 5)
    assert c[0] == pytest.approx(3.0)
    assert c[1] == pytest.approx(2.0) and c[6] == pytest.approx(-1.5)
    x = np.linspace(0, 1, 37)
    d1 = -2.0 * 2 * np.pi * np.sin(2 * np.pi * x) - 1.5 * 6 * np.pi * np.cos(6 * np.pi * x)
    d2 = -2.0 * (2 * np.pi) ** 2 * np.cos(2 * np.pi * x) + 1.5 * (6 * np.pi) ** 2 * np.sin(6 * np.pi * x)
    np.testing.assert_allclose(fourier_eval(c, x, 1), d1, atol=1e-9)
    np.testing.assert_allclose(fourier_eval(c, x, 2), d2, atol=1e-8)


def test_normal_pattern_has_typical_adult_amplitudes():
    """The fitted Schwartz et al. 2008 free-speed means: knee 59 deg at 72 %, 19 deg loading peak at
    ~12 %; hip +36.7 / -5.7 deg; ankle -18 deg at push-off; pelvis within a few degrees."""
    c = make_pattern("normal").clinical(PH)
    knee, hip, ankle = c["RKneeFlex"], c["RHipFlex"], c["RAnkleFlex"]
    assert 56 <= knee.max() <= 64 and 0.66 <= PH[np.argmax(knee)] <= 0.76          # peak swing flexion
    lr = knee[PH < 0.3]
    assert 15 <= lr.max() <= 20 and 0.08 <= PH[np.argmax(lr)] <= 0.18            # loading response
    assert 34 <= hip.max() <= 39 and -8 <= hip.min() <= -4
    push = ankle[(PH > 0.5) & (PH < 0.75)]
    assert -20 <= push.min() <= -15                                               # push-off plantar flexion
    for k in ("PelvicTilt", "PelvicObl", "PelvicRot"):
        assert np.ptp(c[k]) < 12.0


def test_left_leg_is_the_right_leg_half_a_cycle_later():
    c = make_pattern("normal").clinical(PH)
    for dof in ("HipFlex", "KneeFlex", "AnkleFlex", "HipAbAd"):
        np.testing.assert_allclose(c[f"L{dof}"], np.roll(c[f"R{dof}"], 500), atol=1e-9)
    # pelvic obliquity and rotation are antisymmetric over half a cycle, tilt symmetric
    np.testing.assert_allclose(c["PelvicRot"], -np.roll(c["PelvicRot"], 500), atol=1e-9)
    np.testing.assert_allclose(c["PelvicTilt"], np.roll(c["PelvicTilt"], 500), atol=1e-9)


def test_asymmetry_reduces_the_left_excursions():
    c = make_pattern("normal", asymmetry=0.2).clinical(PH)
    assert np.ptp(c["LKneeFlex"]) == pytest.approx(0.8 * np.ptp(c["RKneeFlex"]), rel=1e-6)


def test_presets_differ_where_they_should():
    n = make_pattern("normal").clinical(PH)
    crouch = make_pattern("crouch").clinical(PH)
    stiff = make_pattern("stiff_knee").clinical(PH)
    eq = make_pattern("equinus").clinical(PH)
    assert crouch["RKneeFlex"][PH < 0.5].min() > 25
    assert stiff["RKneeFlex"].max() < 0.8 * n["RKneeFlex"].max()
    assert eq["RAnkleFlex"].max() < 0


def test_bad_preset_and_speed_are_input_errors():
    with pytest.raises(InputError, match="preset"):
        make_pattern("running")
    with pytest.raises(InputError, match="speed"):
        make_pattern("normal", speed=5.0)


def test_default_cadence_grows_with_speed():
    assert default_cadence(1.35) == pytest.approx(113.0)
    assert default_cadence(1.0) < default_cadence(1.6)
