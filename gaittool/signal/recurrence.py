"""The first-order linear recurrence z[k] = mu z[k-1] + v[k], vectorised over columns and blocks.

A block of B samples is a weighted prefix sum: z[b0 + j] = mu^(j+1) z[b0 - 1]
+ mu^j sum_{i<=j} mu^(-i) v[b0 + i]; only the carry z[b0 - 1] runs from block to block. B is
chosen so that |mu|^(-B) <= 1e3, which keeps the prefix sum's rounding below about 1e-13 of the
signal (Blelloch 1990, "Prefix sums and their applications", on scans of linear recurrences).
"""
from __future__ import annotations

import math

import numpy as np

#: Largest growth |mu|^(-B) allowed inside one block (sets the rounding bound above).
MAX_BLOCK_GROWTH = 1e3


def block_length(mu: complex, n: int) -> int:
    """Samples per block for pole ``mu`` (|mu| < 1): |mu|^(-B) <= MAX_BLOCK_GROWTH, 1 <= B <= n."""
    decay = -math.log(max(abs(mu), 1e-300))
    if decay <= 0:
        return max(1, min(n, 64))
    return max(1, min(n, int(math.log(MAX_BLOCK_GROWTH) / decay)))


def linear_recurrence(mu: complex, v: np.ndarray, z_before: np.ndarray) -> np.ndarray:
    """z (n, m) complex with z[k] = mu z[k-1] + v[k] and z[-1] = ``z_before`` (m,).

    The same result as ``scipy.signal.lfilter([1], [1, -mu], v, axis=0, zi=mu * z_before)``.
    Per block, z[b0 + j] = mu^j (S_j + mu c_b) with S_j = sum_{i<=j} mu^-i v[b0 + i] and c_b the
    carry z[b0 - 1], formed in place in one array (a scaling, a prefix sum, an add and a scaling)."""
    v = np.asarray(v, dtype=complex)
    n, m = v.shape
    B = block_length(mu, n)
    nb = -(-n // B)
    j = np.arange(B)
    up = mu ** j                                     # mu^j
    down = mu ** (-j.astype(float))                  # mu^-j, at most MAX_BLOCK_GROWTH in size
    z = np.empty((nb * B, m), complex)
    np.multiply(v, np.resize(down, n)[:, None], out=z[:n])
    z[n:] = 0.0
    blocks = z.reshape(nb, B, m)
    np.cumsum(blocks, axis=1, out=blocks)            # S_j of every block
    carry = np.empty((nb, m), complex)               # z just before each block
    c = np.asarray(z_before, complex).copy()
    muB, last = mu ** B, up[-1]
    for b in range(nb):                              # n / B steps, each vectorised over the columns
        carry[b] = c
        c = last * blocks[b, -1] + muB * c
    carry *= mu
    blocks += carry[:, None, :]
    blocks *= up[None, :, None]
    return z[:n]
