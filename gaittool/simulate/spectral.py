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


def smooth_fit(x: np.ndarray, weight: np.ndarray, *, harmonics: int, corner: float) -> np.ndarray:
    """The smooth periodic curve that best fits weighted samples x (N, ...) over one period.

    c(t) = a_0 + sum_{k<=K} a_k cos(2 pi k n / N) + b_k sin(2 pi k n / N) minimises
    sum_n w_n |c_n - x_n|^2 + (sum_n w_n / 2) sum_k (k / corner)^4 (a_k^2 + b_k^2)
    (penalised least squares with an acceleration-like roughness, e.g. Green & Silverman 1994,
    *Nonparametric Regression and Generalized Linear Models*, ch. 2): harmonics below ``corner``
    follow the data where it has weight, those above are damped as k^-4, so a correction known
    only over part of the period (w = 0 elsewhere) is joined smoothly instead of ringing.
    """
    N = x.shape[0]
    n = np.arange(N) / N
    k = np.arange(1, harmonics + 1)
    arg = 2 * np.pi * np.outer(n, k)
    B = np.concatenate([np.ones((N, 1)), np.cos(arg), np.sin(arg)], 1)
    w = np.asarray(weight, float)
    pen = np.concatenate([[0.0], (k / corner) ** 4, (k / corner) ** 4]) * w.sum() / 2
    A = B.T @ (w[:, None] * B) + np.diag(pen + 1e-12 * w.sum())
    flat = x.reshape(N, -1)
    coef = np.linalg.solve(A, B.T @ (w[:, None] * flat))
    return (B @ coef).reshape(x.shape)
