"""Functional calibration: sphere fit (Halvorsen 2003) and axis fit (Gamage & Lasenby 2002)."""
import numpy as np
import pytest

from gaittool.model.functional import axis_fit, sphere_fit
from gaittool.model.rotations import axis_angle, rot_x, rot_y


def _star_arc(n=600, seed=0):
    """Thigh markers (3 at 0.2-0.45 m) through 60 deg flexion/extension and 30 deg abduction."""
    t = np.linspace(0, 1, n)
    flex = np.radians(40 * np.sin(2 * np.pi * 2 * t) + 10)          # -30..50 deg
    abd = np.radians(15 * np.sin(2 * np.pi * 3 * t) + 10)           # -5..25 deg
    R = rot_y(flex) @ rot_x(abd)
    local = np.array([[0.02, -0.06, -0.20], [0.0, -0.05, -0.45], [0.0, 0.05, -0.44]])
    centre = np.array([-0.06, -0.08, -0.08])
    return centre, centre + np.einsum("tij,kj->tki", R, local)


def test_sphere_fit_recovers_centre_within_2mm_with_1mm_noise():
    centre, x = _star_arc()
    rng = np.random.default_rng(0)
    errs_bc, errs_ls = [], []
    for _ in range(20):
        noisy = x + rng.normal(scale=0.001, size=x.shape)
        errs_bc.append(np.linalg.norm(sphere_fit(noisy).centre - centre))
        errs_ls.append(np.linalg.norm(sphere_fit(noisy, bias_compensated=False).centre - centre))
    assert np.mean(errs_bc) < 0.002
    assert np.mean(errs_bc) < np.mean(errs_ls)   # the bias compensation pays off


def test_sphere_fit_exact_without_noise():
    centre, x = _star_arc()
    np.testing.assert_allclose(sphere_fit(x).centre, centre, atol=1e-9)


def test_axis_fit_recovers_axis_within_1_deg():
    rng = np.random.default_rng(1)
    axis = np.array([0.05, 1.0, 0.1])
    axis /= np.linalg.norm(axis)
    point = np.array([0.0, 0.0, -0.42])
    angles = np.radians(45 + 45 * np.sin(np.linspace(0, 10 * np.pi, 800)))   # 0-90 deg, 5 times
    local = np.array([[0.03, -0.06, -0.20], [0.0, -0.05, -0.40], [0.01, 0.04, -0.39]])
    R = axis_angle(axis, angles)
    x = point + np.einsum("tij,kj->tki", R, local - point) + rng.normal(scale=0.001, size=(800, 3, 3))
    p, d = axis_fit(x)
    assert np.degrees(np.arccos(abs(d @ axis))) < 1.0
    # the point lies on the true axis
    off = (p - point) - ((p - point) @ axis) * axis
    assert np.linalg.norm(off) < 0.002
