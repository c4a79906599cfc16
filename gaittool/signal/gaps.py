"""Bridging short gaps in signals with a constant-acceleration Kalman filter and RTS smoother.

Array convention: axis 0 is the frame T, axis 1 the signal (column); time in s.

Model (per column): state (x, x', x''), white jerk of spectral density q,

    F = [[1, h, h^2/2], [0, 1, h], [0, 0, 1]],
    Q = q [[h^5/20, h^4/8, h^3/6], [h^4/8, h^3/3, h^2/2], [h^3/6, h^2/2, h]],

observing x (Bar-Shalom, Li & Kirubarajan 2001, Estimation with Applications to
Tracking and Navigation, §6.2.3, the discretised Wiener-process-acceleration model),
filtered forward and smoothed by Rauch-Tung-Striebel with filterpy's
``KalmanFilter.batch_filter`` and ``KalmanFilter.rts_smoother``.
"""
from __future__ import annotations

import numpy as np

from gaittool.errors import InputError
from gaittool.runs import true_runs

OBSERVED, BRIDGED, MISSING = 0, 1, 2
"""Values of the status array (the DOF status of :class:`gaittool.data.Kinematics`)."""

_B2_SQUARED = 11.0 / 20.0   # integral of the squared cardinal quadratic B-spline
_LAG = 4                    # second lag of the third differences (noise/jerk separation)


def bridge_gaps(x, missing=None, *, rate_hz: float, max_gap_s: float = 0.5):
    """Fill gaps of at most ``max_gap_s`` by Kalman/RTS smoothing; leave longer gaps NaN.

    Parameters
    ----------
    x : (T,) or (T, n) array_like, float
        Signals (any unit U); values where ``missing`` is True are ignored.
    missing : (T,) or (T, n) array_like of bool, optional
        True where a sample is missing. NaN samples of ``x`` count as missing too.
    rate_hz : float, Hz
        Sampling rate (uniform frames; DESIGN §3: frame-based time).
    max_gap_s : float, s
        Longest gap that is bridged: a gap of L missing samples is bridged when L / rate_hz <= max_gap_s.

    Returns
    -------
    x_filled : array shaped like ``x``
        Observed samples unchanged, bridged samples from the smoother, NaN elsewhere.
    status : int8 array shaped like ``x``
        0 observed, 1 bridged, 2 missing (long gap, or a gap at the start or end of the record).

    Notes
    -----
    Process noise, tuned from the signal itself: q = var(D3 x) / (11/20 h^5), where D3 x is the
    third difference of the observed contiguous samples and var a robust estimate (1.4826 MAD)^2;
    for white jerk of density q, var(D3 x) = (11/20) q h^5 (D3 of the triple integral is the
    integral against the quadratic B-spline). Measurement noise R = var(D3 x) / 2000, i.e. 1 % of
    the variance that white measurement noise alone would need to explain D3 x (var(D3 n) = 20 sigma^2):
    the smoother then follows the observed samples, and the fill is its constant-acceleration
    interpolant across the gap, insensitive to R.
    Each gap is smoothed on a window of max(8, L) observed-or-missing samples either side (the
    gap estimate depends on the nearest samples only); overlapping windows are merged.
    Gaps touching the start or end of the record are not extrapolated (status 2).
    NaN policy: NaN in ``x`` is missing; NaN stays where a gap is not bridged.
    """
    arr = np.asarray(x, dtype=float)
    squeeze = arr.ndim == 1
    X = arr.reshape(arr.shape[0], -1)
    if missing is None:
        miss = ~np.isfinite(X)
    else:
        m = np.asarray(missing, dtype=bool)
        if m.shape != arr.shape:
            raise InputError(None, f"the missing mask has shape {m.shape}, the signal {arr.shape}",
                             "pass a mask of the signal's shape")
        miss = m.reshape(X.shape) | ~np.isfinite(X)
    if not rate_hz or rate_hz <= 0:
        raise InputError(None, f"gap bridging needs a positive rate, got {rate_hz!r}", "pass rate_hz=")
    h = 1.0 / float(rate_hz)
    T, n = X.shape
    out = np.where(miss, np.nan, X)
    status = np.where(miss, MISSING, OBSERVED).astype(np.int8)
    max_len = int(np.floor(max_gap_s * rate_hz + 1e-9))
    for j in range(n):
        gaps = [(a, b) for a, b in true_runs(miss[:, j]) if a > 0 and b < T and (b - a) <= max_len]
        if not gaps:
            continue
        q, r = _noise(out[:, j], miss[:, j], h)
        for lo, hi, inner in _windows(gaps, T):
            seg = _smooth(out[lo:hi, j], miss[lo:hi, j], h, q, r)
            for a, b in inner:
                out[a:b, j] = seg[a - lo:b - lo]
                status[a:b, j] = BRIDGED
    if squeeze:
        return out[:, 0], status[:, 0]
    return out, status


def _windows(gaps, T):
    """Merge the gaps' smoothing windows [a - M, b + M) that overlap."""
    out = []
    for a, b in gaps:
        margin = max(8, b - a)
        lo, hi = max(0, a - margin), min(T, b + margin)
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
            out[-1][2].append((a, b))
        else:
            out.append([lo, hi, [(a, b)]])
    return out


def _robust_var(d: np.ndarray) -> float:
    d = d[np.isfinite(d)]
    if d.size < 3:
        return 0.0
    v = (1.4826 * np.median(np.abs(d - np.median(d)))) ** 2
    return float(v) if v > 0 else float(np.mean(d ** 2))


def _noise(x: np.ndarray, miss: np.ndarray, h: float) -> tuple[float, float]:
    """(q, R) from the third differences of the observed samples at lags 1 and 4.

    White measurement noise of variance R and white jerk of density q give
    var(D3_k x) = 20 R + (11/20) q (k h)^5 for the third difference at lag k; the two lags
    give both (negative estimates are clamped to a floor).
    """
    xo = np.where(miss, np.nan, x)
    v1 = _robust_var(xo[3:] - 3 * xo[2:-1] + 3 * xo[1:-2] - xo[:-3])
    k = _LAG
    v4 = _robust_var(xo[3 * k:] - 3 * xo[2 * k:-k] + 3 * xo[k:-2 * k] - xo[:-3 * k]) if len(x) > 3 * k else v1
    scale = float(np.nanmax(np.abs(xo))) if (~miss).any() else 1.0
    floor = (1e-9 * max(scale, 1e-6)) ** 2
    jerk = max((v4 - v1) / (k ** 5 - 1), v1 / k ** 5, floor)      # = (11/20) q h^5
    r = max((v1 - jerk) / 20.0, jerk / 2000.0, floor)
    return jerk / (_B2_SQUARED * h ** 5), r


def _smooth(z: np.ndarray, miss: np.ndarray, h: float, q: float, r: float) -> np.ndarray:
    """RTS-smoothed positions of one window (filterpy)."""
    from filterpy.kalman import KalmanFilter  # lazy: filterpy imports scipy.stats (~1.5 s), needed only for gaps
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.F = np.array([[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0, 0.0]])
    kf.Q = q * np.array([[h ** 5 / 20, h ** 4 / 8, h ** 3 / 6],
                         [h ** 4 / 8, h ** 3 / 3, h ** 2 / 2],
                         [h ** 3 / 6, h ** 2 / 2, h]])
    kf.R = np.array([[r]])
    obs = np.flatnonzero(~miss)
    # diffuse prior centred on the first observed sample (filterpy predicts before each update)
    spread = max(float(np.ptp(z[obs])), 1e-6 * max(1.0, float(np.abs(z[obs]).max())))
    kf.x = np.array([[z[obs[0]]], [0.0], [0.0]])
    kf.P = np.diag([spread ** 2, (spread / h) ** 2, (spread / h ** 2) ** 2])
    zs = [None if m else np.array([[v]]) for v, m in zip(z, miss)]
    mu, cov, _, _ = kf.batch_filter(zs)
    xs, _, _, _ = kf.rts_smoother(mu, cov)
    return xs[:, 0, 0]
