"""Canonical-frame detection on synthetic poses with a known answer."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.io.frame import canonical_frame, parse_axis

# a standing subject in canonical coordinates (m): facing +X, left = +Y, up = +Z
POSE = {"LASIS": [0.1, 0.12, 0.95], "RASIS": [0.1, -0.12, 0.95], "LPSIS": [-0.08, 0.05, 1.0],
        "RPSIS": [-0.08, -0.05, 1.0], "LHEE": [-0.05, 0.1, 0.05], "RHEE": [-0.05, -0.1, 0.05],
        "LMT2": [0.15, 0.1, 0.02], "RMT2": [0.15, -0.1, 0.02], "C7": [-0.05, 0.0, 1.45]}


def _trial(R_file_from_canon, T=10, walk=0.0):
    t = np.linspace(0, 1, T)[:, None]
    out = {}
    for k, p in POSE.items():
        canon = np.asarray(p) + t * np.array([walk, 0, 0])
        out[k] = canon @ np.asarray(R_file_from_canon).T
    return out


@pytest.mark.parametrize("R", [
    np.eye(3),
    np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]).T,       # Y-up file (D-Flow, Cortex): canonical Z = file Y
    np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]]).T,       # facing file +Y
    np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]]).T,      # Z-down file
])
def test_static_pose_recovers_the_rotation(R):
    info = canonical_frame(_trial(R))
    np.testing.assert_allclose(info.rotation, np.asarray(R, dtype=float).T, atol=1e-12)
    assert np.linalg.det(info.rotation) == pytest.approx(1.0)
    assert info.vertical_method == "markers" and info.forward_method == "pelvis facing"


def test_overground_walking_backwards_uses_the_displacement():
    # subject walks towards file -X, facing -X: the canonical X is file -X
    R = np.array([[-1, 0, 0], [0, -1, 0], [0, 0, 1]]).T
    info = canonical_frame(_trial(R, walk=3.0))
    assert info.forward == "-x" and info.forward_method == "pelvis displacement"
    np.testing.assert_allclose(info.rotation @ np.array([-1.0, 0, 0]), [1, 0, 0], atol=1e-12)


def test_overrides_and_bad_axes():
    info = canonical_frame({}, vertical="y", forward="-x")
    np.testing.assert_allclose(info.rotation, [[-1, 0, 0], [0, 0, 1], [0, 1, 0]], atol=1e-12)
    assert np.linalg.det(info.rotation) == pytest.approx(1.0)
    with pytest.raises(InputError, match="along the vertical"):
        canonical_frame({}, vertical="y", forward="-y")
    with pytest.raises(InputError, match="not one of x, y, z"):
        parse_axis("up")


def test_plate_normal_decides_without_markers():
    # C3D corner order of a plate lying in the file's x-z plane (Y-up lab, as in Fukuchi's treadmill)
    corners = np.array([[3.049, 0, 0.734], [3.049, 0, 1.220], [1.249, 0, 1.220], [1.249, 0, 0.734]])
    info = canonical_frame({}, plate_corners=[corners])
    assert info.vertical == "+y" and info.vertical_method == "plates"
