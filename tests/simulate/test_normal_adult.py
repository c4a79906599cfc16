"""The simulator's normal gait lies within normal adult kinetics and ground reactions (issue 18).

Ranges of 14 features of one gait cycle (101 samples, 0-100 %), from
* Winter 1991, *The Biomechanics and Motor Control of Human Gait*, 2nd ed., normal-cadence adult
  means (hip extensor moment 0.60 N·m/kg at 2 %, knee extensor 0.62 at 14 %, ankle dorsiflexor
  -0.06, plantar flexor 1.69 at 46 %; vertical GRF 110 / 72 / 108 %BW; fore-aft -20 / +22 %BW,
  braking to propulsion at ~35 %);
* Schwartz, Rozumalski & Trost 2008, J Biomech 41:1639-1650, free-speed mean ± SD (hip extensor
  0.52 ± 0.19, knee extensor 0.37 ± 0.23, ankle dorsiflexor -0.11 ± 0.11, plantar flexor
  1.23 ± 0.24 N·m/kg; ankle power 2.8 ± 1.0 W/kg; knee power in terminal swing -0.84 ± 0.36 W/kg;
  hip power after toe off 0.77 ± 0.39 W/kg; vertical GRF 108 / 80 / 107 %BW, fore-aft
  -15 ± 4 / +18 ± 4 %BW),
as issue 18's table gives them, widened to cover both sources.

Moments are internal, N·m/kg (hip and knee extension +, ankle plantar flexion +), powers W/kg,
GRF %BW with fore-aft positive forward (propulsive).
"""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.gait.normative import import_pycgm2_csv
from gaittool.kinematics.angles import q_to_clinical, tau_to_clinical
from gaittool.dofs import DOF
from gaittool.simulate.gait import make_pattern
from gaittool.simulate.motion import build_stride
from gaittool.simulate.subject import make_subject
from tests.conftest import shared_file

PCT = np.arange(101)


def _window(y, lo, hi):
    return y[(PCT >= lo) & (PCT <= hi)]


def _crossings(fx, stance_end=60, dead=2.0):
    """Sign changes of the fore-aft force in stance, ignoring |F| < dead %BW: (count, first at %)."""
    s = fx[:stance_end]
    signs = [(i, np.sign(v)) for i, v in enumerate(s) if abs(v) >= dead]
    changes = [i for (i, a), (_, b) in zip(signs[:-1], signs[1:]) if a != b]
    return len(changes), (changes[0] if changes else np.nan)


#: feature -> (function of the curves, low, high)
FEATURES = {
    "hip extensor moment peak 0-20 % (N·m/kg)": (lambda c: _window(c["hip_moment"], 0, 20).max(), 0.4, 1.1),
    "knee moment 45-55 %, largest |value| (N·m/kg)": (lambda c: np.abs(_window(c["knee_moment"], 45, 55)).max(), 0.0, 0.35),
    "knee extensor moment peak 5-25 % (N·m/kg)": (lambda c: _window(c["knee_moment"], 5, 25).max(), 0.3, 0.9),
    "ankle dorsiflexor moment 0-15 % (N·m/kg)": (lambda c: _window(c["ankle_moment"], 0, 15).min(), -0.3, -0.03),
    "ankle plantar flexor moment peak (N·m/kg)": (lambda c: _window(c["ankle_moment"], 30, 60).max(), 1.0, 1.9),
    "hip power in swing 65-100 %, largest |value| (W/kg)": (lambda c: np.abs(_window(c["hip_power"], 65, 100)).max(), 0.0, 1.0),
    "knee power in swing 60-100 %, minimum (W/kg)": (lambda c: _window(c["knee_power"], 60, 100).min(), -1.6, -0.4),
    "ankle power peak at push-off (W/kg)": (lambda c: _window(c["ankle_power"], 40, 70).max(), 1.8, 5.0),
    "vertical GRF first peak (%BW)": (lambda c: _window(c["fz"], 0, 30).max(), 100.0, 125.0),
    "vertical GRF valley (%BW)": (lambda c: _window(c["fz"], 20, 40).min(), 62.0, 88.0),
    "vertical GRF second peak (%BW)": (lambda c: _window(c["fz"], 35, 60).max(), 100.0, 125.0),
    "fore-aft GRF braking peak (%BW)": (lambda c: _window(c["fx"], 0, 25).min(), -25.0, -10.0),
    "fore-aft GRF propulsive peak (%BW)": (lambda c: _window(c["fx"], 35, 62).max(), 10.0, 25.0),
    "fore-aft GRF braking to propulsion (% of the cycle, one change)":
        (lambda c: _crossings(c["fx"])[1] if _crossings(c["fx"])[0] == 1 else np.nan, 20.0, 42.0),
}


def features_out_of_range(curves: dict) -> dict[str, float]:
    """Features of one cycle's curves outside their normal range: name -> value."""
    out = {}
    for name, (fn, lo, hi) in FEATURES.items():
        v = float(fn(curves))
        if not lo <= v <= hi:
            out[name] = v
    return out


def stride_curves(stride, mass: float, side: str) -> dict:
    """The 101-sample curves of one side's cycle of a simulated periodic stride (truth)."""
    N = stride.N
    start = 0 if side == "R" else N // 2
    idx = (start + np.round(PCT / 100 * N).astype(int)) % N
    m = tau_to_clinical(stride.tau[idx], mass=mass)
    qd = stride.qd[idx]
    BW = mass * 9.81
    i = 0 if side == "R" else 1
    return {"hip_moment": m[f"{side}HipFlex"], "knee_moment": m[f"{side}KneeFlex"], "ankle_moment": m[f"{side}AnkleFlex"],
            "hip_power": stride.tau[idx, DOF[f"{side}HipFlex"]] * qd[:, DOF[f"{side}HipFlex"]] / mass,
            "knee_power": stride.tau[idx, DOF[f"{side}KneeFlex"]] * qd[:, DOF[f"{side}KneeFlex"]] / mass,
            "ankle_power": stride.tau[idx, DOF[f"{side}AnkleFlex"]] * qd[:, DOF[f"{side}AnkleFlex"]] / mass,
            "fz": 100 * stride.force[idx, i, 2] / BW, "fx": 100 * stride.force[idx, i, 0] / BW,
            "angles": {k: np.asarray(v)[idx] for k, v in q_to_clinical(stride.q).items()}}


@pytest.fixture(scope="module")
def normal():
    subject = make_subject()
    return subject, build_stride(subject, make_pattern("normal"))


@pytest.mark.parametrize("side", ["R", "L"])
def test_normal_gait_kinetics_and_ground_reactions_lie_within_adult_ranges(normal, side):
    subject, stride = normal
    bad = features_out_of_range(stride_curves(stride, subject.mass, side))
    assert bad == {}


def test_the_range_check_rejects_the_old_sample_features():
    """Issue 18's table of the previous sample (hip extensor 2.7, knee swing power -5.5, vGRF 134/59/108)."""
    c = {"hip_moment": np.where(PCT == 14, 2.7, 0.3), "knee_moment": np.where((PCT > 40) & (PCT < 60), 1.45, 0.35),
         "ankle_moment": np.where(PCT < 15, -0.6, 1.4), "hip_power": np.where(PCT > 70, 4.6, 0.0),
         "knee_power": np.where(PCT > 80, -5.5, 0.0), "ankle_power": np.where(PCT == 50, 3.0, 0.0),
         "fz": np.interp(PCT, [0, 14, 30, 48, 62, 100], [0, 134, 59, 108, 0, 0]),
         "fx": np.interp(PCT, [0, 8, 16, 22, 39, 50, 62, 100], [0, -15, 15, -5, -5, 18, 0, 0])}
    bad = features_out_of_range(c)
    assert {"hip extensor moment peak 0-20 % (N·m/kg)", "knee moment 45-55 %, largest |value| (N·m/kg)",
            "ankle dorsiflexor moment 0-15 % (N·m/kg)", "hip power in swing 65-100 %, largest |value| (W/kg)",
            "knee power in swing 60-100 %, minimum (W/kg)", "vertical GRF first peak (%BW)", "vertical GRF valley (%BW)",
            "fore-aft GRF braking to propulsion (% of the cycle, one change)"} <= set(bad)


#: Schwartz 2008 band channels: (normative curve key, curve in stride_curves, per-side angle name)
BAND = [("angle:HipFlex", "HipFlex"), ("angle:KneeFlex", "KneeFlex"), ("angle:AnkleFlex", "AnkleFlex"),
        ("angle:PelvicTilt", "PelvicTilt"), ("moment:HipFlex", "hip_moment"), ("moment:KneeFlex", "knee_moment"),
        ("moment:AnkleFlex", "ankle_moment"), ("power:HipFlex", "hip_power"), ("power:KneeFlex", "knee_power"),
        ("power:AnkleFlex", "ankle_power")]


def band_coverage(norm, curves: dict, side: str, k_sd: float) -> dict[str, float]:
    """Fraction of the cycle inside mean ± k_sd SD of the normative curves, per channel."""
    out = {}
    for key, name in BAND:
        nc = norm.curves.get(key)
        if nc is None:
            continue
        y = curves["angles"][name if name == "PelvicTilt" else side + name] if key.startswith("angle") else curves[name]
        out[key] = float(np.mean(np.abs(y - nc.mean) <= k_sd * nc.sd + 1e-9))
    return out


def test_normal_gait_within_the_schwartz_band(normal):
    """Sagittal angles, moments and powers inside Schwartz et al. 2008 (free speed) mean ± 2 SD for
    at least 90 % of the cycle (the ankle moment over the stance, 0-60 %: in swing the band is
    -0.02 to 0 N·m/kg, the foot's own weight, and the model's foot sits at its edge, |M| < 0.02).
    The report draws ± 1 SD; there the coverage is lower (docs/simulate.md)."""
    kin = import_pycgm2_csv(shared_file("normative", "pyCGM2_Schwartz2008_Descriptive_Kinematics.csv"))
    kinetics = import_pycgm2_csv(shared_file("normative", "pyCGM2_Schwartz2008_Descriptive_Kinetics.csv"))
    kin.curves.update(kinetics.curves)
    subject, stride = normal
    curves = stride_curves(stride, subject.mass, "R")
    cov = band_coverage(kin, curves, "R", 2.0)
    assert len(cov) == len(BAND)
    ankle = kin.curves["moment:AnkleFlex"]
    cov["moment:AnkleFlex"] = float(np.mean(np.abs(curves["ankle_moment"] - ankle.mean)[:61] <= 2 * ankle.sd[:61]))
    print({k: round(v, 2) for k, v in cov.items()})
    assert min(cov.values()) >= 0.9
    assert np.abs(curves["ankle_moment"][65:]).max() < 0.02
