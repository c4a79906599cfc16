"""Gap bridging by the constant-acceleration Kalman/RTS smoother against known smooth signals."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.signal.gaps import BRIDGED, MISSING, OBSERVED, bridge_gaps

FS = 100.0
T_AXIS = np.arange(1000) / FS
COMPONENTS = [(0.3, 1.0, 0.2), (0.1, 2.3, 0.0)]   # amplitude, Hz, phase


def _signal():
    x0 = sum(A * np.sin(2 * np.pi * f * T_AXIS + p) for A, f, p in COMPONENTS)
    x1 = 0.02 * T_AXIS ** 2 + 0.1 * np.cos(2 * np.pi * 0.7 * T_AXIS)
    return np.column_stack([x0, x1])


def _quintic_bound(length_s):
    """Error bound of interpolating across a gap from position, velocity and acceleration at both
    ends (quintic Hermite): max|x^(6)| (L/2)^6 / 720, for the first column's components."""
    d6 = sum(A * (2 * np.pi * f) ** 6 for A, f, _ in COMPONENTS)
    return d6 * (length_s / 2) ** 6 / 720


@pytest.mark.parametrize("start, length", [(200, 1), (300, 5), (400, 10), (600, 30)])
def test_short_gaps_in_a_smooth_signal_are_bridged_within_the_interpolation_bound(start, length):
    x = _signal()
    missing = np.zeros_like(x, bool)
    missing[start:start + length, 0] = True
    y, status = bridge_gaps(x, missing, rate_hz=FS, max_gap_s=0.5)
    gap = slice(start, start + length)
    err = np.max(np.abs(y[gap, 0] - x[gap, 0]))
    assert err < 2 * _quintic_bound((length + 1) / FS) + 1e-6
    assert (status[gap, 0] == BRIDGED).all()
    assert (status[~missing] == OBSERVED).all()
    np.testing.assert_array_equal(y[~missing], x[~missing])   # observed samples untouched


def test_noisy_signal_gap_error_stays_near_the_noise_level():
    rng = np.random.default_rng(7)
    x = _signal()
    noisy = x + rng.normal(0.0, 1e-3, x.shape)     # 1 mm noise on metre-scale signals
    missing = np.zeros_like(x, bool)
    missing[200:210, 0] = True
    missing[500:530, 1] = True
    y, status = bridge_gaps(noisy, missing, rate_hz=FS)
    assert np.max(np.abs(y[200:210, 0] - x[200:210, 0])) < 0.01
    assert np.max(np.abs(y[500:530, 1] - x[500:530, 1])) < 0.015
    assert (status[missing] == BRIDGED).all()


def test_long_gaps_and_gaps_at_the_ends_stay_nan():
    x = _signal()
    missing = np.zeros_like(x, bool)
    missing[300:360, 0] = True          # 0.6 s > 0.5 s
    missing[:4, 1] = True               # leading gap: no extrapolation
    missing[-3:, 1] = True              # trailing gap
    x_nan = x.copy()
    x_nan[700:705, 1] = np.nan          # NaN counts as missing
    y, status = bridge_gaps(x_nan, missing, rate_hz=FS, max_gap_s=0.5)
    assert np.isnan(y[300:360, 0]).all() and (status[300:360, 0] == MISSING).all()
    assert np.isnan(y[:4, 1]).all() and (status[:4, 1] == MISSING).all()
    assert np.isnan(y[-3:, 1]).all() and (status[-3:, 1] == MISSING).all()
    assert (status[700:705, 1] == BRIDGED).all()
    assert np.max(np.abs(y[700:705, 1] - x[700:705, 1])) < 1e-4
    # exactly max_gap_s is still bridged
    m2 = np.zeros_like(x, bool)
    m2[300:350, 0] = True
    _, s2 = bridge_gaps(x, m2, rate_hz=FS, max_gap_s=0.5)
    assert (s2[300:350, 0] == BRIDGED).all()


def test_one_dimensional_input_and_bad_mask():
    x = _signal()[:, 0].copy()
    x[100:103] = np.nan
    y, status = bridge_gaps(x, rate_hz=FS)
    assert y.shape == x.shape and (status[100:103] == BRIDGED).all()
    with pytest.raises(InputError, match="mask"):
        bridge_gaps(np.zeros((10, 2)), np.zeros((10, 3), bool), rate_hz=FS)
