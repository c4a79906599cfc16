"""Normal adult ranges of 14 kinetic and ground-reaction features of one gait cycle (issue 18).

The simulator's normal gait is checked against them (``tests/simulate/test_normal_adult.py``), and
so is every valid kinetic cycle of the bundled sample as ``gaittool report`` computes it
(``python tools/make_sample_data.py --check SESSION``). Curves have 101 samples (0-100 % of the
cycle). Ranges from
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
GRF %BW with fore-aft positive forward (propulsive); keys of a curves dict: ``hip_moment``,
``knee_moment``, ``ankle_moment``, ``hip_power``, ``knee_power``, ``ankle_power``, ``fz``, ``fx``.
"""
from __future__ import annotations

import numpy as np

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
