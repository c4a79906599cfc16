"""Search the simulator's stance-phase constants for the normal stride's fit to the report's band (issue 18).

``python tools/tune_stance.py SEED ITERATIONS`` builds the normal stride at 250 Hz (~3 s each) for random
steps (1-3 constants at a time, Gaussian, a quarter of each range) from the constants in
``gaittool/simulate/motion.py`` and keeps a step when the score rises:

    score = mean(c) + min(c) / 2 - 3 sum_f (distance of feature f outside its range / range width),

c the fractions of the right cycle inside the Schwartz 2008 mean +- 1 SD for the ten sagittal channels
(``tests/simulate/test_normal_adult.py``), f the 14 features of ``gaittool/simulate/normal_ranges.py`` with
margins for the pipeline (knee moment at 45-55 % <= 0.28, knee extensor peak >= 0.42, ...). It prints each
improvement. It starts from the constants as they stand, so a run now refines today's values; those were
rounded from the best of a run started at the constants of 2026-12-18 (seed 1, ~240 iterations, narrower
ranges than KNOBS; a run with these ranges, seed 2, reached the same score), and COP_END was then set to
0.20 through the report (docs/simulate.md).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))     # the repository's tests package

import gaittool.simulate.loads as loads
import gaittool.simulate.motion as motion
from gaittool.errors import SolveError
from gaittool.gait.normative import load_default
from gaittool.simulate.gait import make_pattern
from gaittool.simulate.normal_ranges import FEATURES
from gaittool.simulate.subject import make_subject
from tests.simulate.test_normal_adult import band_coverage, stride_curves  # noqa: E402

#: constant -> (its module, low, high)
KNOBS = {"S_LANDING": (motion, 0.03, 0.12), "COP_PROGRESSION": (motion, 1.0, 1.6), "S_FOOT_FLAT": (motion, 0.12, 0.35),
         "S_HEEL_OFF": (motion, 0.45, 0.6), "HEEL_RISE": (motion, 0.3, 0.45), "COP_END": (motion, 0.0, 0.6),
         "SHARE_POWER": (motion, 0.4, 0.8), "VERTICAL_GAIN": (motion, 0.8, 1.4), "TRAIL_BIAS": (loads, 1.0, 16.0)}
#: feature -> the range used instead of normal_ranges' (margins for the pipeline's filtering and noise)
MARGIN = {"knee moment 45-55 %, largest |value| (N·m/kg)": (0.0, 0.28),
          "knee extensor moment peak 5-25 % (N·m/kg)": (0.42, 0.9),
          "ankle dorsiflexor moment 0-15 % (N·m/kg)": (-0.26, -0.05),
          "vertical GRF first peak (%BW)": (102.0, 123.0), "vertical GRF second peak (%BW)": (102.0, 123.0),
          "fore-aft GRF propulsive peak (%BW)": (11.0, 23.5)}


def score(x: dict, subject, norm) -> tuple[float, dict]:
    for name, value in x.items():
        setattr(KNOBS[name][0], name, value)
    motion._CACHE.clear()
    try:
        stride = motion.build_stride(subject, make_pattern("normal"), rate=250.0)
    except SolveError:
        return -np.inf, {}
    curves = stride_curves(stride, subject.mass, "R")
    cov = band_coverage(norm, curves, "R", 1.0)
    penalty = 0.0
    for name, (fn, lo, hi) in FEATURES.items():
        lo, hi = MARGIN.get(name, (lo, hi))
        v = float(fn(curves))
        penalty += 1.0 if not np.isfinite(v) else (max(0.0, lo - v) + max(0.0, v - hi)) / (hi - lo)
    return float(np.mean(list(cov.values())) + 0.5 * min(cov.values()) - 3 * penalty), cov


def main(seed: int, iterations: int) -> None:
    rng = np.random.default_rng(seed)
    subject, norm = make_subject(), load_default()
    best = {k: float(getattr(module, k)) for k, (module, _, _) in KNOBS.items()}
    best_score, _ = score(best, subject, norm)
    print(f"start {best_score:.4f}", flush=True)
    for it in range(iterations):
        x = dict(best)
        for k in rng.choice(list(KNOBS), size=rng.integers(1, 4), replace=False):
            _, lo, hi = KNOBS[k]
            x[k] = float(np.clip(x[k] + rng.normal(0, 0.25 * (hi - lo)), lo, hi))
        s, cov = score(x, subject, norm)
        if s > best_score:
            best_score, best = s, x
            print(it, round(s, 4), json.dumps({k: round(v, 3) for k, v in x.items()}),
                  {k: round(v, 2) for k, v in cov.items()}, flush=True)
    print("best", json.dumps(best))


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
