"""Runs of True in a 1-D boolean mask: the one run-finder every stage uses (gaps, contacts, dropouts)."""
from __future__ import annotations

import numpy as np


def true_runs(mask) -> list[tuple[int, int]]:
    """Half-open ``[(start, stop), ...]`` of the runs of True in a (T,) mask, in order.

    The edges are where diff([False, mask, False]) is +1 (start) or -1 (stop)."""
    m = np.concatenate(([False], np.asarray(mask, bool).ravel(), [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))
