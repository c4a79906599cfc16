"""Channel.cycles_mean / cycles_sd: the gap-free path (np.mean, np.std) gives the very bits of
np.nanmean / np.nanstd, which the cycles with a gap still take."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.data import Channel


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_gap_free_mean_and_sd_are_nanmean_and_nanstd_to_the_bit(dtype):
    rng = np.random.default_rng(11)
    for n in (2, 3, 7, 35, 64):
        cycles = (rng.normal(0, 10.0 ** rng.uniform(-3, 3), (n, 101)) + rng.normal(0, 100)).astype(dtype)
        ch = Channel("Rotation RKneeFlex", "deg", "R", 100.0, np.zeros(10), cycles, "angle")
        assert ch.cycles_mean.dtype == np.nanmean(cycles, axis=0).dtype
        assert ch.cycles_mean.tobytes() == np.nanmean(cycles, axis=0).tobytes()
        assert ch.cycles_sd.tobytes() == np.nanstd(cycles, axis=0, ddof=1).tobytes()


def test_cycles_with_a_gap_ignore_it():
    cycles = np.array([[1.0, 2.0, np.nan], [3.0, 6.0, 5.0], [5.0, 7.0, 9.0]])
    ch = Channel("Rotation RKneeFlex", "deg", "R", 100.0, np.zeros(3), cycles, "angle")
    np.testing.assert_allclose(ch.cycles_mean, [3.0, 5.0, 7.0], rtol=1e-15)
    np.testing.assert_allclose(ch.cycles_sd, [2.0, np.sqrt(7.0), np.sqrt(8.0)], rtol=1e-15)
    one = Channel("Rotation RKneeFlex", "deg", "R", 100.0, np.zeros(3), cycles[:1], "angle")
    with pytest.warns(RuntimeWarning, match="Mean of empty slice"):   # the all-NaN column, as np.nanmean says
        mean = one.cycles_mean
    assert one.cycles_sd.tolist() == [0.0, 0.0, 0.0] and mean[:2].tolist() == [1.0, 2.0] and np.isnan(mean[2])
