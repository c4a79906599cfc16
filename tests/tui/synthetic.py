"""Synthetic trial results with realistic gait curves, for the browser tests and benchmark.

The curves are smooth approximations of typical adult sagittal kinematics and kinetics over the
gait cycle (knee flexion: ~18 deg loading response peak near 15 %, ~60 deg swing peak near 72 %;
Perry & Burnfield, Gait Analysis, 2nd ed., ch. 4-6), each cycle perturbed by a seeded offset and
gain so the SD is not zero. Every number a test checks is computed from these arrays
independently of the app (e.g. the mean over the cycles with numpy).
"""
from __future__ import annotations

import numpy as np

from gaittool._version import __version__
from gaittool.data import Channel, Cycle, Provenance, TrialResults
from gaittool.io.trial import Event
from gaittool.results.store import quality_from_json
from gaittool.io.channel_labels import angle_label, moment_label, parameter_label, power_label

PCT = np.linspace(0.0, 100.0, 101)


def _bump(p, centre, width, height):
    return height * np.exp(-(((p - centre) / width) ** 2))


#: Template curves over the gait cycle: base DOF name -> (kind, unit, f(percent)).
TEMPLATES = {
    "KneeFlex": ("angle", "deg", lambda p: 4 + _bump(p, 15, 8, 14) + _bump(p, 72, 12, 56) - 1.5 * (p > 95)),
    "HipFlex": ("angle", "deg", lambda p: 10 + 21 * np.cos(2 * np.pi * (p - 88) / 100)),
    "AnkleFlex": ("angle", "deg", lambda p: -_bump(p, 7, 4, 5) + _bump(p, 45, 13, 10) - _bump(p, 63, 5, 22)),
    "HipAbAd": ("angle", "deg", lambda p: 5 * np.sin(2 * np.pi * p / 100) + 2),
    "KneeFlexM": ("moment", "Nm/kg", lambda p: -0.2 * np.sin(2 * np.pi * p / 60) * (p < 60) + _bump(p, 45, 6, 0.25)),
    "KneeFlexP": ("power", "W/kg", lambda p: -_bump(p, 12, 4, 0.8) + _bump(p, 20, 4, 0.4) - _bump(p, 65, 6, 0.9)),
}


def make_trial(name: str = "walk01", *, seed: int = 0, n_cycles: int = 5, stride_s: float = 1.1,
               rate: float = 100.0, path: str = "") -> TrialResults:
    """One walking trial: L/R angles, knee moment and power, speed, parameters, events, quality."""
    rng = np.random.default_rng(seed)
    t0 = 0.3
    duration = t0 + (n_cycles + 1) * stride_s
    T = int(round(duration * rate))
    time = np.arange(T) / rate
    channels: dict[str, Channel] = {}
    starts = {"L": t0 + np.arange(n_cycles) * stride_s, "R": t0 + stride_s / 2 + np.arange(n_cycles) * stride_s}
    offsets = {s: rng.normal(0.0, 1.5, n_cycles) for s in "LR"}
    gains = {s: 1.0 + rng.normal(0.0, 0.04, n_cycles) for s in "LR"}
    for base, (kind, unit, f) in TEMPLATES.items():
        dof = base.rstrip("MP")
        for side in ("L", "R"):
            label = {"angle": angle_label, "moment": moment_label, "power": power_label}[kind](side + dof)
            scale = 1.0 if kind == "angle" else 0.05
            cycles = f(PCT)[None, :] * gains[side][:, None] + scale * offsets[side][:, None]
            phase = ((time - starts[side][0]) / stride_s) % 1.0 * 100.0
            data = f(phase) + scale * rng.normal(0.0, 0.2, T)
            if side == "R":
                cycles = cycles + 1.0 * scale
            channels[label] = Channel(label=label, unit=unit, side=side, rate=rate, data=data,
                                      cycles=cycles, kind=kind)
    speed = 1.25 + 0.01 * rng.normal(0.0, 1.0, T)
    channels["Walking.Speed"] = Channel(label="Walking.Speed", unit="m/s", side="", rate=rate, data=speed,
                                        kind="speed")
    step = {"L": 0.66, "R": 0.64}
    for side in "LR":
        label = parameter_label("step_length", side)
        channels[label] = Channel(label=label, unit="m", side=side, rate=rate, data=np.array([step[side]]),
                                  kind="parameter")
    events, cycles = [], []
    for side in "LR":
        for i, start in enumerate(starts[side]):
            method = "force plate" if i % 2 == 0 else "velocity (Zeni 2008)"
            events.append({"label": "Foot Strike", "side": side, "time": float(start), "method": method})
            events.append({"label": "Foot Off", "side": side, "time": float(start + 0.62 * stride_s),
                           "method": "velocity (Zeni 2008)"})
            valid_kin = not (side == "L" and i == 2)
            valid_kinet = valid_kin and not (side == "R" and i == 1)
            reason = ("gap in LLM longer than 0.1 s" if not valid_kin
                      else "foot on two plates" if not valid_kinet else "")
            cycles.append({"side": side, "start": float(start), "end": float(start + stride_s),
                           "foot_off": float(start + 0.62 * stride_s), "valid_kinematics": valid_kin,
                           "valid_kinetics": valid_kinet, "reason": reason})
    sidecar = {
        "parameters": {
            "walking_speed": {"": [1.25, 0.03, 2 * n_cycles]},
            "cadence": {"": [109.1, 2.0, 2 * n_cycles]},
            "step_length": {"L": [step["L"], 0.02, n_cycles], "R": [step["R"], 0.021, n_cycles]},
            "stance_pct": {"L": [62.0, 1.1, n_cycles], "R": [61.5, 1.0, n_cycles]},
            "step_width": {"": [0.31, 0.01, 2 * n_cycles]},
        },
        "quality": {  # the structure of results/store.py make_sidecar
            "marker_residuals_mm": {
                "LASIS": {"mean": 3.1, "max": 6.0, "missing_frames": 0},
                "LLM": {"mean": 4.1, "max": 9.7, "missing_frames": 21},
                "RHEE": {"mean": 2.2, "max": 7.5, "missing_frames": 3},
                "C7": {"mean": 1.8, "max": 3.9, "missing_frames": 0},
            },
            "frame_rms_mm": {"mean": 4.2, "max": 9.7},
            "bridged_frames": {"RKneeFlex": 0, "LAnkleFlex": 20, "LKneeFlex": 14},
            "missing_frames": {"LAnkleFlex": 0, "LKneeFlex": 0},
            "outliers": [["RHEE", 300, 302]],
            "pelvis_residuals": {"force_rms_N": 12.5, "force_max_N": 40.0, "force_rms_percent_bw": 1.77,
                                 "moment_rms_Nm": 3.1, "moment_max_Nm": 9.0},
            "reserves_Nm": {"R": {"RKneeFlex": {"rms": 0.5, "max_abs": 2.5}, "RHipFlex": {"rms": 0.1, "max_abs": 0.4}},
                            "L": {"LKneeFlex": {"rms": 0.2, "max_abs": 0.9}}},
            "event_disagreements": [],
            "notes": ["plate 2 contact of R at 1.95 s is invalid: foot on two plates"],
        },
        "subject": {"mass": 72.0, "height": 1.78, "sex": "M"},
    }
    header = {"patient": {"name": "Synthetic", "id": "S01"}, "trial": {"name": name},
              "walking_velocity": 1.25, "nr_of_samples": T}
    quality = quality_from_json(sidecar.pop("quality"))
    return TrialResults(name=name, header=header, channels=channels, sidecar=sidecar, path=path, quality=quality,
                        provenance=Provenance(gaittool_version=__version__, inputs={f"{name}.c3d": "sha256:0"}),
                        events=tuple(Event(**e) for e in events), cycles=tuple(Cycle(**c) for c in cycles))


def make_normative():
    """A reference set whose knee flexion band is the template +- 4 deg and whose step width range
    (0.08-0.16 m) the synthetic 0.31 m is above, so the table must flag it."""
    from gaittool.gait.normative import Normative, NormCurve, NormRange

    kind, unit, f = TEMPLATES["KneeFlex"]
    return Normative(name="synthetic norm",
                     curves={"angle:KneeFlex": NormCurve(mean=f(PCT), sd=np.full(101, 4.0), unit=unit)},
                     parameters={"step_width": NormRange(mean=0.12, sd=0.04, low=0.08, high=0.16, unit="m"),
                                 "cadence": NormRange(mean=110.0, sd=8.0, low=102.0, high=118.0,
                                                      unit="steps/min")})
