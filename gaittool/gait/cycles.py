"""Gait cycles (heel strike to the next ipsilateral heel strike), their validity, and time normalisation.

Conventions (DESIGN.md §3): times in s from the trial's first frame, frame i at i / rate_hz;
validity masks are (T,) bool over marker frames; axis 0 is the frame. A cycle is a
:class:`gaittool.results.data.Cycle`; ``reason`` lists every cause of exclusion, kinematic
and kinetic, separated by "; " (empty when the cycle is valid for both).

NaN policy: :func:`normalise` propagates NaN (a normalised sample next to a NaN sample is
NaN); :func:`mean_sd` and :func:`curves_mean_sd` ignore NaN.
"""
from __future__ import annotations

import warnings

import numpy as np

from gaittool.errors import InputError
from gaittool.results.data import Cycle

FOOT_STRIKE = "Foot Strike"
FOOT_OFF = "Foot Off"
SIDES = ("L", "R")


def _side_mask(mask, side: str, n_frames: int) -> np.ndarray | None:
    """A (T,) bool mask for one side from a (T,) mask or a dict side -> (T,) mask (None if absent)."""
    if mask is None:
        return None
    if isinstance(mask, dict):
        m = mask.get(side)
        if m is None:
            return None
    else:
        m = mask
    m = np.asarray(m, dtype=bool)
    if m.shape != (n_frames,):
        raise InputError(None, f"has a validity mask of shape {m.shape} for {n_frames} frames",
                         "pass one bool per marker frame")
    return m


def gait_cycles(events, *, rate_hz: float, n_frames: int, kinematics_valid=None, kinetics_valid=None,
                max_invalid_fraction: float = 0.0, duration_tolerance: float = 0.3) -> tuple[Cycle, ...]:
    """Gait cycles of both sides from an event list, with the validity and the reason for every exclusion.

    A cycle of side S runs from a heel strike ("Foot Strike") of S to the next one of S; its
    foot off is the first "Foot Off" of S inside it.

    Parameters
    ----------
    events : iterable of Event
        Labels other than "Foot Strike"/"Foot Off" are ignored.
    rate_hz : float, Hz
    n_frames : int
        Number of marker frames T.
    kinematics_valid : (T,) bool, dict side -> (T,) bool, or None
        Frames whose kinematics are complete (not NaN, not bridged). None: all frames valid.
    kinetics_valid : dict side -> (T,) bool, (T,) bool, or None
        Frames in which the foot's external load is known (clean plate contact or swing,
        :attr:`Dynamics.kinetics_valid`). None: no cycle has valid kinetics.
    max_invalid_fraction : float
        Largest fraction of invalid kinematic frames a valid cycle may contain.
    duration_tolerance : float
        A cycle whose duration differs from the side's median by more than this fraction of
        the median is "abnormal" and excluded (a missed or spurious heel strike).

    Returns
    -------
    tuple of Cycle, sorted by start time (left and right interleaved).

    Notes
    -----
    Kinetics are valid only for a cycle whose kinematics are valid and in which every frame
    has a known foot load; the duration check needs at least three cycles of the side.
    """
    evs = sorted((e for e in events if e.side in SIDES and np.isfinite(e.time)), key=lambda e: e.time)
    t_end = (n_frames - 1) / rate_hz
    cycles = []
    for side in SIDES:
        hs = np.array([e.time for e in evs if e.side == side and e.label == FOOT_STRIKE])
        fo = np.array([e.time for e in evs if e.side == side and e.label == FOOT_OFF])
        if hs.size < 2:
            continue
        kin = _side_mask(kinematics_valid, side, n_frames)
        kinet = _side_mask(kinetics_valid, side, n_frames)
        durations = np.diff(hs)
        median = float(np.median(durations))
        for start, end, dur in zip(hs[:-1], hs[1:], durations):
            kin_reasons, kinet_reasons = [], []
            inside = fo[(fo > start) & (fo < end)]
            foot_off = float(inside[0]) if inside.size else float("nan")
            if not inside.size:
                kin_reasons.append("no foot off detected")
            if len(durations) >= 3 and abs(dur - median) > duration_tolerance * median:
                kin_reasons.append(f"abnormal duration {dur:.2f} s (median {median:.2f} s)")
            if start < 0 or end > t_end + 0.5 / rate_hz:
                kin_reasons.append("outside the recorded frames")
            f0 = int(np.clip(np.floor(start * rate_hz), 0, n_frames - 1))
            f1 = int(np.clip(np.ceil(end * rate_hz), 0, n_frames - 1))
            if kin is not None:
                bad = 1.0 - float(np.mean(kin[f0:f1 + 1]))
                if bad > max_invalid_fraction:
                    kin_reasons.append(f"kinematics incomplete ({100 * bad:.0f} % of frames missing or bridged)")
            valid_kin = not kin_reasons
            if kinet is None:
                kinet_reasons.append("no kinetics (no force plate data)")
            elif not kinet[int(np.ceil(start * rate_hz)):int(np.floor(end * rate_hz)) + 1].all():
                kinet_reasons.append("no clean plate contact for kinetics")
            if not valid_kin:
                kinet_reasons = []
            reasons = [f"kinematics: {r}" for r in kin_reasons] + [f"kinetics: {r}" for r in kinet_reasons]
            cycles.append(Cycle(side, float(start), float(end), foot_off, valid_kin,
                                valid_kin and not kinet_reasons, "; ".join(reasons)))
    return tuple(sorted(cycles, key=lambda c: (c.start, c.side)))


def normalise(x: np.ndarray, t: np.ndarray, cycle: Cycle, n: int = 101) -> np.ndarray:
    """Linear time normalisation of one cycle to ``n`` points (0 to 100 % of the cycle).

    y_j = x(t_start + j (t_end - t_start) / (n - 1)), j = 0..n-1, x linearly interpolated
    between samples (Winter 2009, §1.2 "time normalisation").

    Parameters
    ----------
    x : (T, ...) float64
        Signal, any trailing shape.
    t : (T,) float64, s
        Sample times, increasing.
    cycle : Cycle
    n : int

    Returns
    -------
    (n, ...) float64; NaN where the cycle lies outside ``t`` or next to a NaN sample.
    """
    return normalise_cycles(x, t, (cycle,), n=n)[0]


def normalise_cycles(x: np.ndarray, t: np.ndarray, cycles, n: int = 101) -> np.ndarray:
    """(C, n, ...) time-normalised cycles of a (T, ...) signal, all cycles at once (see :func:`normalise`).

    x_c(p) = x(t_start + p / (n - 1) (t_end - t_start)), linear interpolation between frames
    (Winter 2009 §1.3); ``cycles`` are Cycle objects or (start, end) pairs in s; a query time
    outside [t[0], t[-1]] gives NaN, and NaN in x propagates."""
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    if x.shape[0] != t.shape[0]:
        raise InputError(None, f"has a signal of {x.shape[0]} samples and {t.shape[0]} times",
                         "pass one time per sample")
    bounds = np.array([(c.start, c.end) if hasattr(c, "start") else tuple(c) for c in cycles],
                      dtype=float).reshape(-1, 2)
    if len(bounds) == 0 or len(t) < 2:
        return np.full((len(bounds), n) + x.shape[1:], np.nan)
    frac = np.linspace(0.0, 1.0, n)
    tq = bounds[:, :1] + frac[None, :] * (bounds[:, 1:] - bounds[:, :1])
    i1 = np.clip(np.searchsorted(t, tq, side="right"), 1, len(t) - 1)
    i0 = i1 - 1
    with np.errstate(invalid="ignore", divide="ignore"):
        w = (tq - t[i0]) / (t[i1] - t[i0])
    outside = (tq < t[0] - 1e-9) | (tq > t[-1] + 1e-9)
    w = w.reshape(w.shape + (1,) * (x.ndim - 1))
    y = x[i0] * (1.0 - w) + x[i1] * w
    y[outside] = np.nan
    return y


def mean_sd(values) -> tuple[float, float, int]:
    """(mean, SD, n) of the finite values; SD with ddof = 1, NaN when n < 2; mean NaN when n = 0."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return float("nan"), float("nan"), 0
    return float(v.mean()), float(v.std(ddof=1)) if n > 1 else float("nan"), n


def curves_mean_sd(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Point-wise (mean, SD) over cycles of (C, n, ...) normalised curves; SD (ddof = 1) is NaN where fewer than 2 cycles."""
    curves = np.asarray(curves, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # all-NaN columns stay NaN
        mean = np.nanmean(curves, axis=0)
        count = np.sum(np.isfinite(curves), axis=0)
        sd = np.where(count > 1, np.nanstd(curves, axis=0, ddof=1), np.nan)
    return mean, sd
