"""Synthetic TrialResults with realistic-shaped gait curves, for the report and batch tests."""
from __future__ import annotations

import numpy as np

from gaittool.data import Channel, Cycle, Provenance, TrialResults
from gaittool.io.trial import Event
from gaittool.results.store import quality_from_json
from gaittool.gait.normative import MIRRORED_ON_LEFT
from gaittool.report.content import channel_label
from gaittool.report.template import GAIT2392_MUSCLES

PCT = np.linspace(0.0, 1.0, 101)


def _harmonics(c0, *ab):
    """c0 + sum_k a_k cos(2 pi k t) + b_k sin(2 pi k t) over the cycle."""
    y = np.full(101, float(c0))
    for k in range(0, len(ab), 2):
        n = k // 2 + 1
        y += ab[k] * np.cos(2 * np.pi * n * PCT) + ab[k + 1] * np.sin(2 * np.pi * n * PCT)
    return y


#: (kind, base) -> mean curve: shapes close to normal adult gait, clinical conventions.
CURVES = {
    ("angle", "PelvicTilt"): _harmonics(10, 1.0, 0.5, 1.2, 0.0),
    ("angle", "PelvicObl"): _harmonics(0, 0.0, 4.0, 0.5, 0.0),
    ("angle", "PelvicRot"): _harmonics(0, 5.0, 0.0),
    ("angle", "HipFlex"): _harmonics(15, 20, -4, 2, 0),
    ("angle", "HipAbAd"): _harmonics(0, 2, 5, -1, 0),
    ("angle", "HipRot"): _harmonics(3, 2, 1),
    ("angle", "KneeFlex"): _harmonics(25, -8, -22, -9, 6, 3, 3),
    ("angle", "AnkleFlex"): _harmonics(2, -3, 6, 5, -3, 2, 0),
    ("angle", "AnklePron"): _harmonics(2, 3, 2),
    ("angle", "FootProgress"): _harmonics(-8, 3, 1),
    ("angle", "TrunkTilt"): _harmonics(4, 0.5, 1.0, 1.0, 0.0),
    ("angle", "TrunkFlex"): _harmonics(0, 0, 3),
    ("angle", "TrunkRot"): _harmonics(0, -4, 0),
    ("moment", "HipFlex"): _harmonics(0.1, 0.4, 0.5, -0.1, 0.2),
    ("moment", "HipAbAd"): _harmonics(0.4, 0.3, 0.3, -0.3, 0.0),
    ("moment", "HipRot"): _harmonics(0, 0.05, 0.08),
    ("moment", "KneeFlex"): _harmonics(0.1, -0.1, 0.3, 0.1, -0.1),
    ("moment", "AnkleFlex"): _harmonics(0.5, -0.5, 0.4, 0.1, -0.2),
    ("moment", "AnklePron"): _harmonics(0.02, 0.02, 0.03),
    ("power", "HipFlex"): _harmonics(0.1, 0.4, -0.3, 0.2, 0.2),
    ("power", "KneeFlex"): _harmonics(-0.2, 0.3, 0.3, -0.3, 0.1),
    ("power", "AnkleFlex"): _harmonics(0.3, -0.6, 0.8, 0.4, -0.6),
}
UNITS = {"angle": "deg", "moment": "Nm/kg", "power": "W/kg", "activation": "F/Fmax"}
SIDE_DIFF = {"L": 0.0, "R": 1.0}   # the right side is shifted a little so both lines show


def make_trial(name="Walk01", *, n_cycles=5, seed=0, n_invalid_kinetics=1, offset=None, parameters=None,
               patient=None, sd=2.0, rate=100.0) -> TrialResults:
    """A trial shaped like ``results/store.py`` output: both sides, every template channel (labels from
    ``io/channel_labels.py``; kinetic channels on the valid-kinetics cycles only), events, cycles,
    parameters and the store's quality sections."""
    rng = np.random.default_rng(seed)
    channels = {}
    n_kinetic = n_cycles - n_invalid_kinetics
    for side in ("L", "R"):
        keys = list(CURVES) + [("activation", m) for m in GAIT2392_MUSCLES]
        for kind, base in keys:
            if kind == "activation":
                mean = np.clip(_harmonics(0.2, 0.15 * rng.random(), 0.15 * rng.random()), 0, 1)
                noise = 0.03
            else:
                mean = CURVES[(kind, base)] + SIDE_DIFF[side] * (1.0 if kind == "angle" else 0.03)
                noise = sd * (0.05 if kind != "angle" else 1.0)
            if side == "L" and base in MIRRORED_ON_LEFT and kind != "power":
                mean = -mean  # stored once in the whole-body convention: the left copy is mirrored
            shift = 0.0 if offset is None else offset.get((kind, base), 0.0)
            n = n_cycles if kind == "angle" else n_kinetic
            cycles = mean + shift + noise * rng.standard_normal((n, 1)) + 0.2 * noise * rng.standard_normal((n, 101))
            label = channel_label(kind, base, side)
            channels[label] = Channel(label=label, unit=UNITS[kind], side=side, rate=rate,
                                      data=np.tile(mean, n_cycles), cycles=cycles, kind=kind)
    cycles, events = [], []
    t0 = {"L": 0.5, "R": 1.05}
    for side in ("L", "R"):
        for k in range(n_cycles):
            start = t0[side] + 1.1 * k
            end = start + 1.1
            fo = start + 0.66
            bad = k < n_invalid_kinetics
            cycles.append({"side": side, "start": round(start, 3), "end": round(end, 3), "foot_off": round(fo, 3),
                           "valid_kinematics": True, "valid_kinetics": not bad,
                           "reason": "kinetics: no clean plate contact for kinetics" if bad else ""})
            method = "plate" if not bad else "zeni"
            events.append({"label": "Foot Strike", "side": side, "time": round(start, 3), "method": method})
            events.append({"label": "Foot Off", "side": side, "time": round(fo, 3), "method": method})
        events.append({"label": "Foot Strike", "side": side, "time": round(t0[side] + 1.1 * n_cycles, 3),
                       "method": "zeni"})
    params = parameters or {
        "walking_speed": {"": [1.2345, 0.0211, n_cycles]},
        "cadence": {"": [109.87, 1.52, 2 * n_cycles]},
        "stride_length": {"L": [1.3461, 0.0212, n_cycles], "R": [1.3519, 0.0188, n_cycles]},
        "step_length": {"L": [0.6712, 0.0143, n_cycles], "R": [0.6803, 0.0151, n_cycles]},
        "step_width": {"": [0.1123, 0.0101, 2 * n_cycles]},
        "stance_pct": {"L": [60.12, 1.03, n_cycles], "R": [61.87, 0.98, n_cycles]},
        "double_support_pct": {"": [21.4, 1.7, n_cycles]},
        "stride_time": {"L": [1.0981, 0.0123, n_cycles], "R": [1.1012, 0.0131, n_cycles]},
        "foot_progression": {"L": [-0.1396, 0.0349, n_cycles], "R": [-0.1222, 0.0262, n_cycles]},
    }
    markers = ("LASIS", "RASIS", "LPSIS", "RPSIS", "LLEK", "RLEK", "LLM", "RLM", "LHEE", "RHEE", "LMT2", "RMT2")
    quality = {
        "marker_residuals_mm": {m: {"mean": 2.0 + 0.3 * i, "max": 6.0 + i, "missing_frames": 12 if m == "LHEE" else 0}
                                for i, m in enumerate(markers)},
        "frame_rms_mm": {"mean": 3.1, "max": 8.4},
        "bridged_frames": {"RAnkleFlex": 15, "LKneeFlex": 0},
        "missing_frames": {"RAnkleFlex": 0},
        "outliers": [["RHEE", 120, 123]],
        "pelvis_residuals": {"force_rms_N": 21.5, "force_max_N": 60.2, "force_rms_percent_bw": 3.07,
                             "moment_rms_Nm": 8.1, "moment_max_Nm": 20.3},
        "reserves_Nm": {"R": {"RHipFlex": {"rms": 0.2, "max_abs": 1.25}}, "L": {"LHipFlex": {"rms": 0.1, "max_abs": 0.8}}},
        "event_disagreements": [["L", "Foot Strike", 3.21, ["plate", "zeni"], 3.4]],
        "notes": ["step width from the heel markers"],
    }
    sidecar = {
        "parameters": params,
        "subject": {"mass": 71.5, "height": 1.78, "sex": "M"},
    }
    header = {"patient": patient or {"name": "Jane Testperson", "id": "P-00417", "birth_date": "1984-03-02"},
              "trial": {"name": name}, "walking_velocity": 1.2345, "nr_of_samples": 500}
    return TrialResults(name=name, header=header, channels=channels, sidecar=sidecar, quality=quality_from_json(quality),
                        provenance=Provenance(gaittool_version="0.1.0", options={
                            "hjc_method": "Harrington 2007", "medial_markers": True, "filter": "6 Hz zero-lag"}),
                        events=tuple(Event(**e) for e in events), cycles=tuple(Cycle(**c) for c in cycles))
