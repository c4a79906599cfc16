"""Runs of True in a 1-D boolean mask: the one run-finder every stage uses (gaps, contacts, dropouts)."""
from __future__ import annotations

import numpy as np


def true_runs(mask) -> list[tuple[int, int]]:
    """Half-open ``[(start, stop), ...]`` of the runs of True in a (T,) mask, in order.

    The edges are where diff([False, mask, False]) is +1 (start) or -1 (stop)."""
    d = np.diff(np.concatenate(([0], np.asarray(mask, bool).ravel().astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))
