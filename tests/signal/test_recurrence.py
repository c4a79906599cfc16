"""The blocked scan of z[k] = mu z[k-1] + v[k] against the plain sequential recurrence."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.signal.recurrence import block_length, linear_recurrence


@pytest.mark.parametrize("n", [1, 7, 209, 210, 1000])
def test_blocked_scan_equals_the_sequential_recurrence(n):
    rng = np.random.default_rng(n)
    mu = np.exp(complex(-33.2, 33.2) * 1e-3)          # a 7.5 Hz pole at 1 kHz: blocks of 208 samples
    v = rng.normal(size=(n, 3)) + 1j * rng.normal(size=(n, 3))
    z0 = np.array([1.0 + 2.0j, -0.5j, 3.0])
    expected = np.empty_like(v)
    z = z0.copy()
    for k in range(n):
        z = mu * z + v[k]
        expected[k] = z
    assert block_length(mu, 10 ** 6) == 208
    np.testing.assert_allclose(linear_recurrence(mu, v, z0), expected, rtol=0, atol=1e-13 * np.abs(expected).max())
