"""Fit the simulator's stance design to the report's normative band (issue 18).

``python tools/fit_stance_design.py [ITERATIONS [RATE]]`` fits, by Levenberg-Marquardt, the stance constants
of ``gaittool/simulate/motion.py``, ``loads.TRAIL_BIAS`` and the sine coefficients of ``COP_SHIFT``,
``FORE_AFT_SHIFT`` and ``SHARE_SHIFT``. It fits them on the normal stride and on its two stride-length variants,
from which the sessions draw their strides (``session.stride_variants``; ``VARIANTS``). RATE defaults to
250 Hz: ~3 s a build, ~2.5 min an iteration. 1000 Hz, the samples' grid, resolves the contact transients
(~12 s a build). The Jacobian is taken by forward differences in two processes. The tool starts from the values
as they stand, prints the cost and the band coverage after each iteration, and prints the values at the end,
to be copied into the modules.

Residuals, for each of the three strides: the right cycle of the truth as the report computes it (tau, qd, the
angles and the ground reactions through the pipeline's zero-lag 6 Hz Butterworth, applied exactly on the
period: ``as_reported`` of ``tests/simulate/test_normal_adult.py``):

* each of the 101 samples of the ten sagittal channels (``tests/simulate/test_normal_adult.py``),
  r = sqrt(sqrt(h^2 + 0.01) - 0.1), h = min(max(|z| - 0.5, 0), 1.5), z = (y - mean) / SD of the default
  normative set (Schwartz et al. 2008): r^2 ~ h, so the cost counts the samples outside mean +- 0.5 SD by
  how far (the curves kept off the band's edges, where the report's measurement effects would push them
  out), up to a cap (the swing ankle moment, the foot's own weight, is out of reach of the design); and the
  same outside mean +- 2 SD for the unfiltered truth (no transient at a contact drawn far out of the band);
* each of the 14 features of ``gaittool/simulate/normal_ranges.py``, 100 x its distance outside its range
  over the range's width: of those curves, in the range narrowed by MARGIN for the report's measurement
  effects, and of the unfiltered truth in the range narrowed by RAW_MARGIN (no transient at a contact
  pushed out of the range);
* for the true hip, knee and ankle flexion moments, 100 x the share of the 6-12 Hz band in their spectrum
  above MAX_RIPPLE (ripple that the report's filter would hide; without it the highest terms of the series
  put the knee's share at 0.31).

Today's values come from a sequence of runs (2026-12-25): prototypes of this tool from the constants as
they stood, at 250 Hz, with the residuals above added one at a time as the fits exposed what they left
unchecked (first the report's filtered curves only, then the margin of the knee moment at 45-55 % for the
overground sample's right knee, the unfiltered truth's features and +- 2 SD band at 1000 Hz, then the
ripple), then this tool's, 6 iterations, VERTICAL_GAIN rounded down from its fitted 1.239 to 1.2 so that the
unfiltered truth's second vertical peak stayed below 125 %BW at 1000 Hz (124.8). LATE_STANCE_DELAY came
in the evening: 6 iterations at 250 Hz from 0.03, S_FOOT_FLAT capped, 5 more, then 1000 Hz (the nominal
stride only); then 8 iterations at 250 Hz over the three variants (their knee moment at 45-55 % had been
0.11-0.12 N·m/kg, against the margin's 0.1).
A run now starts from those values, so it refines them; it does not replay the sequence.
"""
from __future__ import annotations

import json
import multiprocessing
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
from gaittool.simulate.session import STRIDE_LENGTH_STEPS, stride_variants
from gaittool.simulate.subject import make_subject
from tests.simulate.test_normal_adult import BAND, as_reported, band_coverage, stride_curves  # noqa: E402
from tests.simulate.test_simulate_loads import ripple_share  # noqa: E402

#: scalar constant -> (its module, step of the finite difference, low, high). S_FOOT_FLAT at most 0.25: the foot
#: is then within 5 % of level at s = 0.20 (the forefoot is down by 11.8 % of stance, Chiu et al. 2013, Gait
#: Posture 37:43-48); left free to 0.4, the fit took it there for a 0.002 lower cost
SCALARS = {"S_LANDING": (motion, 0.015, 0.03, 0.14), "COP_PROGRESSION": (motion, 0.05, 0.9, 1.8),
           "S_FOOT_FLAT": (motion, 0.015, 0.1, 0.25), "S_HEEL_OFF": (motion, 0.015, 0.4, 0.65),
           "HEEL_RISE": (motion, 0.015, 0.25, 0.5), "COP_END": (motion, 0.025, 0.0, 0.6),
           "SHARE_POWER": (motion, 0.025, 0.4, 1.3), "VERTICAL_GAIN": (motion, 0.015, 0.8, 1.3),
           "TRAIL_BIAS": (loads, 1.0, 1.0, 40.0), "LATE_STANCE_DELAY": (motion, 0.01, 0.0, 0.12)}
#: coefficient list of motion.py -> (number of terms, step, bound on each)
SERIES = {"COP_SHIFT": (8, 0.01, 0.16), "FORE_AFT_SHIFT": (8, 0.005, 0.06), "SHARE_SHIFT": (2, 0.015, 0.3)}
#: feature -> the range used instead of normal_ranges' (margins for the report's measurement effects: the
#: overground sample's right knee moment at 45-55 % reads 0.15-0.2 N·m/kg more flexor than the truth, its
#: functional knee centre moved by the thigh markers' soft-tissue artefact, docs/simulate.md)
MARGIN = {"knee moment 45-55 %, largest |value| (N·m/kg)": (0.0, 0.1),
          "knee extensor moment peak 5-25 % (N·m/kg)": (0.45, 0.9),
          "ankle dorsiflexor moment 0-15 % (N·m/kg)": (-0.26, -0.05),
          "vertical GRF first peak (%BW)": (102.0, 123.0), "vertical GRF second peak (%BW)": (102.0, 123.0),
          "fore-aft GRF propulsive peak (%BW)": (11.0, 23.5)}
RATE, CUTOFF_HZ, INSIDE_SD, RAW_INSIDE_SD, CAP_SD = 250.0, 6.0, 0.5, 2.0, 1.5
#: the unfiltered truth's features kept this fraction of their range's width inside it
RAW_MARGIN = 0.03
#: most share of the 6-12 Hz band in the spectrum of the true hip, knee and ankle flexion moments (the ripple
#: the report's filter hides; ``tests/simulate/test_simulate_loads.py`` allows 0.25)
MAX_RIPPLE = 0.2
RIPPLE_DOFS = ("RHipFlex", "RKneeFlex", "RAnkleFlex")
#: fit over the stride-length variants the sessions are made of (False: the nominal stride only)
VARIANTS = True
#: residuals of one stride: the band's samples (filtered and exact), the features (filtered and exact), the ripples
N_RESIDUALS = 2 * 101 * len(BAND) + 2 * len(FEATURES) + len(RIPPLE_DOFS)

SUBJECT, NORM = make_subject(), load_default()


def current() -> np.ndarray:
    """The constants as they stand, in the order of SCALARS then SERIES (each series padded with zeros)."""
    x = [float(getattr(module, name)) for name, (module, *_) in SCALARS.items()]
    for name, (n, *_) in SERIES.items():
        c = list(getattr(motion, name))[:n]
        x += c + [0.0] * (n - len(c))
    return np.array(x)


def bounds() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finite-difference steps, low and high bounds of the parameters."""
    rows = [(step, lo, hi) for _, step, lo, hi in SCALARS.values()]
    for n, step, bound in SERIES.values():
        rows += [(step, -bound, bound)] * n
    return tuple(np.array(col) for col in zip(*rows))


def named(x: np.ndarray) -> dict:
    """x as constant name -> value (SCALARS) or list of coefficients (SERIES)."""
    out = {name: float(v) for name, v in zip(SCALARS, x)}
    i = len(SCALARS)
    for name, (n, *_) in SERIES.items():
        out[name] = [float(v) for v in x[i:i + n]]
        i += n
    return out


def apply(x: np.ndarray) -> None:
    """Set the modules' constants to x (the builder reads them at each build)."""
    for name, v in named(x).items():
        setattr(SCALARS[name][0] if name in SCALARS else motion, name, v)


def stride_residuals(stride) -> tuple[np.ndarray, dict]:
    """The residuals of one stride (module docstring) and its right cycle's curves as reported."""
    curves = stride_curves(as_reported(stride, CUTOFF_HZ), SUBJECT.mass, "R")
    raw = stride_curves(stride, SUBJECT.mass, "R")
    parts = []
    for c, inside in ((curves, INSIDE_SD), (raw, RAW_INSIDE_SD)):
        for key, name in BAND:
            nc = NORM.curves[key]
            y = c["angles"][name if name == "PelvicTilt" else "R" + name] if key.startswith("angle") else c[name]
            h = np.clip(np.abs(y - nc.mean) / nc.sd - inside, 0.0, CAP_SD)
            parts.append(np.sqrt(np.sqrt(h**2 + 0.01) - 0.1))
    for name, (fn, lo, hi) in FEATURES.items():
        inner = RAW_MARGIN * (hi - lo)
        for c, (low, high) in ((curves, MARGIN.get(name, (lo, hi))), (raw, (lo + inner, hi - inner))):
            v = float(fn(c))
            outside = max(0.0, low - v) + max(0.0, v - high)
            parts.append([10.0 if not np.isfinite(v) else 100.0 * outside / (high - low)])
    for dof in RIPPLE_DOFS:
        parts.append([100.0 * max(0.0, ripple_share(stride, dof) - MAX_RIPPLE)])
    return np.concatenate([np.ravel(p) for p in parts]), curves


def evaluate(x: np.ndarray):
    """The residual vector at x, the variants' one after the other, and the nominal stride's right cycle's
    curves as reported (None if a stride cannot be built)."""
    apply(x)
    motion._CACHE.clear()
    steps = sorted(STRIDE_LENGTH_STEPS, key=abs) if VARIANTS else [0.0]     # the nominal stride first
    try:
        done = [stride_residuals(st) for st in stride_variants(SUBJECT, make_pattern("normal"), steps, rate=RATE)]
    except SolveError:
        return np.full(N_RESIDUALS * len(steps), 10.0), None
    return np.concatenate([r for r, _ in done]), done[0][1]


def _shifted(args):
    x, j, h, lo, hi = args
    xx = x.copy()
    xx[j] += h
    return evaluate(np.clip(xx, lo, hi))[0]


def show(label: str, r: np.ndarray, curves) -> None:
    cov = band_coverage(NORM, curves, "R", 1.0) if curves is not None else {}
    print(f"{label}: cost {r @ r:.3f}, inside mean +- 1 SD", {k: round(v, 2) for k, v in cov.items()}, flush=True)


def main(iterations: int) -> None:
    step, lo, hi = bounds()
    x = current()
    r, curves = evaluate(x)
    show("start", r, curves)
    lam = 1.0
    with multiprocessing.get_context("fork").Pool(2) as pool:
        for it in range(iterations):
            shifted = pool.map(_shifted, [(x, j, step[j], lo, hi) for j in range(x.size)])
            J = np.stack([(rj - r) / step[j] for j, rj in enumerate(shifted)], 1)
            A, g = J.T @ J, J.T @ r
            for _ in range(4):
                dx = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-6), g)
                trials = [np.clip(x + f * dx, lo, hi) for f in (1.0, 0.5)]
                done = pool.map(evaluate, trials)
                best = int(np.argmin([rr @ rr for rr, _ in done]))
                if done[best][0] @ done[best][0] < r @ r:
                    x, (r, curves), lam = trials[best], done[best], max(lam / 3, 1e-3)
                    break
                lam *= 4
            else:
                break
            show(f"iteration {it + 1}", r, curves)
    print(json.dumps({name: [round(c, 5) for c in v] if isinstance(v, list) else round(v, 4)
                      for name, v in named(x).items()}))


if __name__ == "__main__":
    RATE = float(sys.argv[2]) if len(sys.argv) > 2 else RATE
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 15)
