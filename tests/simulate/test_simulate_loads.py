"""Whole-body Newton-Euler loads and true joint moments against analytic cases and energy balance."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.model.fk import forward_kinematics
from gaittool.model.skeleton import neutral_pose
from gaittool.simulate.gait import make_pattern
from gaittool.simulate.loads import whole_body_wrench
from gaittool.simulate.motion import build_stride
from gaittool.simulate.spectral import lowpass, smooth_fit, spectral_derivative
from gaittool.simulate.subject import make_subject

SUBJECT = make_subject()
M = SUBJECT.model.mass.sum()


@pytest.fixture(scope="module")
def stride():
    return build_stride(SUBJECT, make_pattern("normal"))


def test_spectral_derivative_of_a_sine():
    T, N = 1.2, 600
    t = np.arange(N) * T / N
    w = 2 * np.pi * 3 / T
    x = np.sin(w * t)
    np.testing.assert_allclose(spectral_derivative(x, period=T), w * np.cos(w * t), atol=1e-9)
    np.testing.assert_allclose(spectral_derivative(x, period=T, order=2), -w**2 * x, atol=1e-7)


def test_smooth_fit_is_the_lowpass_without_penalty_and_recovers_a_curve_seen_on_part_of_the_period():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 2))
    np.testing.assert_allclose(smooth_fit(x, np.ones(400), harmonics=6, corner=1e6), lowpass(x, 6), atol=1e-9)
    # a degree-2 trigonometric polynomial known only over 60 % of the period is recovered everywhere
    ph = np.arange(400) / 400
    y = 0.3 + np.cos(2 * np.pi * ph) - 0.5 * np.sin(4 * np.pi * ph)
    w = (ph < 0.6).astype(float)
    np.testing.assert_allclose(smooth_fit(np.where(w > 0, y, 0.0), w, harmonics=2, corner=1e4), y, atol=1e-6)


def ripple_share(stride, dof: str, low_hz: float = 6.0, high_hz: float = 12.0) -> float:
    """Share of the low_hz-high_hz band in the amplitude spectrum (harmonics >= 1) of one true generalised
    force of a periodic stride: sqrt(sum_band |X_k|^2 / sum_k>=1 |X_k|^2)."""
    from gaittool.dofs import DOF

    f = np.arange(stride.N // 2 + 1) / stride.T
    band = (f >= low_hz) & (f <= high_hz)
    X = np.abs(np.fft.rfft(stride.tau[:, DOF[dof]]))
    return float(np.sqrt((X[band] ** 2).sum() / (X[1:] ** 2).sum()))


def test_sagittal_moments_have_little_6_to_12_hz_ripple(stride):
    """Share of the 6-12 Hz band in the amplitude spectrum of the true hip, knee and ankle flexion
    moments (harmonics >= 1) at most 0.25: 0.13 / 0.20 / 0.11 now, 0.39 / 0.49 / 0.28 with the
    stance-leg corrections cut at 6 harmonics and the 100 ms heel rise (visible ripple)."""
    for name in ("RHipFlex", "RKneeFlex", "RAnkleFlex"):
        assert ripple_share(stride, name) <= 0.25, name


def test_standing_still_weighs_the_body_with_the_cop_under_the_centre_of_mass():
    q = neutral_pose(200)
    q[:, 2] = 1.0
    w = whole_body_wrench(SUBJECT.model, q, period=1.0)
    np.testing.assert_allclose(w["force"], np.tile([0, 0, M * 9.81], (200, 1)), atol=1e-9)
    np.testing.assert_allclose(w["cop"][:, :2], w["com"][:, :2], atol=1e-12)
    np.testing.assert_allclose(w["free_moment"], 0.0, atol=1e-9)


def test_bouncing_vertically_gives_m_times_g_plus_acceleration():
    N, T, A = 500, 1.0, 0.02
    t = np.arange(N) * T / N
    q = neutral_pose(N)
    q[:, 2] = 1.0 + A * np.sin(2 * np.pi * t / T)
    w = whole_body_wrench(SUBJECT.model, q, period=T)
    expect = M * (9.81 - A * (2 * np.pi / T) ** 2 * np.sin(2 * np.pi * t / T))
    np.testing.assert_allclose(w["force"][:, 2], expect, rtol=1e-9)


def test_vertical_impulse_over_a_stride_is_body_weight_times_stride_time(stride):
    Fz = stride.force[:, :, 2].sum(1)
    assert Fz.mean() * stride.T == pytest.approx(M * 9.81 * stride.T, rel=1e-9)


def test_pelvis_residual_is_zero(stride):
    assert np.abs(stride.tau[:, :3]).max() < 1e-6
    assert np.abs(stride.tau[:, 3:6]).max() < 1e-6


def test_joint_power_balances_the_rate_of_change_of_energy(stride):
    """sum_k tau_k qd_k + power of the ground reactions = d(kinetic + potential energy)/dt."""
    model, q, qd, T = SUBJECT.model, stride.q, stride.qd, stride.T
    N = q.shape[0]
    t = np.arange(N) * T / N
    P = forward_kinematics(model, q)
    c = P.o + np.einsum("nsij,sj->nsi", P.R, model.com)
    trend = np.zeros((N, 1, 3))
    trend[:, 0, 0] = stride.speed * t
    vc = spectral_derivative(c - trend, period=T) + np.array([stride.speed, 0, 0])
    Rd = spectral_derivative(P.R, period=T)
    wh = Rd @ np.swapaxes(P.R, -1, -2)
    om = np.stack([wh[..., 2, 1], wh[..., 0, 2], wh[..., 1, 0]], -1)
    Iw = P.R @ model.inertia[None] @ np.swapaxes(P.R, -1, -2)
    m = model.mass[None, :]
    E = (0.5 * m * (vc**2).sum(-1) + 0.5 * np.einsum("nsi,nsij,nsj->ns", om, Iw, om) + m * 9.81 * c[..., 2]).sum(1)
    dE = spectral_derivative(E, period=T)
    p_joint = (stride.tau[:, 6:] * qd[:, 6:]).sum(1)
    # ground reaction power: F . v(material point at the COP) + T_z w_z, per foot
    p_ext = np.zeros(N)
    o_d = spectral_derivative(P.o - trend, period=T) + np.array([stride.speed, 0, 0])
    for i, seg in enumerate((7, 8)):
        cop = np.where(np.isfinite(stride.cop[:, i]), stride.cop[:, i], P.o[:, seg])
        v = o_d[:, seg] + np.cross(om[:, seg], cop - P.o[:, seg])
        p_ext += (stride.force[:, i] * v).sum(1) + stride.free_moment[:, i] * om[:, seg, 2]
    np.testing.assert_allclose(p_joint + p_ext, dE, atol=1e-3 * np.abs(dE).max() + 1e-6)
