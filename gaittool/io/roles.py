"""What a trial is, from its file name and from how the body moves in it.

File names: the stem is split into words (``FunctionalStatic`` -> functional, static;
``WBDS01walkT01`` -> wbds, 01, walk, t, 01). A name whose words point to one role
(static, hip, knee, walking) gives that role; a name that points to two (``FunctionalStatic``)
or to none (``Movement_trial``) is ambiguous, and the content decides.

Content (canonical frame, HBM marker names, :func:`motion_role`):

* pelvis travel: largest horizontal range (X or Y) of the ASIS/PSIS centroid, m;
* stillness: median over markers of the median distance from the marker's median position, m;
* hip sweep per side: largest angle (deg) between the pelvis-centroid -> lateral-knee direction
  and its median direction (the star arc of manual §3.2 sweeps 30-60 deg);
* knee range per side: range (deg) of the angle between pelvis-centroid -> knee and knee -> ankle
  (a knee-flexion proxy; the functional knee trial of manual §3.3 spans about 0-90 deg);
* heel range per side: largest horizontal range of the heel marker, m (the only leg feature
  where a trial tracks the legs with clusters and no knee markers, as the OpenSim tutorial does).

A trial is static when the pelvis travels under 0.10 m, the stillness is under 20 mm and no
leg moves (sweep and knee range under 10 deg, heel range under 0.15 m); walking when the pelvis
travels more than 1 m, or when both legs move (treadmill); a functional hip trial of one side when that side's hip sweeps more than
25 deg and the other leg stays within 10 deg; a functional knee trial when that side's knee
range exceeds 40 deg and is larger than its hip sweep.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from gaittool.io.trial import Trial

STATIC_WORDS = ("static", "cal", "calib", "calibration", "standing", "stand", "neutral")
HIP_WORDS = ("hip", "star", "hjc", "stararc")
KNEE_WORDS = ("knee", "kjc")
WALK_WORDS = ("walk", "walking", "gait", "dynamic", "treadmill", "overground", "run", "running")
FUNCTIONAL_WORDS = ("functional", "func", "rom", "motion")
LEFT_WORDS = ("l", "left", "links", "lt")
RIGHT_WORDS = ("r", "right", "rechts", "rt")

STATIC_TRAVEL_M = 0.10
STATIC_STILLNESS_M = 0.020
HEEL_MOVES_M = 0.15
STATIC_SWEEP_DEG = 10.0
WALK_TRAVEL_M = 1.0
HIP_SWEEP_DEG = 25.0
KNEE_RANGE_DEG = 40.0


def name_words(stem: str) -> list[str]:
    """Lower-case words of a file stem, split at separators, digits and camel case."""
    return [w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", stem)]


def name_side(stem: str) -> str:
    """``"L"``, ``"R"`` or ``""`` from the words of a file stem."""
    words = set(name_words(stem))
    if words & set(LEFT_WORDS):
        return "L"
    if words & set(RIGHT_WORDS):
        return "R"
    return ""


def name_roles(stem: str) -> set[str]:
    """Roles the file name points to: a subset of {"static", "hip", "knee", "walking", "functional"}."""
    words = set(name_words(stem))
    roles = set()
    for role, vocab in (("static", STATIC_WORDS), ("hip", HIP_WORDS), ("knee", KNEE_WORDS),
                        ("walking", WALK_WORDS), ("functional", FUNCTIONAL_WORDS)):
        if words & set(vocab):
            roles.add(role)
    return roles


@dataclass(frozen=True)
class MotionSummary:
    """How the body moves in a trial (module docstring); NaN where the markers are missing."""

    travel_m: float
    stillness_m: float
    hip_sweep_deg: dict
    knee_range_deg: dict
    heel_range_m: dict

    def describe(self) -> str:
        parts = [f"pelvis moves over {self.travel_m:.2f} m", f"markers move {self.stillness_m * 1000:.0f} mm"]
        for s in "LR":
            if np.isfinite(self.hip_sweep_deg[s]):
                parts.append(f"{s} hip sweeps {self.hip_sweep_deg[s]:.0f} deg")
            if np.isfinite(self.knee_range_deg[s]):
                parts.append(f"{s} knee range {self.knee_range_deg[s]:.0f} deg")
        return ", ".join(parts)


def _nanmean_stack(arrays: list[np.ndarray]) -> np.ndarray | None:
    if not arrays:
        return None
    with np.errstate(invalid="ignore"):
        stack = np.stack(arrays)
        n = np.isfinite(stack).all(axis=2).sum(0)
        total = np.nansum(np.where(np.isfinite(stack), stack, 0.0), axis=0)
        out = total / np.maximum(n, 1)[:, None]
    out[n == 0] = np.nan
    return out


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    nu, nv = np.linalg.norm(u, axis=-1), np.linalg.norm(v, axis=-1)
    c = np.einsum("...i,...i->...", u, v) / (nu * nv)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def motion_summary(trial: Trial) -> MotionSummary:
    """The motion features of a trial (module docstring)."""
    mk = trial.markers
    pelvis = _nanmean_stack([mk[n] for n in ("LASIS", "RASIS", "LPSIS", "RPSIS") if n in mk])
    nan = float("nan")
    travel = nan
    if pelvis is not None:
        ok = np.isfinite(pelvis).all(axis=1)
        if ok.sum() >= 2:
            travel = float(np.ptp(pelvis[ok][:, :2], axis=0).max())
    spreads = []
    for xyz in mk.values():
        ok = np.isfinite(xyz).all(axis=1)
        if ok.sum() >= 2:
            med = np.median(xyz[ok], axis=0)
            spreads.append(float(np.median(np.linalg.norm(xyz[ok] - med, axis=1))))
    stillness = float(np.median(spreads)) if spreads else nan
    sweep, knee, heel = {}, {}, {}
    for s in "LR":
        sweep[s] = knee[s] = heel[s] = nan
        if f"{s}HEE" in mk:
            h = mk[f"{s}HEE"][np.isfinite(mk[f"{s}HEE"]).all(axis=1)]
            heel[s] = float(np.ptp(h[:, :2], axis=0).max()) if len(h) >= 2 else nan
        if pelvis is None or f"{s}LEK" not in mk:
            continue
        thigh = mk[f"{s}LEK"] - pelvis
        ok = np.isfinite(thigh).all(axis=1)
        if ok.sum() < 2:
            continue
        d = thigh[ok] / np.linalg.norm(thigh[ok], axis=1, keepdims=True)
        med = np.median(d, axis=0)
        sweep[s] = float(np.nanmax(_angle(d, med[None])))
        if f"{s}LM" in mk:
            shank = mk[f"{s}LM"] - mk[f"{s}LEK"]
            a = _angle(thigh, shank)
            a = a[np.isfinite(a)]
            if a.size >= 2:
                knee[s] = float(np.percentile(a, 98) - np.percentile(a, 2))
    return MotionSummary(travel, stillness, sweep, knee, heel)


def motion_role(m: MotionSummary) -> tuple[str, str]:
    """(role, side) from the motion: role is "static", "hip", "knee", "walking" or "" (unknown)."""
    sweep = {s: (m.hip_sweep_deg[s] if np.isfinite(m.hip_sweep_deg[s]) else 0.0) for s in "LR"}
    knee = {s: (m.knee_range_deg[s] if np.isfinite(m.knee_range_deg[s]) else 0.0) for s in "LR"}
    heel = {s: (m.heel_range_m[s] if np.isfinite(m.heel_range_m[s]) else 0.0) for s in "LR"}
    if not np.isfinite(m.travel_m):
        return "", ""
    if m.travel_m > WALK_TRAVEL_M:
        return "walking", ""
    moving = [s for s in "LR" if max(sweep[s], knee[s]) > STATIC_SWEEP_DEG or heel[s] > HEEL_MOVES_M]
    if (not moving and m.travel_m < STATIC_TRAVEL_M and np.isfinite(m.stillness_m)
            and m.stillness_m < STATIC_STILLNESS_M):
        return "static", ""
    if len(moving) == 1:
        s = moving[0]
        if knee[s] > KNEE_RANGE_DEG and knee[s] > sweep[s]:
            return "knee", s
        if sweep[s] > HIP_SWEEP_DEG:
            return "hip", s
    if len(moving) == 2:
        return "walking", ""
    return "", ""
