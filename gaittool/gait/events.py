"""Gait event detection: force-plate contacts, Zeni et al. 2008, foot velocity, and their fusion.

Conventions (DESIGN.md §3): markers are label -> (T, 3) float64 in metres in the canonical
lab frame (Z up, X the direction of progression, Y to the left), HBM-Gait names (LHEE, RHEE,
LMT2, RMT2, LMT5, RMT5, LASIS, RASIS, LPSIS, RPSIS); axis 0 is the frame; NaN is missing.
Events are :class:`gaittool.io.trial.Event` with ``label`` ``"Foot Strike"`` (heel strike,
initial contact) or ``"Foot Off"`` (toe off), ``side`` ``"L"``/``"R"``, ``time`` in s from the
first frame (frame i is at i / rate_hz) and ``method`` naming the detector. Event times are
sub-frame: crossings are linearly interpolated and peaks parabolically refined.

NaN policy: force samples that are NaN count as "no contact"; marker NaN runs are linearly
bridged for peak picking and filtering, and an event found inside a bridged run is dropped.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from gaittool.runs import true_runs
from gaittool.errors import InputError
from gaittool.io.trial import Event
from gaittool.data import GroundReactions
from gaittool.signal.butterworth import MAX_CUTOFF_HZ, ZERO_LAG_FACTOR, butter_lowpass
from gaittool.signal.peaks import find_peaks

FOOT_STRIKE = "Foot Strike"
FOOT_OFF = "Foot Off"
SIDES = ("L", "R")

# File event labels (C3D EVENT:LABELS, Visual3D, Vicon, Qualisys) -> canonical label.
_LABEL_ALIASES = {
    "foot strike": FOOT_STRIKE, "heel strike": FOOT_STRIKE, "initial contact": FOOT_STRIKE,
    "hs": FOOT_STRIKE, "fs": FOOT_STRIKE, "ic": FOOT_STRIKE,
    "foot off": FOOT_OFF, "toe off": FOOT_OFF, "to": FOOT_OFF, "fo": FOOT_OFF,
}


@dataclass(frozen=True)
class Contact:
    """One foot contact on one force plate.

    Attributes
    ----------
    plate : int
        Plate index (axis 1 of ``GroundReactions.force``).
    side : str
        ``"L"``, ``"R"`` or ``""`` (not assigned to a foot).
    first, last : int
        First and last frame of the contact (Schmitt-trigger "on" run), inclusive.
    start, end : float, s
        Interpolated threshold crossings (rising, falling); NaN where the contact is cut by
        the start or the end of the trial, or where this part of a shared plate's contact does not
        hold the plate's force rise (fall): the other foot's.
    clean : bool
        The contact may be used for events and kinetics.
    reason : str
        Why it is not clean ("" when clean).
    """

    plate: int
    side: str
    first: int
    last: int
    start: float
    end: float
    clean: bool
    reason: str = ""


# ----------------------------------------------------------------------------- helpers

def _bridge_nan(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linearly bridge NaN samples of a (T,) signal (edges held); returns (filled, nan mask)."""
    x = np.asarray(x, dtype=float)
    bad = ~np.isfinite(x)
    if not bad.any():
        return x.copy(), bad
    if bad.all():
        return np.zeros_like(x), bad
    i = np.arange(len(x))
    out = x.copy()
    out[bad] = np.interp(i[bad], i[~bad], x[~bad])
    return out, bad


def _lowpass(x: np.ndarray, *, cutoff_hz: float | None, rate_hz: float) -> np.ndarray:
    """Zero-lag low-pass of a (T,) or (T, k) signal: two passes of a 2nd-order Butterworth, each
    -3 dB at ``cutoff_hz`` (the classic filtfilt of Winter 2009, §3.4), run by gaittool's
    state-variable filter (signal/butterworth.py); NaN bridged, then restored. No filtering when
    ``cutoff_hz`` is None, the signal is shorter than 16 samples, or the cut-off is at or above Nyquist.
    """
    x = np.asarray(x, dtype=float)
    if cutoff_hz is None or cutoff_hz >= 0.5 * rate_hz or x.shape[0] < 16:
        return x.copy()
    cols = x.reshape(x.shape[0], -1)
    filled = np.empty_like(cols)
    bad = np.zeros(cols.shape, bool)
    for j in range(cols.shape[1]):  # loop over the 1-3 components, not frames
        filled[:, j], bad[:, j] = _bridge_nan(cols[:, j])
    whole = min(cutoff_hz * ZERO_LAG_FACTOR, MAX_CUTOFF_HZ, 0.45 * rate_hz)
    out, _, _ = butter_lowpass(filled, cutoff_hz=whole, rate_hz=rate_hz, mode="zero-lag")
    out[bad] = np.nan
    return out.reshape(x.shape)


def _crossing(y0: float, y1: float, level: float) -> float:
    """Fraction in [0, 1] where the segment y0 -> y1 crosses ``level`` (linear interpolation; 0.5 when
    flat, NaN when y0 or y1 is): one crossing at a time, in plain floats (a NumPy call costs ~10 us)."""
    y0, d = float(y0), float(y1) - float(y0)
    f = (level - y0) / d if d != 0 else 0.5
    return min(max(f, 0.0), 1.0)


def _analog_crossing(f: np.ndarray, rate: float, t: float, level: float, *, rising: bool) -> float:
    """Contact onset (rising) or end (falling) from the analog force ``f`` near the marker-rate
    estimate ``t``: the crossing of ``level`` nearest to ``t`` (within +-15 ms, interpolated
    between analog samples); an onset is moved back along the rising edge to zero force
    (level / slope, slope over the next 3 ms, at most 10 ms); ``t`` if there is no crossing."""
    if not np.isfinite(t) or rate <= 0 or len(f) < 2:
        return t
    c = int(round(t * rate))
    a, b = max(0, c - int(0.015 * rate)), min(len(f) - 1, c + int(0.015 * rate))
    seg = f[a:b + 1]
    above = seg > level
    flips = np.flatnonzero(above[1:] & ~above[:-1]) if rising else np.flatnonzero(~above[1:] & above[:-1])
    if flips.size == 0:
        return t
    i = flips[np.argmin(np.abs(a + flips - c))] + a
    t_cross = (i + float(_crossing(f[i], f[i + 1], level))) / rate
    # the threshold is reached level / slope after the heel lands: move the onset back along the
    # rising edge (slope over the next 3 ms), at most 10 ms. Toe off keeps the crossing itself:
    # the unloading tail is shallow and plates with a baseline offset would push it late
    k = max(2, int(round(0.003 * rate)))
    if rising:
        j = min(len(f) - 1, i + 1 + k)
        slope = (f[j] - f[i + 1]) / ((j - i - 1) / rate) if j > i + 1 else 0.0
        return t_cross - min(level / slope, 0.010) if slope > 0 else t_cross
    return t_cross


def _parabolic(y: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Sub-frame location of extrema at frames ``k`` by a parabola through k-1, k, k+1."""
    k = np.asarray(k, dtype=int)
    inner = (k > 0) & (k < len(y) - 1)
    out = k.astype(float)
    ki = k[inner]
    ym, y0, yp = y[ki - 1], y[ki], y[ki + 1]
    den = ym - 2 * y0 + yp
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = np.where(den != 0, 0.5 * (ym - yp) / den, 0.0)
    out[inner] = ki + np.clip(delta, -0.5, 0.5)
    return out


def _marker(markers: dict, name: str) -> np.ndarray | None:
    xyz = markers.get(name)
    if xyz is None:
        return None
    xyz = np.asarray(xyz, dtype=float)
    return xyz if np.isfinite(xyz).any() else None


def pelvis_centre(markers: dict[str, np.ndarray]) -> np.ndarray:
    """(T, 3) m pelvis centre: mid-PSIS (the sacrum, as Zeni et al. 2008 use), else the mean of the pelvis markers present.

    Parameters
    ----------
    markers : dict[str, (T, 3) float64], m

    Notes
    -----
    Mid-PSIS is used in frames where both PSIS are present; other frames use the mean of
    whichever of LASIS, RASIS, LPSIS, RPSIS are present (NaN when none is).
    """
    psis = [m for m in (_marker(markers, "LPSIS"), _marker(markers, "RPSIS")) if m is not None]
    all4 = [m for m in (_marker(markers, n) for n in ("LASIS", "RASIS", "LPSIS", "RPSIS")) if m is not None]
    if not all4:
        raise InputError(None, "has none of the pelvis markers LASIS, RASIS, LPSIS, RPSIS",
                         "label the pelvis markers or map them in session.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # all-NaN frames stay NaN
        mean4 = np.nanmean(np.stack(all4), axis=0)
    if len(psis) == 2:
        mid = 0.5 * (psis[0] + psis[1])
        return np.where(np.isfinite(mid), mid, mean4)
    return mean4


def toe_marker(markers: dict[str, np.ndarray], side: str) -> np.ndarray | None:
    """(T, 3) m toe point of one foot: MT2, else the mid-point of MT1 and MT5, else MT5 (None if none).

    The manual's HBM-Gait set has MT2 and MT5; the fall-backs serve marker sets without MT2
    (e.g. the Fukuchi 2018 treadmill trials).
    """
    mt2 = _marker(markers, f"{side}MT2")
    if mt2 is not None:
        return mt2
    mt1, mt5 = _marker(markers, f"{side}MT1"), _marker(markers, f"{side}MT5")
    if mt1 is not None and mt5 is not None:
        return 0.5 * (mt1 + mt5)
    return mt5 if mt5 is not None else mt1


def normalise_event_labels(events) -> list[Event]:
    """File events with canonical labels: ``"Foot Strike"``/``"Foot Off"`` and side ``"L"``/``"R"``.

    Accepts the labels found in the wild: ``"Foot Strike"``/``"Foot Off"`` with a context side
    (Vicon, Qualisys), ``"LHS"``/``"RTO"`` (Visual3D), ``"Left Heel Strike"``... Other labels
    (``"LON"``, ``"General"``...) are kept unchanged and are ignored by the cycle builder.
    """
    out = []
    for ev in events:
        label, side = ev.label.strip(), ev.side.strip()
        low = label.lower()
        for word, s in (("left ", "L"), ("right ", "R")):
            if low.startswith(word):
                side, low = side or s, low[len(word):]
        if low not in _LABEL_ALIASES and len(low) in (3, 4) and low[0] in "lr" and low[1:] in _LABEL_ALIASES:
            side, low = side or low[0].upper(), low[1:]
        side = {"left": "L", "right": "R"}.get(side.lower(), side.upper()[:1])
        canon = _LABEL_ALIASES.get(low)
        out.append(Event(canon, side, float(ev.time), ev.method) if canon else ev)
    return sorted(out, key=lambda e: e.time)


# ----------------------------------------------------------------------------- force plates

def plate_contacts(grf: GroundReactions, *, rate_hz: float, threshold_n: float = 20.0,
                   hysteresis_n: float = 5.0, min_contact_s: float = 0.05) -> list[Contact]:
    """Foot contacts on every plate from the vertical force, by a Schmitt trigger.

    A contact starts when Fz rises above ``threshold_n`` and ends when it falls below
    ``threshold_n - hysteresis_n``; its times are the interpolated crossings of ``threshold_n``
    (rising before the first frame above, falling after the last frame above). Contacts
    shorter than ``min_contact_s`` are noise and dropped.

    Parameters
    ----------
    grf : GroundReactions
        ``force`` (T, P, 3) N at the marker rate, ``foot_assignment`` (T, P) int8
        (-1 none, 0 right, 1 left), ``invalid_contacts`` (plate, side, first, last, reason).
    rate_hz : float, Hz
    threshold_n, hysteresis_n : float, N
    min_contact_s : float, s

    Returns
    -------
    list of Contact, sorted by first frame. A plate contact whose load passes from one foot to
    the other (a shared plate: one foot, both, the other) is split where ``grf.foot_assignment``
    changes; a part that does not begin (end) at the plate's force rise (fall) has ``start``
    (``end``) NaN. ``clean`` is False for parts that overlap an entry of ``grf.invalid_contacts``
    of their side, that no foot is assigned to, or that are cut by the trial's start or end
    (their force rise or fall was not recorded).
    """
    if not 0 <= hysteresis_n < threshold_n:
        raise InputError(None, f"has a hysteresis of {hysteresis_n} N for a {threshold_n} N threshold",
                         "choose 0 <= hysteresis < threshold")
    force = np.asarray(grf.force, dtype=float)
    if force.ndim != 3 or force.shape[2] != 3:
        raise InputError(None, f"has ground reaction forces of shape {force.shape}, not (T, P, 3)",
                         "pass GroundReactions from dynamics.forceplates")
    T, P = force.shape[:2]
    assign = np.asarray(grf.foot_assignment)
    # time contacts on the unfiltered force where the plate stage kept it: the low-pass filter
    # smears the heel-strike edge by one or two frames
    raw = getattr(grf, "vertical_unfiltered", None)
    analog, analog_rates = tuple(getattr(grf, "vertical_analog", ())), tuple(getattr(grf, "analog_rates", ()))
    fz_all = np.nan_to_num(raw if raw is not None else force[:, :, 2], nan=0.0)
    lo_level = threshold_n - hysteresis_n
    frames = np.arange(T)
    contacts: list[Contact] = []
    for p in range(P):  # a handful of plates
        fz = fz_all[:, p]
        hi, lo = fz > threshold_n, fz < lo_level
        idx = np.maximum.accumulate(np.where(hi | lo, frames, -1))
        state = np.where(idx >= 0, hi[np.maximum(idx, 0)], False)
        for a, stop in true_runs(state):  # loop over contacts
            b = stop - 1                  # the contact's last frame
            above = np.flatnonzero(hi[a:b + 1]) + a
            k = above[-1]
            start = np.nan if a == 0 else (a - 1 + _crossing(fz[a - 1], fz[a], threshold_n)) / rate_hz
            end = np.nan if k >= T - 1 else (k + _crossing(fz[k], fz[k + 1], threshold_n)) / rate_hz
            if p < len(analog):   # refine on the analog samples around the marker-frame crossing
                start = _analog_crossing(analog[p], analog_rates[p], start, threshold_n, rising=True)
                end = _analog_crossing(analog[p], analog_rates[p], end, threshold_n, rising=False)
            if (k - a + 1) / rate_hz < min_contact_s:
                continue
            cover = {w: np.zeros(b - a + 1, bool) for w in ("R", "L", "")}
            for ip, who, g0, g1, _why in grf.invalid_contacts:
                if ip == p and who in cover:
                    cover[who][max(g0 - a, 0):max(g1 - a + 1, 0)] = True
            flagged = (cover["R"] & cover["L"]) | cover[""]          # shared, or explained by no foot
            for f0, f1, code in _foot_segments(assign[a:b + 1, p], flagged, a):
                side = {0: "R", 1: "L"}.get(code, "")
                reasons = [str(why) for ip, who, g0, g1, why in grf.invalid_contacts
                           if ip == p and g0 <= f1 and g1 >= f0 and (who in ("", side) or not side)]
                if not side and not reasons:
                    reasons.append("not assigned to a foot")
                if f0 == 0:
                    reasons.append("already loaded at the start of the trial")
                if k >= T - 1 and f1 == b:
                    reasons.append("still loaded at the end of the trial")
                contacts.append(Contact(p, side, int(f0), int(f1), float(start) if f0 == a else np.nan,
                                        float(end) if f1 == b else np.nan, not reasons,
                                        "; ".join(dict.fromkeys(reasons))))
    return sorted(contacts, key=lambda c: (c.first, c.plate))


def _foot_segments(codes: np.ndarray, flagged: np.ndarray, offset: int) -> list[tuple[int, int, int]]:
    """(first, last, code) runs of one plate contact's foot codes (frames inclusive, shifted by
    ``offset``). Unassigned frames that are not ``flagged`` (shared or unexplained loads) -- frames of
    the raw contact that the filtered load does not reach -- take the next kept frame's code (the
    last one's after the last)."""
    codes = np.asarray(codes)
    keep = (codes >= 0) | flagged
    idx = np.flatnonzero(keep)
    filled = codes
    if idx.size:
        n = np.arange(len(codes))
        filled = np.where(keep, codes, codes[idx[np.clip(np.searchsorted(idx, n), 0, idx.size - 1)]])
    cut = np.flatnonzero(np.diff(filled)) + 1
    starts, ends = np.concatenate(([0], cut)), np.concatenate((cut, [len(codes)])) - 1
    return [(int(a + offset), int(b + offset), int(filled[a])) for a, b in zip(starts, ends)]


def plate_events(grf: GroundReactions, *, rate_hz: float, threshold_n: float = 20.0,
                 hysteresis_n: float = 5.0, min_contact_s: float = 0.05) -> list[Event]:
    """Heel strikes (rising crossings) and toe offs (falling crossings) of clean plate contacts.

    See :func:`plate_contacts` for the trigger; only contacts with ``clean`` True give
    events (a contact listed in ``grf.invalid_contacts``, e.g. two feet on one plate or a foot
    over the plate's edge, gives none). The side is the one ``grf.foot_assignment`` gives the
    contact; a part of a shared plate's contact gives only the edges that are its own (its
    strike if the plate's force rise is its, its toe off if the fall is). Returns events with
    ``method="plate"`` sorted by time.
    """
    out = []
    for c in plate_contacts(grf, rate_hz=rate_hz, threshold_n=threshold_n,
                            hysteresis_n=hysteresis_n, min_contact_s=min_contact_s):
        if c.clean:
            out += [Event(label, c.side, t, "plate") for label, t in ((FOOT_STRIKE, c.start), (FOOT_OFF, c.end))
                    if np.isfinite(t)]
    return sorted(out, key=lambda e: e.time)


def clean_contact_mask(contacts: list[Contact], *, side: str, n_frames: int, rate_hz: float | None = None) -> np.ndarray:
    """(T,) bool: frames in which a clean contact of ``side`` is on a plate: its loaded frames and,
    with ``rate_hz``, every frame from its onset time to its end time (the onset precedes the
    first frame above the threshold)."""
    mask = np.zeros(n_frames, dtype=bool)
    for c in contacts:
        if c.clean and c.side == side:
            first, last = c.first, c.last
            if rate_hz and np.isfinite(c.start) and np.isfinite(c.end):
                first = min(first, int(np.floor(c.start * rate_hz)))
                last = max(last, int(np.ceil(c.end * rate_hz)))
            mask[max(first, 0):last + 1] = True
    return mask


# ----------------------------------------------------------------------------- Zeni 2008

def _pick_extrema(y: np.ndarray, bad: np.ndarray, *, rate_hz: float, min_interval_s: float,
                  maxima: bool) -> np.ndarray:
    """Sub-frame indices of the prominent maxima (or minima) of a (T,) signal.

    Peaks must be ``min_interval_s`` apart and have a prominence of at least a third of the
    signal's 5-95 % range (the trial's edges count as low ground, so a peak cut by the
    start keeps its prominence); a peak at the first or last frame, or at or next to a
    bridged (NaN) sample, is dropped.
    """
    s = y if maxima else -y
    good = s[~bad]
    if good.size < 3:
        return np.zeros(0)
    span = np.percentile(good, 95) - np.percentile(good, 5)
    if span <= 0:
        return np.zeros(0)
    # one low sample padded at each end lets a peak near the trial's edge have its full prominence
    floor = np.min(good) - span
    k = find_peaks(np.concatenate(([floor], s, [floor])),
                      distance=max(1, int(round(min_interval_s * rate_hz))), prominence=span / 3)
    k = k - 1
    k = k[(k > 0) & (k < len(s) - 1)]                   # an extremum at the first/last frame is not confirmed
    near_bad = np.convolve(bad.astype(float), np.ones(3), mode="same") > 0
    k = k[~near_bad[k]]
    return _parabolic(s, k)


def zeni_events(markers: dict[str, np.ndarray], *, rate_hz: float, min_interval_s: float = 0.35,
                cutoff_hz: float | None = None) -> list[Event]:
    """Heel strikes and toe offs from the heel and toe relative to the pelvis (Zeni et al. 2008).

    t_HS = argmax_t (X_HEE(t) - X_sacrum(t)),   t_TO = argmin_t (X_toe(t) - X_sacrum(t)),
    X the direction of progression (Zeni JA, Richards JG, Higginson JS, Gait Posture 2008;
    27:710-714, "coordinate-based" algorithm), so it works overground and on a treadmill.

    Parameters
    ----------
    markers : dict[str, (T, 3) float64], m
        Needs LHEE/RHEE, a toe marker (LMT2/RMT2; see :func:`toe_marker`) and pelvis markers
        (:func:`pelvis_centre`).
    rate_hz : float, Hz
    min_interval_s : float, s
        Minimum time between two events of the same kind and side (peak distance).
    cutoff_hz : float or None, Hz
        Optional zero-lag low-pass of the relative positions before peak picking.

    Returns
    -------
    list of Event (``method="zeni"``), sorted by time.

    Notes
    -----
    Peaks are required to stand out by a third of the signal's range, which rejects the
    small wobbles of noisy data; a side with no heel (toe) marker gives no strikes (offs).
    """
    pc = pelvis_centre(markers)[:, 0]
    out = []
    for side in SIDES:
        for label, pt, maxima in ((FOOT_STRIKE, _marker(markers, f"{side}HEE"), True),
                                  (FOOT_OFF, toe_marker(markers, side), False)):
            if pt is None:
                continue
            rel, bad = _bridge_nan(_lowpass(pt[:, 0] - pc, cutoff_hz=cutoff_hz, rate_hz=rate_hz))
            for k in _pick_extrema(rel, bad, rate_hz=rate_hz, min_interval_s=min_interval_s, maxima=maxima):
                out.append(Event(label, side, float(k / rate_hz), "zeni"))
    return sorted(out, key=lambda e: e.time)


# ----------------------------------------------------------------------------- foot velocity

def _ground_velocity(v: np.ndarray, z: np.ndarray) -> float:
    """Horizontal X velocity of the ground under a foot: the median X velocity in the foot's lowest quarter of frames.

    0 overground; minus the belt speed on a treadmill.
    """
    ok = np.isfinite(v) & np.isfinite(z)
    if ok.sum() < 4:
        return 0.0
    low = z[ok] <= np.percentile(z[ok], 25)
    return float(np.median(v[ok][low]))


def foot_speeds(markers: dict[str, np.ndarray], *, rate_hz: float, cutoff_hz: float | None = 10.0,
                belt_speeds: dict | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Sagittal speeds of the heel and toe relative to the walking surface, per side.

    s = sqrt((vx - u)^2 + vz^2), v the central-difference velocity of the low-passed marker,
    u the surface velocity: minus the belt speed of that side where ``belt_speeds`` gives it,
    else estimated as the heel's median X velocity in its lowest quarter of frames
    (Ghoussayni et al. 2004, Gait Posture 20:266-272, sagittal marker velocity).

    Returns ``{"L": {"heel": (T,), "toe": (T,)}, "R": {...}}`` in m/s (NaN where missing);
    a side or point without markers is left out.
    """
    out: dict[str, dict[str, np.ndarray]] = {}
    for side in SIDES:
        pts = {"heel": _marker(markers, f"{side}HEE"), "toe": toe_marker(markers, side)}
        speeds = {}
        u = None
        belt = _side_belt(belt_speeds, side)
        for name in ("heel", "toe"):
            pt = pts[name]
            if pt is None:
                continue
            xz = _lowpass(pt[:, [0, 2]], cutoff_hz=cutoff_hz, rate_hz=rate_hz)
            v = np.gradient(xz, 1.0 / rate_hz, axis=0) if len(xz) > 1 else np.zeros_like(xz)
            if belt is not None:
                ux = -belt
            else:
                if u is None:
                    ref = pts["heel"] if pts["heel"] is not None else pt
                    refxz = _lowpass(ref[:, [0, 2]], cutoff_hz=cutoff_hz, rate_hz=rate_hz)
                    u = _ground_velocity(np.gradient(refxz[:, 0], 1.0 / rate_hz), refxz[:, 1])
                ux = u
            speeds[name] = np.hypot(v[:, 0] - ux, v[:, 1])
        if speeds:
            out[side] = speeds
    return out


def _side_belt(belt_speeds: dict | None, side: str) -> np.ndarray | float | None:
    """Belt speed under one foot (m/s): the side's belt, else the single belt, else None."""
    if not belt_speeds:
        return None
    key = {"L": "left", "R": "right"}[side]
    val = belt_speeds.get(key, belt_speeds.get("belt"))
    return None if val is None else np.asarray(val, dtype=float)


def calibrate_velocity_thresholds(markers: dict[str, np.ndarray], plate: list[Event], *, rate_hz: float,
                                  cutoff_hz: float | None = 10.0, belt_speeds: dict | None = None) -> dict:
    """Heel and toe speed thresholds (m/s) read off the trial's own plate events.

    threshold_HS = median over plate heel strikes of the heel speed at the strike;
    threshold_TO = median over plate toe offs of the toe speed at the toe off (speeds as
    :func:`foot_speeds`, linearly interpolated to the event time). Returns
    ``{"heel": float, "toe": float}``; a kind without plate events keeps its default.
    """
    speeds = foot_speeds(markers, rate_hz=rate_hz, cutoff_hz=cutoff_hz, belt_speeds=belt_speeds)
    out = dict(DEFAULT_VELOCITY_THRESHOLDS)
    for key, label in (("heel", FOOT_STRIKE), ("toe", FOOT_OFF)):
        vals = []
        for ev in plate:
            s = speeds.get(ev.side, {}).get(key)
            if ev.label == label and s is not None and np.isfinite(ev.time):
                t = np.arange(len(s)) / rate_hz
                vals.append(np.interp(ev.time, t, s))
        vals = np.asarray(vals)
        vals = vals[np.isfinite(vals)]
        if vals.size:
            out[key] = float(np.median(vals))
    return out


DEFAULT_VELOCITY_THRESHOLDS = {"heel": 0.5, "toe": 0.5}   # m/s; replaced by plate calibration where possible


def velocity_events(markers: dict[str, np.ndarray], *, rate_hz: float, thresholds: dict | None = None,
                    calibrate_from: list[Event] | None = None, belt_speeds: dict | None = None,
                    cutoff_hz: float | None = 10.0, min_interval_s: float = 0.35) -> list[Event]:
    """Heel strikes and toe offs where the foot's speed crosses a threshold (foot-velocity method).

    Heel strike: the first frame after a swing speed peak of the heel where the heel's
    sagittal speed falls below ``thresholds["heel"]``; toe off: the last frame before a swing
    speed peak of the toe where the toe's speed was below ``thresholds["toe"]``
    (Ghoussayni et al. 2004; O'Connor et al. 2007, Gait Posture 25:469-474). Crossings are
    linearly interpolated. A foot that lands forefoot first (stepping down from raised plates,
    toe walking) has stopped its toe before its heel: the strike is then the toe's fall below
    the heel threshold, where that comes up to 0.15 s before the heel's (initial contact is the
    first part of the foot to touch, Perry & Burnfield 2010, Gait Analysis ch. 2).

    Parameters
    ----------
    markers : dict[str, (T, 3) float64], m
    rate_hz : float, Hz
    thresholds : dict or None, m/s
        ``{"heel": ..., "toe": ...}``; default :data:`DEFAULT_VELOCITY_THRESHOLDS`.
    calibrate_from : list of Event or None
        Plate events of the same trial: the thresholds are then calibrated from them
        (:func:`calibrate_velocity_thresholds`) and ``thresholds`` is ignored.
    belt_speeds : dict or None, m/s
        ``Trial.belt_speeds``; the surface velocity is estimated where absent.
    cutoff_hz : float or None, Hz
        Low-pass cut-off applied to the marker positions before differentiation.
    min_interval_s : float, s
        Minimum time between two swing peaks of one foot.

    Returns
    -------
    list of Event (``method="velocity"``), sorted by time.
    """
    if calibrate_from:
        thr = calibrate_velocity_thresholds(markers, calibrate_from, rate_hz=rate_hz,
                                            cutoff_hz=cutoff_hz, belt_speeds=belt_speeds)
    else:
        thr = {**DEFAULT_VELOCITY_THRESHOLDS, **(thresholds or {})}
    speeds = foot_speeds(markers, rate_hz=rate_hz, cutoff_hz=cutoff_hz, belt_speeds=belt_speeds)
    out = []
    for side, pts in speeds.items():
        strikes = _crossings(pts.get("heel"), thr["heel"], rate_hz=rate_hz, min_interval_s=min_interval_s, falling=True)
        toe_down = _crossings(pts.get("toe"), thr["heel"], rate_hz=rate_hz, min_interval_s=min_interval_s, falling=True)
        for t in strikes:
            first = toe_down[(toe_down < t) & (toe_down >= t - FOREFOOT_LEAD_S * rate_hz)]
            out.append(Event(FOOT_STRIKE, side, float((first[0] if first.size else t) / rate_hz), "velocity"))
        for t in _crossings(pts.get("toe"), thr["toe"], rate_hz=rate_hz, min_interval_s=min_interval_s, falling=False):
            out.append(Event(FOOT_OFF, side, float(t / rate_hz), "velocity"))
    return sorted(_dedupe(out, min_interval_s), key=lambda e: e.time)


FOREFOOT_LEAD_S = 0.15   # s: a toe landing this long at most before the heel's makes the strike


def _crossings(s: np.ndarray | None, level: float, *, rate_hz: float, min_interval_s: float,
               falling: bool) -> np.ndarray:
    """Fractional frames where a point's speed crosses ``level`` next to each of its swing peaks.

    ``falling``: the first fall below the level after each peak (a landing); else the last frame
    below it before each peak, rising (a lift-off). Peaks under 2 x level are not swings; crossings
    beside missing samples are dropped.
    """
    if s is None:
        return np.zeros(0)
    s, bad = _bridge_nan(s)
    peaks = _pick_extrema(s, bad, rate_hz=rate_hz, min_interval_s=min_interval_s, maxima=True)
    pk = np.round(peaks).astype(int)
    pk = pk[s[pk] > 2 * level]
    below = np.flatnonzero(s < level)
    out = []
    for k in pk:  # loop over swings
        j = np.searchsorted(below, k) - (0 if falling else 1)
        if not 0 <= j < below.size or (falling and below[j] == 0) or (not falling and below[j] + 1 >= s.size):
            continue
        i = below[j]
        t = i - 1 + _crossing(s[i - 1], s[i], level) if falling else i + _crossing(s[i], s[i + 1], level)
        if not bad[int(np.floor(t)):int(np.ceil(t)) + 1].any():
            out.append(t)
    return np.asarray(out, dtype=float)


def _dedupe(events: list[Event], min_interval_s: float) -> list[Event]:
    """Drop repeated events of one side and kind closer than ``min_interval_s`` (keep the first)."""
    keep: list[Event] = []
    last: dict[tuple[str, str], float] = {}
    for ev in sorted(events, key=lambda e: e.time):
        key = (ev.side, ev.label)
        if key in last and ev.time - last[key] < min_interval_s:
            continue
        last[key] = ev.time
        keep.append(ev)
    return keep


# ----------------------------------------------------------------------------- matching and fusion

def match_events(reference: list[Event], other: list[Event], *, window_s: float = 0.2) -> list[tuple[Event, Event, float]]:
    """Pair each reference event with the nearest event of the same side and label within ``window_s``.

    Returns (reference event, other event, other.time - reference.time) triples; each event
    is used at most once (greedy by smallest |dt|).
    """
    pairs = []
    for side in {e.side for e in reference}:
        for label in {e.label for e in reference}:
            a = [e for e in reference if e.side == side and e.label == label]
            b = [e for e in other if e.side == side and e.label == label]
            if not a or not b:
                continue
            ta = np.array([e.time for e in a])[:, None]
            tb = np.array([e.time for e in b])[None, :]
            d = np.abs(tb - ta)
            order = np.dstack(np.unravel_index(np.argsort(d, axis=None), d.shape))[0]
            used_a, used_b = set(), set()
            for i, j in order:
                if d[i, j] > window_s:
                    break
                if i in used_a or j in used_b:
                    continue
                used_a.add(i)
                used_b.add(j)
                pairs.append((a[i], b[j], float(b[j].time - a[i].time)))
    return sorted(pairs, key=lambda p: p[0].time)


def compare_events(reference: list[Event], other: list[Event], *, rate_hz: float, tolerance_frames: float = 3,
                   window_s: float = 0.2) -> list[tuple]:
    """Disagreements (side, label, time, (method_ref, method_other), frames) of matched events more than ``tolerance_frames`` apart.

    ``frames`` is (other - reference) in frames, signed; ``time`` is the reference time.
    """
    out = []
    for a, b, dt in match_events(reference, other, window_s=window_s):
        frames = dt * rate_hz
        if abs(frames) > tolerance_frames:
            out.append((a.side, a.label, a.time, (a.method, b.method), round(float(frames), 2)))
    return out


def fuse_events(plate: list[Event], kinematic: list[Event], *, tolerance_frames: float = 3, rate_hz: float,
                window_s: float = 0.2) -> tuple[list[Event], list[tuple]]:
    """One event list: plate events where a clean plate contact gave one, kinematic events elsewhere.

    A kinematic event within ``window_s`` of a plate event of the same side and label is
    replaced by the plate event; those more than ``tolerance_frames`` apart are reported.
    Every event keeps its ``method``.

    Returns
    -------
    events : list of Event, sorted by time
    disagreements : list of (side, label, time, (plate method, kinematic method), frames)
    """
    pairs = match_events(plate, kinematic, window_s=window_s)
    replaced = {id(b) for _, b, _ in pairs}
    events = list(plate) + [e for e in kinematic if id(e) not in replaced]
    disagreements = [(a.side, a.label, a.time, (a.method, b.method), round(float(dt * rate_hz), 2))
                     for a, b, dt in pairs if abs(dt * rate_hz) > tolerance_frames]
    return sorted(events, key=lambda e: e.time), disagreements
