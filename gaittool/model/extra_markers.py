"""Which segment an extra tracking marker (beyond the HBM set) moves with, checked across trials.

Static calibration places each extra marker on the segment whose bone line passes nearest to it
in the static pose (``calibrate._nearest_segment``). Nearness can mislead: a shank-cluster marker
just below the knee sits as close to the thigh. Motion settles it. A marker on segment S keeps
its distances to S's other markers in every frame, so for each extra marker X and segment S

    rigidity(X, S) = median over the markers r of S (r != X) of sd_t |X(t) - r(t)|,

with the standard deviation over the frames of the walking and functional trials (pooled over
trials). X moves to the segment of least rigidity where that is under half the rigidity on the
static-pose segment (nearness stays the tie-breaker, as markers near a joint axis keep their
distance to both sides); X is left out of tracking where even the best rigidity exceeds
:data:`MAX_RIGIDITY_MM`: it is on no segment (a loose marker, or an arm). Markers named in
session.toml ``[segments]`` are kept as given.
"""
from __future__ import annotations

import numpy as np

from gaittool.io.trial import Trial
from gaittool.dofs import SEGMENT_NAMES
from gaittool.model.markerset import HBM
from gaittool.model.skeleton import Model

#: A marker whose distances to every segment's markers vary more than this (SD, mm) is left out.
MAX_RIGIDITY_MM = 15.0
#: A marker moves off its static-pose segment only where another is this much more rigid.
SWITCH_RATIO = 0.5
MIN_FRAMES = 20


def _distance_sd(trials: list[Trial], a: str, b: str) -> float:
    """Pooled SD (m) over trials of the distance between markers a and b; NaN without enough frames."""
    ss, n = 0.0, 0
    for t in trials:
        if a not in t.markers or b not in t.markers:
            continue
        d = np.linalg.norm(t.markers[a] - t.markers[b], axis=1)
        d = d[np.isfinite(d)]
        if d.size >= MIN_FRAMES:
            ss += float(((d - d.mean()) ** 2).sum())
            n += d.size - 1
    return float(np.sqrt(ss / n)) if n >= MIN_FRAMES else float("nan")


def assign_by_rigidity(model: Model, trials: list[Trial], explicit: dict[str, str] | None = None) -> dict:
    """Check the static-pose segment of each extra marker against its motion (module docstring).

    Returns ``{marker: {"segment": name or None, "static_segment": name, "rigidity_mm": {segment: sd},
    "method": clause}}`` for every extra marker of the model not in ``explicit``; ``segment`` None
    means: leave it out of tracking.
    """
    explicit = explicit or {}
    seg_of = {n: SEGMENT_NAMES[s] for n, s in zip(model.marker_names, model.marker_segment)}
    members: dict[str, list[str]] = {}
    for n, s in seg_of.items():
        members.setdefault(s, []).append(n)
    out: dict = {}
    for x, s0 in seg_of.items():
        if x in HBM or x in explicit:
            continue
        scores = {}
        for seg, refs in members.items():
            sds = [_distance_sd(trials, x, r) for r in refs if r != x]
            sds = [v for v in sds if np.isfinite(v)]
            if sds:
                scores[seg] = float(np.median(sds)) * 1000.0
        if not scores:
            out[x] = {"segment": s0, "static_segment": s0, "rigidity_mm": {},
                      "method": "static pose (not tracked in the other trials)"}
            continue
        best = min(scores, key=scores.get)
        own = scores.get(s0, np.inf)
        seg, method = s0, "static pose, confirmed by rigidity"
        if best != s0 and scores[best] < SWITCH_RATIO * own:
            seg, method = best, f"rigidity (moves with {best}, not with {s0} as the static pose suggests)"
        if scores.get(seg, np.inf) > MAX_RIGIDITY_MM:
            seg, method = None, f"left out: moves with no segment (least distance SD {scores[best]:.1f} mm)"
        out[x] = {"segment": seg, "static_segment": s0, "method": method,
                  "rigidity_mm": {k: round(v, 2) for k, v in sorted(scores.items(), key=lambda kv: kv[1])}}
    return out
