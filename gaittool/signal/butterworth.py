"""The HBM-Gait low-pass filter: a 2nd-order Butterworth in state-variable form.

Array convention: axis 0 is the frame T, axis 1 the signal (column); time in s,
frequencies in Hz. Every column is filtered independently with the same filter.

The continuous-time system (HBM manual §5.1; van den Bogert's real-time filter,
``rtfilter.m`` in csu-hmc/GaitAnalysisToolKit) is

    y'' = w^2 (u - y) - sqrt(2) w y',        w = 2 pi fc,

whose transfer function w^2 / (s^2 + sqrt(2) w s + w^2) is the 2nd-order
Butterworth low-pass. Its state s = (y, y') is advanced from sample k to k+1 *exactly* over the actual
step h_k = t_{k+1} - t_k (so dropped frames and jittered time stamps are handled),
for an input held between samples by a polynomial u(s) = sum_j c_j s^j:

    s_{k+1} = Phi(h) s_k + sum_j c_j J_j(h),   Phi = expm(A h),
    J_0 = (I - Phi) e1,   J_j = j A^-1 J_{j-1} + h^j e1,

with A = [[0, 1], [-w^2, -sqrt(2) w]] (A^-1 B = -e1 because the DC gain is 1; the J_j
follow from integrating e^{A(h-s)} B s^j by parts). Phi has the closed form
e^{-a h} [cos(a h) I + sin(a h)/a (A + a I)], a = w/sqrt(2).

* causal mode (real time, no look-ahead): **first-order hold** (u linear between
  samples), the same input model as the trapezoidal rule of ``rtfilter.m`` but without
  its frequency warping. The hold attenuates the fundamental by sinc^2(f/fs)
  (6 Hz at 100 Hz: -0.10 dB; at 1000 Hz: -0.001 dB).
* zero-lag mode (offline): **cubic Hermite hold** with Bessel slopes (the slope of the
  parabola through each sample and its two neighbours), C1 between samples; its error is
  O((f/fs)^4), so the -3 dB point stays at the cutoff at 100 Hz (measured -3.015 dB at
  6 Hz) and the acceleration output has no kinks from the hold.

The velocity output is the state y'; the acceleration output is the state equation at
the sample, y'' = w^2 (u - y) - sqrt(2) w y' (exact for the continuous system; no
differencing, unlike ``rtfilter.m``).
"""
from __future__ import annotations

import math

import numpy as np

from gaittool.errors import InputError
from gaittool.signal.recurrence import linear_recurrence
from gaittool.runs import true_runs

MAX_CUTOFF_HZ = 20.0
"""Highest cutoff the HBM filter allows (manual §5.1)."""

ZERO_LAG_FACTOR = (math.sqrt(2.0) - 1.0) ** 0.25
"""Winter's correction for two passes of a 2nd-order Butterworth: fc_pass = fc / 0.8022.

Each pass has |H|^2 = 1 / (1 + (f/fp)^4); the forward-backward cascade has gain
|H|^2 = 1 / (1 + (f/fp)^4), equal to 1/sqrt(2) (-3 dB) at f = fc when
(fc/fp)^4 = sqrt(2) - 1 (Winter 2009, Biomechanics and Motor Control of Human
Movement, 4th ed., §3.4.4.3, correction factor C = (2^(1/n) - 1)^(1/(2 order)) with
n = 2 passes). No bilinear pre-warping is needed: the discretisation is exact.
"""

_MODES = ("zero-lag", "causal")
_MIN_RUN_FOR_SCAN = 16
_CHUNK_ELEMENTS = 1_000_000   # samples x columns filtered at once (~10 full-length arrays of them)
_BLOCK_STEPS = 32_768         # steps of a pass computed at once (its ~25 temporaries are this long)


def butter_lowpass(x, *, cutoff_hz: float = 6.0, rate_hz: float | None = None,
                   time=None, mode: str = "zero-lag", derivatives: bool = True):
    """Low-pass filter and differentiate signals with the HBM state-variable Butterworth.

    y'' = w^2 (u - y) - sqrt(2) w y', w = 2 pi fc, discretised exactly per step with a
    polynomial input hold: linear in causal mode, cubic Hermite in zero-lag mode (module
    docstring; HBM manual §5.1).

    Parameters
    ----------
    x : (T,) or (T, n) array_like, float
        Signals, one per column, any unit U. NaN marks missing samples.
    cutoff_hz : float, Hz
        -3 dB frequency of the whole filter (both passes in zero-lag mode); at most 20 Hz
        and below the Nyquist frequency.
    rate_hz : float, Hz, optional
        Uniform sampling rate; used when ``time`` is None.
    time : (T,) array_like, s, optional
        Sample times, strictly increasing (non-uniform steps allowed: dropped frames).
    mode : {"zero-lag", "causal"}
        ``"causal"``: one forward pass, the real-time filter of the manual (2nd order,
        phase lag). ``"zero-lag"``: a forward pass then a backward pass, each with cutoff
        fc / 0.8022 (:data:`ZERO_LAG_FACTOR`), so the combined 4th-order zero-phase
        filter is -3 dB at ``cutoff_hz``; the signal is padded at both ends by odd
        reflection over 1/fc s to reduce end transients.
    derivatives : bool
        False: return the filtered signal alone, without allocating the derivatives (a long
        1 kHz force-plate signal needs only y).

    Returns
    -------
    y, yd, ydd : arrays shaped like ``x`` (``y`` alone when ``derivatives`` is false)
        Filtered signal (U), its first (U/s) and second (U/s²) time derivatives. In zero-lag
        mode the derivatives come from the backward pass's state with the sign of the time
        reversal applied (yd = -dy/dtau, ydd = +d²y/dtau²).

    Notes
    -----
    Start: the state is initialised at the first sample of every run (position = first
    value, velocity = least-squares slope of the first samples, over 1/(8 fc) s, at least 3
    samples), which avoids the start transient of a zero state.
    NaN policy: NaN samples stay NaN in all three outputs, and the filter restarts
    (state re-initialised) on the first sample after each gap; a run of a single sample
    gives y = x, yd = ydd = 0. Bridge short gaps first (:func:`gaittool.signal.gaps.bridge_gaps`)
    where a continuous output is wanted.
    Speed: runs of equal steps go through a blocked scan of the filter's modal coordinate
    (:func:`gaittool.signal.recurrence.linear_recurrence`), other steps through a per-step 2x2
    update vectorised over the columns. A block whose time stamps are all equal steps (to 1e-9 of
    a step: a uniformly sampled signal) takes its step integrals as scalars, its modal drive as a
    fixed combination of the samples and their slopes (``_advance_uniform``: a 1 kHz plate 2x faster;
    within 1e-11 of the per-step update, which saw the time stamps' rounding as tiny step changes).
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim not in (1, 2):
        raise InputError(None, f"the signal to filter has {arr.ndim} dimensions, not 1 or 2",
                         "pass a (T,) or (T, n) array")
    squeeze = arr.ndim == 1
    X = arr.reshape(arr.shape[0], -1)
    T = X.shape[0]
    t = _time_axis(T, rate_hz, time)
    if mode not in _MODES:
        raise InputError(None, f"filter mode {mode!r} is unknown", "use 'zero-lag' or 'causal'")
    _check_cutoff(cutoff_hz, t)

    y = np.full_like(X, np.nan)
    yd = np.full_like(X, np.nan) if derivatives else None
    ydd = np.full_like(X, np.nan) if derivatives else None
    if T == 0 or X.shape[1] == 0:
        return _shape(y, yd, ydd, squeeze)
    finite = np.isfinite(X)
    if finite.all():
        groups = [(np.arange(X.shape[1]), np.ones(T, bool))]
    else:
        masks, inverse = np.unique(finite.T, axis=0, return_inverse=True)
        inverse = np.asarray(inverse).ravel()
        groups = [(np.flatnonzero(inverse == g), masks[g]) for g in range(len(masks))]
    width = max(1, _CHUNK_ELEMENTS // max(T, 1))       # columns per chunk: bounds the temporaries
    for group, mask in groups:
        for c0 in range(0, len(group), width):
            cols = group[c0:c0 + width]
            for a, b in true_runs(mask):
                ys, yds, ydds = _filter_run(X[a:b, cols], t[a:b], cutoff_hz, mode, derivatives)
                y[a:b, cols] = ys
                if derivatives:
                    yd[a:b, cols] = yds
                    ydd[a:b, cols] = ydds
    return _shape(y, yd, ydd, squeeze)


def _shape(y, yd, ydd, squeeze):
    if yd is None:
        return y[:, 0] if squeeze else y
    if squeeze:
        return y[:, 0], yd[:, 0], ydd[:, 0]
    return y, yd, ydd


def _time_axis(T: int, rate_hz, time) -> np.ndarray:
    """(T,) sample times in s from ``time`` or ``rate_hz``, validated."""
    if time is not None:
        t = np.asarray(time, dtype=float).ravel()
        if t.shape[0] != T:
            raise InputError(None, f"the filter got {t.shape[0]} time stamps for {T} samples",
                             "pass one time stamp per sample")
        if T > 1 and not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
            raise InputError(None, "the filter's time stamps are not finite and strictly increasing",
                             "drop repeated or missing time stamps before filtering")
        return t
    if rate_hz is None or not np.isfinite(rate_hz) or rate_hz <= 0:
        raise InputError(None, f"the filter needs a positive sampling rate, got {rate_hz!r}",
                         "pass rate_hz= or time=")
    return np.arange(T) / float(rate_hz)


def _check_cutoff(cutoff_hz: float, t: np.ndarray) -> None:
    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0:
        raise InputError(None, f"the filter cutoff of {cutoff_hz} Hz is not a positive frequency",
                         "choose a cutoff between 0 and 20 Hz (6 Hz is the gait default)")
    if cutoff_hz > MAX_CUTOFF_HZ:
        raise InputError(None, f"the filter cutoff of {cutoff_hz:g} Hz is above the 20 Hz maximum of the "
                               "HBM filter (manual section 5.1)",
                         "choose a cutoff of at most 20 Hz (6 Hz is the gait default)")
    if t.shape[0] > 1:
        nyquist = 0.5 / float(np.median(np.diff(t)))
        if cutoff_hz >= nyquist:
            raise InputError(None, f"the filter cutoff of {cutoff_hz:g} Hz is not below the Nyquist "
                                   f"frequency of {nyquist:g} Hz",
                             "lower the cutoff or sample faster")


def _filter_run(u: np.ndarray, t: np.ndarray, fc: float, mode: str, derivatives: bool = True):
    """Filter one gap-free run u (n, c) at times t (n,): y, yd, ydd (yd, ydd None without derivatives)."""
    n = u.shape[0]
    if n == 1:
        return u.copy(), np.zeros_like(u), np.zeros_like(u)
    if mode == "causal":
        y, yd, ydd = _pass(u, t, 2 * math.pi * fc, fc, accel=derivatives)
        return (y, yd, ydd) if derivatives else (y, None, None)
    fp = fc / ZERO_LAG_FACTOR
    w = 2 * math.pi * fp
    npad = int(min(n - 1, math.ceil((1.0 / fc) / float(np.median(np.diff(t))))))
    up = np.concatenate((2 * u[:1] - u[npad:0:-1], u, 2 * u[-1:] - u[-2:-npad - 2:-1]))
    tp = np.concatenate((2 * t[0] - t[npad:0:-1], t, 2 * t[-1] - t[-2:-npad - 2:-1]))
    yf, _, _ = _pass(up, tp, w, fp, hold="cubic", accel=False)
    # backward pass: tau = -t, reversed order
    del up
    yb, ydb, yddb = _pass(yf[::-1], -tp[::-1], w, fp, hold="cubic", accel=derivatives)
    sl = slice(npad, npad + n)
    if not derivatives:
        return yb[::-1][sl], None, None
    return yb[::-1][sl], -ydb[::-1][sl], yddb[::-1][sl]


def _pass(u: np.ndarray, t: np.ndarray, w: float, f: float, hold: str = "linear", *, accel: bool = True):
    """One forward pass of the state-variable filter, exact per step for the given input hold.

    u (n, c), t (n,) strictly increasing; returns y, yd (n, c) and ydd (n, c), or None when
    ``accel`` is false. ``hold="linear"``: first-order hold (causal). ``hold="cubic"``: C1
    piecewise-cubic Hermite input with Bessel slopes (derivative of the parabola through each
    sample and its two neighbours; needs one sample of look-ahead, used offline). With
    u(s) = sum_j c_j s^j on a step, s_{k+1} = Phi s_k + sum_j c_j J_j with J_0 = (I - Phi) e1 and
    J_j = j A^-1 J_{j-1} + h^j e1 (integration by parts, A^-1 B = -e1). The steps are taken in
    blocks of :data:`_BLOCK_STEPS`, the state carried from block to block, so that the
    temporaries stay bounded on long signals (a 10-minute plate at 1 kHz).
    """
    n = u.shape[0]
    y = np.empty_like(u)
    yd = np.empty_like(u)
    y[0] = u[0]
    yd[0] = _initial_slope(u, t, f)
    for a in range(0, n - 1, _BLOCK_STEPS):
        _advance(u, t, a, min(n - 1, a + _BLOCK_STEPS), w, hold, y, yd)
    if not accel:
        return y, yd, None
    ydd = u - y
    ydd *= w * w
    ydd -= (math.sqrt(2.0) * w) * yd
    return y, yd, ydd


def _advance(u, t, a: int, b: int, w: float, hold: str, y: np.ndarray, yd: np.ndarray) -> None:
    """Steps a..b-1 of :func:`_pass`: fill y, yd at samples a+1..b from the state at sample a."""
    h = np.diff(t[a:b + 1])
    step = (t[b] - t[a]) / (b - a)
    if b - a >= _MIN_RUN_FOR_SCAN and np.all(np.abs(h - step) <= 1e-9 * step):
        _advance_uniform(u, t, a, b, w, hold, y, yd, step)
    else:
        _advance_steps(u, t, a, b, w, hold, y, yd, h)


def _modal(w: float, h: float, hold: str):
    """For one step h: the modal pole lam = a(-1 + i), a = w / sqrt 2, and the weights kappa_j of the
    held input's coefficients c_j in the modal drive, v = sum_j kappa_j c_j, where the state s = (y, y')
    is 2 Re of the modal coordinate z (y = 2 Re z, y' = 2 Re lam z) and z_{k+1} = e^{lam h} z_k + v_k:
    kappa_j = (conj(lam) J_j1 - J_j2) / (conj(lam) - lam) with the step integrals J_j of :func:`_pass`."""
    a_ = w / math.sqrt(2.0)
    lam = complex(-a_, a_)
    lamc = lam.conjugate()
    return lam, [(lamc * complex(j1) - complex(j2)) / (lamc - lam) for j1, j2 in _step_integrals(w, h, hold)[1]]


def _step_integrals(w: float, h, hold: str):
    """The step transition's entries and the held input's step integrals J_j (j = 0..3 for the cubic
    hold, 0..1 for the linear one) of :func:`_pass`, for a step h (a scalar or per step):
    J_0 = (1 - p11, -p21), J_j = j A^-1 J_{j-1} + h^j e1, A = [[0, 1], [-w^2, -sqrt2 w]].
    Returns ((p11, p12, p21, p22), J)."""
    a_ = w / math.sqrt(2.0)
    e = np.exp(-a_ * h)
    cs = np.cos(a_ * h)
    sn = np.sin(a_ * h)
    p11 = e * (cs + sn)
    p12 = e * sn / a_
    p21 = -e * w * w * sn / a_
    p22 = e * (cs - sn)
    r2 = math.sqrt(2.0)
    J = [(1.0 - p11, -p21)]
    for j in (1, 2, 3) if hold == "cubic" else (1,):
        v1, v2 = J[-1]
        J.append((j * (-(r2 / w) * v1 - v2 / (w * w)) + h ** j, j * v1))
    return (p11, p12, p21, p22), J


def _advance_uniform(u, t, a: int, b: int, w: float, hold: str, y: np.ndarray, yd: np.ndarray, h: float) -> None:
    """:func:`_advance` for equal steps h (time stamps uniform to 1e-9 of a step): the step's
    integrals are scalars, so the modal drive v_k is a fixed combination of u_k, the slopes m_k,
    m_{k+1} and the chord slope s_k = (u_{k+1} - u_k) / h (the cubic's c2 = (3 s - 2 m_k - m_{k+1}) / h,
    c3 = (m_k + m_{k+1} - 2 s) / h^2 expanded), formed in a few passes over the block: the same
    filter as the per-step update to rounding (tests/signal/test_butterworth.py)."""
    lam, kappa = _modal(w, h, hold)
    n = b - a
    if hold == "cubic":   # slopes from the neighbours outside the block too (one sample each side)
        lo, hi = max(a - 1, 0), min(b + 2, u.shape[0])
        chord = np.diff(u[lo:hi], axis=0)
        chord /= h
        m = np.empty((hi - lo, u.shape[1]))
        np.add(chord[:-1], chord[1:], out=m[1:-1])
        m[1:-1] *= 0.5                                   # Bessel slope for equal steps
        m[0] = 1.5 * chord[0] - 0.5 * chord[1]           # the end parabola's slope (_bessel_slopes)
        m[-1] = 1.5 * chord[-1] - 0.5 * chord[-2]
        m = m[a - lo:a - lo + n + 1]
        sl = chord[a - lo:a - lo + n]
        k0, k1, k2, k3 = kappa
        weights = (k0, k1 - 2 * k2 / h + k3 / h ** 2, -k2 / h + k3 / h ** 2, 3 * k2 / h - 2 * k3 / h ** 2)
        terms = (u[a:b], m[:-1], m[1:], sl)
    else:
        sl = np.diff(u[a:b + 1], axis=0)
        sl /= h
        weights, terms = kappa, (u[a:b], sl)
    v = np.empty(sl.shape, complex)
    for part, weight in ((v.real, [c.real for c in weights]), (v.imag, [c.imag for c in weights])):
        np.multiply(terms[0], weight[0], out=part)
        for c, term in zip(weight[1:], terms[1:]):
            part += c * term
    lamc = lam.conjugate()
    z = linear_recurrence(np.exp(lam * h), v, (lamc * y[a] - yd[a]) / (lamc - lam))
    y[a + 1:b + 1] = 2.0 * z.real
    yd[a + 1:b + 1] = (-2.0 * lam.imag) * (z.real + z.imag)   # 2 Re(lam z), lam = a(-1 + i)


def _advance_steps(u, t, a: int, b: int, w: float, hold: str, y: np.ndarray, yd: np.ndarray, h: np.ndarray) -> None:
    """:func:`_advance` with a step of its own per sample (dropped frames, jittered time stamps)."""
    a_ = w / math.sqrt(2.0)
    (p11, p12, p21, p22), J = _step_integrals(w, h, hold)
    ub = u[a:b + 1]
    du = np.diff(ub, axis=0)
    if hold == "cubic":   # slopes from the neighbours outside the block too (one sample each side)
        lo, hi = max(a - 1, 0), min(b + 2, u.shape[0])
        m = _bessel_slopes(u[lo:hi], np.diff(t[lo:hi]))[a - lo:a - lo + b - a + 1]
        sl = du / h[:, None]
        coef = (ub[:-1], m[:-1], (3 * sl - 2 * m[:-1] - m[1:]) / h[:, None],
                (m[:-1] + m[1:] - 2 * sl) / (h * h)[:, None])
    else:
        coef = (ub[:-1], du / h[:, None])
    g1 = sum(Jj[0][:, None] * cj for Jj, cj in zip(J, coef))
    g2 = sum(Jj[1][:, None] * cj for Jj, cj in zip(J, coef))

    # split the steps into runs of equal h (indices relative to a)
    brk = np.flatnonzero(np.abs(np.diff(h)) > 1e-9 * h[1:]) + 1
    starts = np.concatenate(([0], brk))
    stops = np.concatenate((brk, [b - a]))
    lam = complex(-a_, a_)
    lamc = lam.conjugate()
    for s0, s1 in zip(starts, stops):
        k0 = a + s0
        if s1 - s0 >= _MIN_RUN_FOR_SCAN:
            mu = np.exp(lam * h[s0])
            z0 = (lamc * y[k0] - yd[k0]) / (lamc - lam)
            v = (lamc * g1[s0:s1] - g2[s0:s1]) / (lamc - lam)
            z = linear_recurrence(mu, v, z0)
            y[k0 + 1:a + s1 + 1] = 2.0 * z.real
            yd[k0 + 1:a + s1 + 1] = 2.0 * (lam * z).real
        else:
            for k in range(s0, s1):
                yk, ydk = y[a + k], yd[a + k]
                y[a + k + 1] = p11[k] * yk + p12[k] * ydk + g1[k]
                yd[a + k + 1] = p21[k] * yk + p22[k] * ydk + g2[k]


def _bessel_slopes(u: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(n, c) slopes of the parabola through each sample and its neighbours (non-uniform h)."""
    n = u.shape[0]
    sl = np.diff(u, axis=0) / h[:, None]
    m = np.empty_like(u)
    if n == 2:
        m[:] = sl[0]
        return m
    h0, h1 = h[:-1, None], h[1:, None]
    m[1:-1] = (h1 * sl[:-1] + h0 * sl[1:]) / (h0 + h1)
    # end points: slope of the same parabola at the end sample
    m[0] = sl[0] + (sl[0] - sl[1]) * h[0] / (h[0] + h[1])
    m[-1] = sl[-1] + (sl[-1] - sl[-2]) * h[-1] / (h[-1] + h[-2])
    return m


def _initial_slope(u: np.ndarray, t: np.ndarray, f: float) -> np.ndarray:
    """(c,) least-squares slope of the first samples (over 1/(8 f) s, at least 3 samples)."""
    n = u.shape[0]
    m = int(np.searchsorted(t, t[0] + 1.0 / (8.0 * f), side="right"))
    m = min(n, max(3, m))
    if m < 2:
        return np.zeros(u.shape[1])
    tt = t[:m] - t[:m].mean()
    return tt @ (u[:m] - u[:m].mean(axis=0)) / (tt @ tt)
