"""Spectral calculus of periodic samples (the simulator's motion and loads both build on it).

(d/dt)^n <-> (i 2 pi k / T)^n on the discrete Fourier transform (Trefethen 2000, *Spectral
Methods in MATLAB*, ch. 3): exact for the trigonometric interpolant of the samples.
"""
from __future__ import annotations

import numpy as np


def spectral_derivative(x: np.ndarray, *, period: float, order: int = 1) -> np.ndarray:
    """d^order x / dt^order of periodic samples x (N, ...) over one period (s), by FFT.

    Negative orders integrate (the mean of the result is zero and the mean of x is ignored).
    The Nyquist term is dropped for odd orders.
    """
    N = x.shape[0]
    X = np.fft.rfft(x, axis=0)
    k = np.arange(X.shape[0])
    w = np.zeros(X.shape[0], complex)
    w[1:] = (2j * np.pi * k[1:] / period) ** order
    if order % 2 and N % 2 == 0:
        w[-1] = 0.0
    return np.fft.irfft(X * w.reshape((-1,) + (1,) * (x.ndim - 1)), n=N, axis=0)


def lowpass(x: np.ndarray, harmonics: int) -> np.ndarray:
    """Keep the first ``harmonics`` Fourier harmonics of periodic samples (N, ...)."""
    X = np.fft.rfft(x, axis=0)
    X[harmonics + 1:] = 0
    return np.fft.irfft(X, n=x.shape[0], axis=0)
