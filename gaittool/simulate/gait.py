"""Gait patterns: all 21 DOF over the cycle as Fourier series in clinical degrees.

A pattern is given by periodic knots (percent of the right gait cycle, clinical degrees)
typical of adult walking (Perry & Burnfield 2010, *Gait Analysis*, ch. 4-8; Winter 2009,
ch. 4 normative curves): knee ~5 deg at initial contact, ~18 deg loading-response peak,
~60 deg peak swing flexion at ~72 %; hip ~30 deg flexion at contact and ~-10 deg peak
extension at ~55 %; ankle ~-17 deg plantar flexion at push-off (~62 %); pelvic tilt,
obliquity and rotation of a few degrees. The knots are interpolated by a periodic cubic
spline and reduced to ``HARMONICS`` Fourier harmonics:
theta(phi) = a0 + sum_k a_k cos(2 pi k phi) + b_k sin(2 pi k phi), phi in cycles.
The left leg is the right pattern half a cycle later (optionally scaled: asymmetry).
Pelvis and trunk patterns are built from one contribution per side,
f(phi) = g_R(phi) +- g_L(phi - 1/2), so that they are left-right symmetric for a symmetric gait.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from gaittool.errors import InputError
from gaittool.kinematics.angles import clinical_to_q

HARMONICS = 12

#: Normal adult walking, right side, (percent cycle, clinical deg) knots.
NORMAL_KNOTS: dict[str, list[tuple[float, float]]] = {
    "HipFlex": [(0, 30), (10, 28), (20, 20), (30, 11), (40, 2), (50, -7), (55, -9), (60, -5), (65, 3),
                (70, 13), (75, 22), (80, 29), (85, 33), (90, 33), (95, 31.5)],
    "KneeFlex": [(0, 5), (5, 11), (12, 17), (18, 15), (25, 10), (33, 6), (40, 5), (47, 8), (53, 17),
                 (58, 30), (63, 45), (68, 56), (72, 60), (76, 58), (82, 48), (88, 30), (93, 13), (97, 5)],
    "AnkleFlex": [(0, 0), (4, -5), (8, -3), (15, 2), (25, 6), (35, 9), (43, 11), (48, 9), (53, 2),
                  (58, -10), (62, -17), (66, -14), (72, -6), (80, -1), (90, 1)],
    "HipAbAd": [(0, 2), (10, 6), (20, 6), (30, 4), (40, 3), (50, 1), (60, -4), (70, -6), (80, -4), (90, 0)],
    "HipRot": [(0, 3), (10, 5), (25, 3), (40, 0), (55, -3), (65, -4), (80, 0), (90, 3)],
    "AnklePron": [(0, 0), (8, 5), (20, 4), (40, 2), (55, -2), (62, -5), (75, -2), (90, 0)],
}

#: Per-side contributions to the pelvis and trunk (deg): value = mean + g_R(phi) + sign * g_L(phi - 1/2).
#: The trunk angles are relative to the pelvis: a mean trunk tilt of -8 deg on a 10 deg anterior
#: pelvic tilt (lumbar lordosis) leaves the thorax ~2 deg forward of vertical.
#: sign +1 for tilts (same in both halves), -1 for obliquity/rotation/lateral flexion (mirrored).
NORMAL_PELVIS = {
    "PelvicTilt": {"mean": 10.0, "sign": 1.0, "knots": [(0, 0.0), (12, 0.9), (30, -0.2), (45, -0.7)]},
    "PelvicObl": {"mean": 0.0, "sign": -1.0, "knots": [(0, 0.0), (12, 2.6), (30, 1.2), (45, 0.2), (55, -0.6),
                                                       (70, -0.2)]},
    "PelvicRot": {"mean": 0.0, "sign": -1.0, "knots": [(0, 2.5), (25, 0.0), (50, -2.5), (75, 0.0)]},
    "TrunkTilt": {"mean": -8.0, "sign": 1.0, "knots": [(0, 0.0), (15, 0.5), (35, -0.5)]},
    "TrunkFlex": {"mean": 0.0, "sign": -1.0, "knots": [(0, 0.0), (20, 1.5), (45, 0.5), (70, -0.5)]},
    "TrunkRot": {"mean": 0.0, "sign": -1.0, "knots": [(0, -4.0), (25, 0.0), (50, 4.0), (75, 0.0)]},
}


@dataclass(frozen=True)
class GaitPattern:
    """A walking pattern.

    Attributes
    ----------
    name : str
    coefficients : dict DOF name -> (2K+1,) Fourier coefficients [a0, a1, b1, ..., aK, bK] in
        clinical degrees for the 18 rotational DOFs (``RHipFlex`` ... ``TrunkRot``), phase in
        right cycles (0 = right initial contact).
    toe_off : float
        Right toe-off, fraction of the cycle (the left one is half a cycle later).
    speed : float, m/s;  cadence : float, steps/min
    step_width : float, m (between the heel markers)
    hip_scale : float
        Factor on the sagittal hip excursion used to match the speed at this cadence.
    contact : str
        ``"heel"`` (heel strike, heel and forefoot rockers) or ``"forefoot"`` (toe walking).
    """

    name: str
    coefficients: dict
    toe_off: float
    speed: float
    cadence: float
    step_width: float = 0.10
    hip_scale: float = 1.0
    contact: str = "heel"
    knots: dict = field(default_factory=dict, repr=False)
    pelvis: dict = field(default_factory=dict, repr=False)
    asymmetry: float = 0.0
    hip_offset: float = 0.0

    @property
    def stride_time(self) -> float:
        """Stride time, s (two steps)."""
        return 120.0 / self.cadence

    @property
    def stride_length(self) -> float:
        """Stride length, m."""
        return self.speed * self.stride_time

    def clinical(self, phase: np.ndarray) -> dict[str, np.ndarray]:
        """Clinical angles (deg) by DOF name at right-cycle phases (any shape, cycles)."""
        return {k: fourier_eval(c, phase) for k, c in self.coefficients.items()}

    def q(self, phase: np.ndarray) -> np.ndarray:
        """Model-convention q (N, 21) at phases (N,); pelvis translations zero."""
        return clinical_to_q(self.clinical(np.asarray(phase, float)))


def fourier_fit(values: np.ndarray, harmonics: int = HARMONICS) -> np.ndarray:
    """Coefficients [a0, a1, b1, ..., aK, bK] of N equally spaced periodic samples (phase n/N)."""
    N = len(values)
    c = np.fft.rfft(values) / N
    out = np.zeros(2 * harmonics + 1)
    out[0] = c[0].real
    out[1::2] = 2 * c[1:harmonics + 1].real
    out[2::2] = -2 * c[1:harmonics + 1].imag
    return out


def fourier_eval(coef: np.ndarray, phase: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Evaluate a Fourier series (or its d-th derivative w.r.t. phase, per cycle^d) at phases."""
    phase = np.asarray(phase, float)
    K = (len(coef) - 1) // 2
    k = np.arange(1, K + 1)
    arg = 2 * np.pi * np.multiply.outer(phase, k)
    w = (2 * np.pi * k) ** derivative
    a, b = coef[1::2] * w, coef[2::2] * w
    # d/dphi of (a cos + b sin) rotates the pair: (a, b) -> (b, -a)
    for _ in range(derivative % 4):
        a, b = b, -a
    out = (np.cos(arg) * a).sum(-1) + (np.sin(arg) * b).sum(-1)
    return out + (coef[0] if derivative == 0 else 0.0)


def _periodic(knots, n=1000):
    """Samples at phases n/N of the periodic cubic spline through the knots."""
    x = np.array([k[0] for k in knots] + [knots[0][0] + 100.0]) / 100.0
    y = np.array([k[1] for k in knots] + [knots[0][1]])
    cs = CubicSpline(x, y, bc_type="periodic")
    ph = np.arange(n) / n
    return cs(x[0] + (ph - x[0]) % 1.0)


def default_cadence(speed: float) -> float:
    """Cadence (steps/min) typical of a speed (m/s): 113 (v / 1.35)^0.45 (fit to Grieve 1968 data ranges)."""
    return 113.0 * (speed / 1.35) ** 0.45


PRESETS = ("normal", "crouch", "stiff_knee", "equinus")


def make_pattern(preset: str = "normal", *, speed: float | None = None, cadence: float | None = None,
                 asymmetry: float = 0.0, step_width: float = 0.10, hip_scale: float = 1.0,
                 hip_offset: float = 0.0) -> GaitPattern:
    """A gait pattern from a preset (``normal``, ``crouch``, ``stiff_knee``, ``equinus``).

    Parameters
    ----------
    speed : float, m/s (default per preset)
    cadence : float, steps/min (default from the speed)
    asymmetry : float
        Fraction by which the left leg's sagittal excursions (hip, knee, ankle) are reduced
        (0 symmetric; 0.2 = 20 % smaller on the left).
    step_width : float, m
    hip_scale : float
        Factor on the sagittal hip excursion about its mean (set by the motion builder
        to make the stride length match speed x stride time).
    hip_offset : float, deg
        Added to both hips' flexion (set by the motion builder to put the body's mean centre
        of pressure over the feet).
    """
    if preset not in PRESETS:
        raise InputError("--preset", f"is {preset!r}", f"use one of {', '.join(PRESETS)}")
    knots = {k: list(v) for k, v in NORMAL_KNOTS.items()}
    pelvis = {k: dict(v) for k, v in NORMAL_PELVIS.items()}
    toe_off, contact, v0 = 0.60, "heel", 1.30
    n = 1000
    ph = np.arange(n) / n
    curves = {k: _periodic(v, n) for k, v in knots.items()}
    if preset == "crouch":
        # flexed knees and hips throughout stance, dorsiflexed ankles, more anterior tilt
        curves["KneeFlex"] = 0.55 * curves["KneeFlex"] + 30.0
        curves["HipFlex"] = curves["HipFlex"] + 14.0
        curves["AnkleFlex"] = 0.8 * curves["AnkleFlex"] + 9.0
        pelvis["PelvicTilt"] = dict(pelvis["PelvicTilt"], mean=16.0)
        pelvis["TrunkTilt"] = dict(pelvis["TrunkTilt"], mean=-9.0)
        toe_off, v0 = 0.63, 0.9
    elif preset == "stiff_knee":
        # reduced and delayed peak swing knee flexion (~40 deg), compensated by hip hiking
        k = curves["KneeFlex"]
        curves["KneeFlex"] = np.where(ph > 0.45, 0.6 * k + 0.4 * np.minimum(k, 15.0), k)
        curves["KneeFlex"] = np.roll(_smooth(curves["KneeFlex"], 25), 20)
        curves["HipFlex"] = curves["HipFlex"] + 4.0 * _bump(ph, 0.65, 0.9)
        pelvis["PelvicObl"] = dict(pelvis["PelvicObl"], knots=[(t, 1.5 * v) for t, v in pelvis["PelvicObl"]["knots"]])
        toe_off, v0 = 0.62, 1.0
    elif preset == "equinus":
        # plantar-flexed ankle throughout, forefoot initial contact, knee extended in stance
        curves["AnkleFlex"] = 0.7 * curves["AnkleFlex"] - 16.0
        curves["KneeFlex"] = curves["KneeFlex"] - 3.0 * (1 - _bump(ph, 0.55, 1.0))
        contact, toe_off, v0 = "forefoot", 0.58, 1.0
    speed = v0 if speed is None else float(speed)
    if not (0.3 <= speed <= 2.2):
        raise InputError("--speed", f"is {speed} m/s, outside 0.3-2.2 m/s", "give a walking speed in m/s")
    cadence = default_cadence(speed) if cadence is None else float(cadence)
    if not (50.0 <= cadence <= 160.0):
        raise InputError("--cadence", f"is {cadence} steps/min, outside 50-160", "give the cadence in steps/min")
    if not (0.0 <= asymmetry < 0.6):
        raise InputError("--asymmetry", f"is {asymmetry}", "give a fraction between 0 and 0.6")
    mean_hip = curves["HipFlex"].mean()
    curves["HipFlex"] = mean_hip + hip_offset + hip_scale * (curves["HipFlex"] - mean_hip)
    coef = {}
    for name, y in curves.items():
        right = fourier_fit(y)
        left_y = y.copy()
        if name in ("HipFlex", "KneeFlex", "AnkleFlex") and asymmetry:
            left_y = left_y.mean() + (1 - asymmetry) * (left_y - left_y.mean())
        coef[f"R{name}"] = right
        coef[f"L{name}"] = _shift(fourier_fit(left_y), 0.5)
    for name, spec in pelvis.items():
        g = _periodic(spec["knots"], n)
        g = g - g.mean()
        gl = (1 - 0.5 * asymmetry) * g
        val = spec["mean"] + g + spec["sign"] * np.roll(gl, n // 2)
        coef[name] = fourier_fit(val)
    return GaitPattern(name=preset, coefficients=coef, toe_off=toe_off, speed=speed, cadence=cadence,
                       step_width=step_width, hip_scale=hip_scale, contact=contact, asymmetry=asymmetry,
                       hip_offset=hip_offset)


def _shift(coef: np.ndarray, delay: float) -> np.ndarray:
    """Coefficients of theta(phi - delay)."""
    K = (len(coef) - 1) // 2
    k = np.arange(1, K + 1)
    a, b = coef[1::2], coef[2::2]
    c, s = np.cos(2 * np.pi * k * delay), np.sin(2 * np.pi * k * delay)
    out = coef.copy()
    out[1::2] = a * c - b * s
    out[2::2] = a * s + b * c
    return out


def _bump(ph: np.ndarray, a: float, b: float) -> np.ndarray:
    """Smooth window, 1 on [a, b] of the cycle with 5 % cosine edges (periodic)."""
    e = 0.05
    x = ph % 1.0
    up = np.clip((x - a + e) / e, 0, 1)
    down = np.clip((b + e - x) / e, 0, 1)
    return (0.5 - 0.5 * np.cos(np.pi * up)) * (0.5 - 0.5 * np.cos(np.pi * down))


def _smooth(y: np.ndarray, width: int) -> np.ndarray:
    """Periodic moving average."""
    k = np.ones(width) / width
    return np.convolve(np.concatenate([y[-width:], y, y[:width]]), k, mode="same")[width:-width]
