"""Batched Levenberg-Marquardt IK against known poses."""
import numpy as np
import pytest

from gaittool.kinematics.fk import marker_positions
from gaittool.kinematics.ik import solve_ik
from gaittool.model.calibrate import calibrate_static
from tests.model.standing import SUBJECT, standing_trial


@pytest.fixture(scope="module")
def model():
    return calibrate_static(standing_trial(), SUBJECT)


def _motion(model, T=300, amp=0.35, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(T) / 100.0
    q = np.tile(model.q_static, (T, 1))
    for j in range(3, 21):
        q[:, j] += amp * np.sin(2 * np.pi * rng.uniform(0.5, 1.5) * t + rng.uniform(0, 6))
    q[:, 0] += 1.3 * t
    return q


def test_recovers_q_from_exact_markers(model):
    q = _motion(model)
    x = marker_positions(model, q)
    x[:, [model.marker_index(n) for n in ("RMEK", "LMEK", "RMM", "LMM")]] = np.nan
    r = solve_ik(model, x)
    np.testing.assert_allclose(r.q, q, atol=1e-8)
    assert np.nanmax(r.residuals) < 1e-8


def test_missing_marker_in_one_frame_and_ghost(model):
    q = _motion(model, T=200, seed=1)
    x = marker_positions(model, q)
    x[:, [model.marker_index(n) for n in ("RMEK", "LMEK", "RMM", "LMM")]] = np.nan
    x[50, model.marker_index("RLTHI")] = np.nan
    ghost = model.marker_index("LLSHA")
    x[120:124, ghost] += [0.0, 0.15, 0.0]       # a 15 cm jump in 4 frames
    r = solve_ik(model, x)
    np.testing.assert_allclose(r.q, q, atol=1e-6)
    assert ("LLSHA", 120, 123) in r.outliers


def test_segment_without_markers_is_undetermined(model):
    q = _motion(model, T=50, seed=2)
    x = marker_positions(model, q)
    x[:, [model.marker_index(n) for n in ("RMEK", "LMEK", "RMM", "LMM")]] = np.nan
    x[10:20, [model.marker_index(n) for n in ("RHEE", "RMT2", "RMT5")]] = np.nan
    r = solve_ik(model, x)
    assert r.undetermined[10:20, [17, 19]].all() and not r.undetermined[10:20, [9, 11, 13]].any()
    assert not r.undetermined[:10].any()
    assert np.isnan(r.q[10:20, 17]).all()


def test_extra_marker_that_does_not_follow_its_segment_is_left_out():
    t = standing_trial()
    markers = dict(t.markers)
    markers["RTH1"] = np.tile([0.03, -0.12, 0.70], (len(t.time), 1))
    model = calibrate_static(t.with_markers(markers), SUBJECT)
    q = _motion(model, T=120, seed=4)
    x = marker_positions(model, q)
    x[:, [model.marker_index(n) for n in ("RMEK", "LMEK", "RMM", "LMM")]] = np.nan
    x[:, model.marker_index("RTH1")] += np.random.default_rng(1).normal(scale=0.05, size=(120, 3))  # loose
    r = solve_ik(model, x)
    assert ("RTH1", 0, 119) in r.outliers
    np.testing.assert_allclose(r.q, q, atol=1e-6)
