"""Peaks of a sampled signal with a minimum spacing and a minimum prominence.

Definitions as in the topographic sense used by ``scipy.signal.find_peaks`` (SciPy 1.1+, whose
documentation defines them): a peak is a sample greater than its neighbours (the middle of a flat
top); its prominence is its height above the higher of the two lowest points reached on either
side before a higher sample or the signal's end. Peaks closer than ``distance`` samples are thinned
from the highest down, then those below ``prominence`` are dropped.
"""
from __future__ import annotations

import numpy as np


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the strict local maxima of (n,) ``x``; a flat top gives its middle sample."""
    x = np.asarray(x, dtype=float)
    if len(x) < 3:
        return np.zeros(0, int)
    d = np.diff(x)
    nz = np.flatnonzero(d != 0)
    if len(nz) < 2:
        return np.zeros(0, int)
    rising = d[nz[:-1]] > 0
    falling = d[nz[1:]] < 0
    k = np.flatnonzero(rising & falling)
    left, right = nz[k] + 1, nz[k + 1]             # the flat top runs over left .. right
    return (left + right) // 2


def prominences(x: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Prominence of each peak of (n,) ``x`` (module docstring)."""
    x = np.asarray(x, dtype=float)
    out = np.empty(len(peaks))
    for i, p in enumerate(peaks):                     # a few peaks per second of signal
        higher_left = np.flatnonzero(x[:p] > x[p])
        lo = higher_left[-1] + 1 if len(higher_left) else 0
        higher_right = np.flatnonzero(x[p + 1:] > x[p])
        hi = p + 1 + higher_right[0] if len(higher_right) else len(x)
        out[i] = x[p] - max(np.min(x[lo:p + 1]), np.min(x[p:hi]))
    return out


def find_peaks(x: np.ndarray, *, distance: int = 1, prominence: float = 0.0) -> np.ndarray:
    """Indices (ascending) of the peaks of (n,) ``x`` at least ``distance`` samples apart, the
    higher one kept, with a prominence of at least ``prominence``."""
    x = np.asarray(x, dtype=float)
    peaks = local_maxima(x)
    if distance > 1 and len(peaks) > 1:
        keep = np.ones(len(peaks), bool)
        for i in np.argsort(x[peaks], kind="stable")[::-1]:   # highest first; of equal ones the later
            if keep[i]:
                near = np.abs(peaks - peaks[i]) < distance
                near[i] = False
                keep &= ~near
        peaks = peaks[keep]
    if prominence > 0 and len(peaks):
        peaks = peaks[prominences(x, peaks) >= prominence]
    return peaks
