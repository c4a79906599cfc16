"""Property: any marker array with any NaN mask, and analog channels under any ANALOG:SCALE, survive a C3D round trip."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

from gaittool.io.c3d import read_c3d, write_c3d  # noqa: E402
from gaittool.io.trial import Trial  # noqa: E402

pytestmark = pytest.mark.slow


@st.composite
def trials(draw):
    T = draw(st.integers(1, 12))
    M = draw(st.integers(1, 4))
    xyz = draw(hnp.arrays(np.float64, (T, M, 3), elements=st.floats(-5.0, 5.0, allow_nan=False, width=32)))
    mask = draw(hnp.arrays(np.bool_, (T, M)))
    xyz[mask] = np.nan
    ratio = draw(st.integers(1, 4))
    ana = draw(hnp.arrays(np.float64, (T * ratio,), elements=st.floats(-100.0, 100.0, width=32)))
    scale = draw(st.sampled_from([1.0, 0.5, -1.0, 2.44140625e-4]))
    rate = draw(st.sampled_from([50.0, 100.0, 150.0]))
    return xyz, ana, ratio, scale, rate


@settings(max_examples=20, deadline=None)
@given(trials())
def test_round_trip(case):
    xyz, ana, ratio, scale, rate = case
    names = [f"M{i}" for i in range(xyz.shape[1])]
    tr = Trial(markers={n: xyz[:, i] for i, n in enumerate(names)}, rate=rate, analogs={"A1": ana},
               analog_rate=rate * ratio)
    with tempfile.TemporaryDirectory() as tmp:   # one folder per example, not one per test (tmp_path)
        _check_round_trip(Path(tmp) / "p.c3d", tr, xyz, ana, ratio, scale, rate)


def _check_round_trip(f, tr, xyz, ana, ratio, scale, rate):
    import ezc3d

    T, M, _ = xyz.shape
    names = [f"M{i}" for i in range(M)]
    write_c3d(f, tr)
    c = ezc3d.c3d(str(f))                      # store the analog channel under a non-unit ANALOG:SCALE
    c["parameters"]["ANALOG"]["SCALE"]["value"] = np.array([scale])
    c.write(str(f))
    back = read_c3d(f)
    assert back.n_frames == T and back.rate == rate
    for i, n in enumerate(names):
        got = back.markers[n]
        want = xyz[:, i]
        # NaN in exactly the same places, except a stored (0, 0, 0), which also reads as missing
        zero = np.all(want == 0.0, axis=1)
        np.testing.assert_array_equal(np.isnan(got).all(axis=1), np.isnan(want).all(axis=1) | zero)
        ok = ~np.isnan(got).any(axis=1)
        # float32 in mm: relative 2^-24 of |x| in mm, i.e. ~6e-8 |x| m
        np.testing.assert_allclose(got[ok], want[ok], rtol=2e-7, atol=1e-9)
    np.testing.assert_allclose(back.analogs["A1"], ana, rtol=2e-6, atol=1e-5 * abs(scale) + 1e-6)
