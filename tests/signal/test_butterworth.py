"""The state-variable Butterworth filter against analytic responses (HBM manual §5.1)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.signal import butterworth as bw
from gaittool.signal.butterworth import ZERO_LAG_FACTOR, butter_lowpass


def _gain(fs, f, fc, mode, seconds=6.0):
    """Measured amplitude ratio of the filter on a unit sinusoid, fitted on the steady middle."""
    t = np.arange(int(seconds * fs)) / fs
    u = np.sin(2 * np.pi * f * t)
    y, _, _ = butter_lowpass(u, cutoff_hz=fc, rate_hz=fs, mode=mode)
    mid = slice(len(t) // 3, 2 * len(t) // 3)
    basis = np.column_stack([np.sin(2 * np.pi * f * t[mid]), np.cos(2 * np.pi * f * t[mid])])
    coef, *_ = np.linalg.lstsq(basis, y[mid], rcond=None)
    return float(np.hypot(*coef))


def _sinc2(f, fs):
    """Gain of the first-order hold (linear interpolation) on a sampled sinusoid: sinc^2(f/fs)."""
    return float(np.sinc(f / fs) ** 2)


@pytest.mark.parametrize("mode, passes", [("zero-lag", 2), ("causal", 1)])
def test_minus_3db_at_cutoff_and_unit_dc_gain(mode, passes):
    # 1000 Hz: the hold's attenuation is negligible (sinc^4(0.006) = 0.99976)
    g = _gain(1000.0, 6.0, 6.0, mode)
    assert 20 * np.log10(g) == pytest.approx(-3.0103, abs=0.01)
    # 100 Hz: causal mode holds the input linearly (gain sinc^2(f/fs) on top of the Butterworth);
    # zero-lag mode holds it by cubic Hermite segments, whose error is O((f/fs)^4)
    g100 = _gain(100.0, 6.0, 6.0, mode)
    hold = _sinc2(6.0, 100.0) if mode == "causal" else 1.0
    assert g100 == pytest.approx(2 ** -0.5 * hold, rel=1e-3)
    # DC gain: a constant passes unchanged, derivatives are zero
    y, yd, ydd = butter_lowpass(np.full(300, 3.7), cutoff_hz=6.0, rate_hz=100.0, mode=mode)
    np.testing.assert_allclose(y, 3.7, rtol=0, atol=1e-12)
    np.testing.assert_allclose(yd, 0.0, atol=1e-9)
    np.testing.assert_allclose(ydd, 0.0, atol=1e-7)
    # a frequency well above the cutoff is attenuated as a Butterworth: |H|^2 per pass pair
    g30 = _gain(1000.0, 30.0, 6.0, mode)
    fp = 6.0 / ZERO_LAG_FACTOR if passes == 2 else 6.0
    expected = (1 / (1 + (30.0 / fp) ** 4)) if passes == 2 else (1 / math.sqrt(1 + (30.0 / 6.0) ** 4))
    assert g30 == pytest.approx(expected, rel=1e-2)


def test_causal_step_response_is_the_analytic_butterworth_step():
    fs, fc = 1000.0, 6.0
    t = np.arange(1000) / fs
    k0 = 100
    u = (np.arange(1000) >= k0).astype(float)
    y, yd, _ = butter_lowpass(u, cutoff_hz=fc, rate_hz=fs, mode="causal")
    a = 2 * np.pi * fc / math.sqrt(2)
    h = 1 / fs

    def s1(tt):  # integral of the unit step response 1 - e^{-at}(cos at + sin at)
        tt = np.maximum(tt, 0.0)
        return tt - (1 - np.exp(-a * tt) * np.cos(a * tt)) / a

    # the first-order hold turns the step into a ramp over [t_{k0-1}, t_{k0}]
    tau = t - t[k0 - 1]
    expected = (s1(tau) - s1(tau - h)) / h
    np.testing.assert_allclose(y, expected, atol=1e-12)
    overshoot = y.max() - 1
    assert overshoot == pytest.approx(math.exp(-math.pi), abs=2e-4)   # 4.32 % for zeta = 1/sqrt(2)
    assert yd[:k0 - 1].max() == 0.0


@pytest.mark.parametrize("fs", [100.0, 1000.0])
def test_zero_lag_derivatives_of_a_sum_of_sinusoids(fs):
    fc = 6.0
    fp = fc / ZERO_LAG_FACTOR
    t = np.arange(int(8 * fs)) / fs
    comps = [(0.8, 0.5, 0.3), (0.3, 1.2, 1.1), (0.1, 2.0, -0.4)]   # amplitude, Hz, phase
    u = sum(A * np.sin(2 * np.pi * f * t + p) for A, f, p in comps)
    y, yd, ydd = butter_lowpass(u, cutoff_hz=fc, rate_hz=fs, mode="zero-lag")
    # analytic: zero-phase gain G(f) = 1/(1+(f/fp)^4) (the cubic hold's error is O((f/fs)^4))
    ey = eyd = eydd = 0.0
    for A, f, p in comps:
        w = 2 * np.pi * f
        G = A / (1 + (f / fp) ** 4)
        ey = ey + G * np.sin(w * t + p)
        eyd = eyd + G * w * np.cos(w * t + p)
        eydd = eydd - G * w * w * np.sin(w * t + p)
    mid = slice(len(t) // 8, -len(t) // 8)
    assert np.max(np.abs(y - ey)[mid]) < 2e-4
    assert np.max(np.abs(yd - eyd)[mid]) < 2e-3 * np.max(np.abs(eyd))
    assert np.max(np.abs(ydd - eydd)[mid]) < 2e-3 * np.max(np.abs(eydd))
    # and the unfiltered analytic derivatives agree to within the filter's known 1-G attenuation
    true_yd = sum(A * 2 * np.pi * f * np.cos(2 * np.pi * f * t + p) for A, f, p in comps)
    assert np.max(np.abs(yd - true_yd)[mid]) < 0.02 * np.max(np.abs(true_yd))


def test_a_long_plate_signal_filters_in_blocks_to_the_analytic_response():
    """80 s at 1 kHz, a dropped sample at the first block boundary: the blocked passes (bounded
    memory) still give the analytic zero-phase gain 1/(1+(f/fp)^4), and y alone is the same y."""
    fs, fc = 1000.0, 6.0
    fp = fc / ZERO_LAG_FACTOR
    t = np.arange(80_000) / fs
    keep = np.ones(t.size, bool)
    keep[32_768] = False                        # the step across the first block boundary is 2 ms
    comps = [(400.0, 0.9, 0.2), (150.0, 2.7, 1.0)]   # N, Hz, phase
    u = sum(A * np.sin(2 * np.pi * f * t + p) for A, f, p in comps)
    y, yd, _ = butter_lowpass(u[keep], cutoff_hz=fc, time=t[keep], mode="zero-lag")
    expected = sum(A / (1 + (f / fp) ** 4) * np.sin(2 * np.pi * f * t + p) for A, f, p in comps)[keep]
    mid = slice(2000, -2000)
    assert np.max(np.abs(y - expected)[mid]) < 1e-3            # N, of 550 N peak
    expected_d = sum(A * 2 * np.pi * f / (1 + (f / fp) ** 4) * np.cos(2 * np.pi * f * t + p)
                     for A, f, p in comps)[keep]
    assert np.max(np.abs(yd - expected_d)[mid]) < 1e-3 * np.max(np.abs(expected_d))
    y_only = butter_lowpass(u[keep], cutoff_hz=fc, time=t[keep], mode="zero-lag", derivatives=False)
    np.testing.assert_array_equal(y_only, y)


@pytest.mark.parametrize("mode", ["zero-lag", "causal"])
def test_blocked_passes_equal_one_pass_over_the_whole_signal(mode, monkeypatch):
    """Block boundaries (state carried, Bessel slopes from the neighbours) leave no trace: 100 Hz,
    blocks of 50 steps against one block, with dropped frames on and beside the boundaries."""
    rng = np.random.default_rng(3)
    t = np.arange(1000) / 100.0
    keep = np.ones(t.size, bool)
    keep[[49, 50, 151, 300, 301, 302]] = False
    u = np.cumsum(rng.normal(size=(t.size, 3)), axis=0)[keep]
    monkeypatch.setattr(bw, "_BLOCK_STEPS", 50)
    blocked = butter_lowpass(u, cutoff_hz=6.0, time=t[keep], mode=mode)
    monkeypatch.setattr(bw, "_BLOCK_STEPS", 10**9)
    whole = butter_lowpass(u, cutoff_hz=6.0, time=t[keep], mode=mode)
    for a, b in zip(blocked, whole):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.max(np.abs(b)))


@pytest.mark.parametrize("mode", ["zero-lag", "causal"])
def test_dropped_frames_match_the_uniform_signal_at_the_kept_times(mode):
    fs = 100.0
    t = np.arange(800) / fs
    u = np.sin(2 * np.pi * 0.9 * t) + 0.4 * np.sin(2 * np.pi * 2.1 * t + 1.0)
    keep = np.ones(800, bool)
    keep[[150, 151, 420, 600]] = False          # a 2-frame drop and two single drops
    y, yd, ydd = butter_lowpass(u, cutoff_hz=6.0, rate_hz=fs, mode=mode)
    y2, yd2, ydd2 = butter_lowpass(u[keep], cutoff_hz=6.0, time=t[keep], mode=mode)
    # amplitudes: |y| ~1.4, |yd| ~10, |ydd| ~100. Zero-lag (cubic hold): the interpolation error
    # over a 3-sample step is O(h^4) * 4th derivative; causal (linear hold): u'' (3h)^2 / 8 ~ 0.01
    # for 30 ms, of which the filter passes about a third (ydd next to the drop: ~8 % in causal mode).
    tol = {"zero-lag": (1e-4, 2e-3, 0.2), "causal": (5e-3, 0.15, 10.0)}[mode]
    assert np.max(np.abs(y2 - y[keep])) < tol[0]
    assert np.max(np.abs(yd2 - yd[keep])) < tol[1]
    assert np.max(np.abs(ydd2 - ydd[keep])) < tol[2]
    # ignoring the dropped frames (a uniform time axis) is far worse near the drop
    y3, _, _ = butter_lowpass(u[keep], cutoff_hz=6.0, rate_hz=fs, mode=mode)
    near = slice(140, 200)
    assert np.max(np.abs(y3 - y[keep])[near]) > 10 * np.max(np.abs(y2 - y[keep])[near])


def test_columns_are_filtered_independently_and_nan_runs_restart():
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.standard_normal((400, 4)), axis=0)
    x[100:130, 1] = np.nan
    x[:5, 3] = np.nan
    y, yd, ydd = butter_lowpass(x, cutoff_hz=6.0, rate_hz=100.0)
    for j in (0, 2):
        yj, ydj, yddj = butter_lowpass(x[:, j], cutoff_hz=6.0, rate_hz=100.0)
        np.testing.assert_allclose(y[:, j], yj, rtol=0, atol=1e-10)
        np.testing.assert_allclose(yd[:, j], ydj, rtol=0, atol=1e-8)
    assert np.isnan(y[100:130, 1]).all() and np.isnan(yd[100:130, 1]).all() and np.isnan(ydd[:5, 3]).all()
    # after the gap the filter restarts: same as filtering the second run alone
    y_after, _, _ = butter_lowpass(x[130:, 1], cutoff_hz=6.0, rate_hz=100.0)
    np.testing.assert_allclose(y[130:, 1], y_after, atol=1e-10)
    y_before, _, _ = butter_lowpass(x[:100, 1], cutoff_hz=6.0, rate_hz=100.0)
    np.testing.assert_allclose(y[:100, 1], y_before, atol=1e-10)


def test_refuses_cutoffs_above_20_hz_and_above_nyquist():
    x = np.zeros(100)
    with pytest.raises(InputError, match="above the 20 Hz maximum"):
        butter_lowpass(x, cutoff_hz=25.0, rate_hz=1000.0)
    with pytest.raises(InputError, match="Nyquist"):
        butter_lowpass(x, cutoff_hz=15.0, rate_hz=25.0)
    with pytest.raises(InputError, match="strictly increasing"):
        butter_lowpass(x, cutoff_hz=6.0, time=np.r_[np.arange(50), np.arange(50)] / 100.0)
    with pytest.raises(InputError, match="mode"):
        butter_lowpass(x, cutoff_hz=6.0, rate_hz=100.0, mode="acausal")


@pytest.mark.parametrize("hold", ["cubic", "linear"])
@pytest.mark.parametrize("a, b", [(0, 499), (120, 380), (300, 499)])
def test_equal_steps_match_the_per_step_update(hold, a, b):
    """The equal-step path (scalar step integrals, the modal drive as a fixed combination of u and
    its slopes) against the per-step 2x2 update it replaces, on exactly equal steps (h = 2^-10 s, so
    both see the same h), for a block at either end of the signal and one inside it."""
    rng = np.random.default_rng(5)
    u = np.cumsum(rng.normal(size=(500, 3)), axis=0) + 50.0
    t = np.arange(500) * 2.0 ** -10
    w = 2 * math.pi * 7.5
    out = []
    for advance, step in ((bw._advance_uniform, 2.0 ** -10), (bw._advance_steps, np.full(b - a, 2.0 ** -10))):
        y, yd = np.full_like(u, np.nan), np.full_like(u, np.nan)
        y[a], yd[a] = u[a] + 0.3, np.array([1.5, -2.0, 0.25])
        advance(u, t, a, b, w, hold, y, yd, step)
        out.append((y[a:b + 1], yd[a:b + 1]))
    (y1, yd1), (y2, yd2) = out
    assert np.isfinite(y1).all() and np.abs(y1 - u[a:b + 1]).max() > 1.0   # a real filtering, not a copy
    np.testing.assert_allclose(y1, y2, rtol=0, atol=1e-12 * np.abs(y2).max())
    np.testing.assert_allclose(yd1, yd2, rtol=0, atol=1e-12 * np.abs(yd2).max())

