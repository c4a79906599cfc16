"""Spatio-temporal gait parameters (HBM-Gait manual §6) and the whole events -> cycles -> parameters analysis.

Conventions (DESIGN.md §3): markers label -> (T, 3) float64 m in the canonical lab frame
(Z up, X the direction of progression, Y left), HBM-Gait names; times in s from the first
frame (frame i at i / rate_hz); belt speeds m/s, positive when the belt carries the foot
backwards (-X), as ``Trial.belt_speeds`` holds them.

Parameters are stored in SI units (m, s, rad, steps/min; "_pct" entries in % of the gait
cycle) as ``{name: {"L": (mean, sd, n), "R": (...), "": (...)}}`` over the kinematically valid
cycles; a side's entry belongs to the cycles of that side. :data:`PARAMETERS` gives each
one's label and clinical unit; :func:`format_gait_table` prints them.

Definitions (manual §6; "S" the cycle's side, "O" the other side, cycle HS_S(i) -> HS_S(i+1)
with foot off FO_S, contralateral foot off FO_O and strike HS_O inside it):

* stride time = HS_S(i+1) - HS_S(i); step time (S) = HS_S(i+1) - HS_O;
* step length (S) = X_HEE,S(HS_S(i+1)) - X_HEE,O(HS_O) + integral of the belt speed under
  the O foot (the one standing on it) from HS_O to HS_S(i+1); stride length = the two
  consecutive steps of the cycle (O step ending at HS_O, then the S step);
* step width (S) = |Y_HEE,S(HS_S(i+1)) - Y_HEE,O(HS_O)|;
* stance = FO_S - HS_S(i), swing = HS_S(i+1) - FO_S, both also in % of the stride time;
* double support = (FO_O - HS_S(i)) + (FO_S - HS_O); single support = HS_O - FO_O;
* cadence = 120 / stride time (steps/min; the side's two steps per stride);
* walking speed = pelvis-centre horizontal displacement over the cycle / stride time, plus
  the mean belt speed on a treadmill (projected on X there);
* foot progression angle = the HEE->MT2 line's angle to +X in the horizontal plane,
  positive pointing medially (in-toeing), averaged over 15-50 % of stance.
"""
from __future__ import annotations

import numpy as np

from gaittool.errors import InputError
from gaittool.gait.cycles import FOOT_OFF, FOOT_STRIKE, SIDES, gait_cycles, kinetics_mask, mean_sd
from gaittool.gait.events import (
    compare_events, fuse_events, normalise_event_labels, pelvis_centre,
    plate_contacts, plate_events, toe_marker, velocity_events, zeni_events,
)
from gaittool.gait.stability import STABILITY_PARAMETERS
from gaittool.io.trial import Event, Trial
from gaittool.data import GaitAnalysis, GroundReactions, Kinematics

# name -> (label, SI unit, clinical unit, factor SI -> clinical)
SPATIOTEMPORAL: dict[str, tuple[str, str, str, float]] = {
    "walking_speed": ("Walking speed", "m/s", "m/s", 1.0),
    "cadence": ("Cadence", "steps/min", "steps/min", 1.0),
    "stride_time": ("Stride time", "s", "s", 1.0),
    "step_time": ("Step time", "s", "s", 1.0),
    "stride_length": ("Stride length", "m", "m", 1.0),
    "step_length": ("Step length", "m", "m", 1.0),
    "step_width": ("Step width", "m", "m", 1.0),
    "stance_time": ("Stance time", "s", "s", 1.0),
    "swing_time": ("Swing time", "s", "s", 1.0),
    "stance_pct": ("Stance", "%", "%", 1.0),
    "swing_pct": ("Swing", "%", "%", 1.0),
    "single_support_time": ("Single support", "s", "s", 1.0),
    "single_support_pct": ("Single support", "%", "%", 1.0),
    "double_support_time": ("Double support", "s", "s", 1.0),
    "double_support_pct": ("Double support", "%", "%", 1.0),
    "foot_progression": ("Foot progression angle", "rad", "deg", 180.0 / np.pi),
}
#: Every per-trial parameter: the spatio-temporal ones above, then the stability measures (gait/stability.py).
PARAMETERS: dict[str, tuple[str, str, str, float]] = {**SPATIOTEMPORAL, **STABILITY_PARAMETERS}
MID_STANCE = (0.15, 0.50)   # fraction of stance over which the foot progression angle is averaged
OTHER = {"L": "R", "R": "L"}


def _interp(x: np.ndarray, t: float, rate_hz: float) -> np.ndarray:
    """Value of a (T, ...) signal at time t by linear interpolation between frames (NaN outside)."""
    f = t * rate_hz
    if not np.isfinite(f) or f < 0 or f > x.shape[0] - 1:
        return np.full(x.shape[1:], np.nan)
    i0 = int(min(np.floor(f), x.shape[0] - 2)) if x.shape[0] > 1 else 0
    w = f - i0
    return x[i0] * (1 - w) + x[min(i0 + 1, x.shape[0] - 1)] * w


def _belt_array(belt_speeds: dict | None, side: str, n_frames: int) -> np.ndarray | None:
    """(T,) belt speed under one foot, m/s: the side's belt ("left"/"right"), else "belt"; None if absent."""
    if not belt_speeds:
        return None
    key = {"L": "left", "R": "right"}[side]
    v = belt_speeds.get(key, belt_speeds.get("belt"))
    if v is None:
        return None
    v = np.broadcast_to(np.asarray(v, dtype=float), (n_frames,)).copy()
    return np.nan_to_num(v, nan=float(np.nanmean(v)) if np.isfinite(v).any() else 0.0)


def belt_travel(belt: np.ndarray | None, t0: float, t1: float, *, rate_hz: float) -> float:
    """Belt travel from t0 to t1 in m: the trapezoidal integral of the belt speed (0 without a belt)."""
    if belt is None:
        return 0.0
    n = belt.shape[0]
    t = np.arange(n) / rate_hz
    inner = (t > t0) & (t < t1)
    ts = np.concatenate(([t0], t[inner], [t1]))
    vs = np.interp(ts, t, belt)
    return float(np.sum(0.5 * (vs[1:] + vs[:-1]) * np.diff(ts)))


def foot_progression(markers: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Foot progression angle per side, (T,) deg: the HEE->MT2 line against +X in the horizontal plane.

    angle_R = atan2(dy, dx), angle_L = -atan2(dy, dx), (dx, dy) = MT2 - HEE, so that a foot
    pointing medially (in-toeing) is positive on both sides (manual §6). The toe point falls
    back to mid-MT1/MT5 or MT5 where MT2 is absent (:func:`gaittool.gait.events.toe_marker`).
    A side without heel or toe marker is left out.
    """
    out = {}
    for side in SIDES:
        heel, toe = markers.get(f"{side}HEE"), toe_marker(markers, side)
        if heel is None or toe is None:
            continue
        d = np.asarray(toe, dtype=float) - np.asarray(heel, dtype=float)
        ang = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        out[side] = ang if side == "R" else -ang
    return out


def estimate_belt_speed(markers: dict[str, np.ndarray], events, *, rate_hz: float) -> float:
    """Belt speed (m/s, positive backwards) from the stance feet: minus the median heel X velocity over 15-50 % of stance.

    Used on a treadmill trial whose file stores no belt speed; NaN when no stance has both a
    heel strike and a foot off.
    """
    vals = []
    for side in SIDES:
        heel = markers.get(f"{side}HEE")
        if heel is None:
            continue
        vx = np.gradient(np.asarray(heel, dtype=float)[:, 0], 1.0 / rate_hz)
        hs = sorted(e.time for e in events if e.side == side and e.label == FOOT_STRIKE)
        fo = sorted(e.time for e in events if e.side == side and e.label == FOOT_OFF)
        for t0 in hs:
            later = [t for t in fo if t > t0]
            if not later:
                continue
            st = later[0] - t0
            f0 = int(np.ceil((t0 + MID_STANCE[0] * st) * rate_hz))
            f1 = int(np.floor((t0 + MID_STANCE[1] * st) * rate_hz))
            vals.append(vx[f0:f1 + 1])
    v = np.concatenate(vals) if vals else np.zeros(0)
    v = v[np.isfinite(v)]
    return float(-np.median(v)) if v.size else float("nan")


def is_treadmill(markers: dict[str, np.ndarray], *, rate_hz: float, belt_speeds: dict | None = None) -> bool:
    """True for a treadmill trial: belt speeds given, or the pelvis advances < 0.15 m/s on average while the heels move."""
    if belt_speeds:
        return True
    pc = pelvis_centre(markers)
    ok = np.flatnonzero(np.isfinite(pc[:, 0]))
    if ok.size < 2:
        return False
    speed = np.hypot(*(pc[ok[-1], :2] - pc[ok[0], :2])) / ((ok[-1] - ok[0]) / rate_hz)
    heel = markers.get("RHEE", markers.get("LHEE"))
    moving = heel is not None and np.nanmax(heel[:, 0]) - np.nanmin(heel[:, 0]) > 0.2
    return bool(speed < 0.15 and moving)


def trial_walking_speed(markers: dict[str, np.ndarray], *, rate_hz: float, belt_speeds: dict | None = None) -> float:
    """Walking speed (m/s) over the whole trial: pelvis-centre displacement between its first and last present frames / time, plus the mean belt speed.

    Overground the horizontal (XY) distance, on a treadmill the X displacement (manual §6); NaN
    when the pelvis centre is present in fewer than two frames.
    """
    pc = pelvis_centre(markers)
    ok = np.flatnonzero(np.isfinite(pc).all(axis=1))
    if ok.size < 2:
        return float("nan")
    dt = (ok[-1] - ok[0]) / rate_hz
    d = pc[ok[-1]] - pc[ok[0]]
    if not belt_speeds:
        return float(np.hypot(d[0], d[1]) / dt)
    belts = [_belt_array(belt_speeds, s, pc.shape[0]) for s in SIDES]
    return float(d[0] / dt + np.mean([b.mean() for b in belts if b is not None]))


def spatiotemporal_per_cycle(markers: dict[str, np.ndarray], events, cycles, *, rate_hz: float,
                             belt_speeds: dict | None = None) -> dict:
    """Every spatio-temporal parameter for every kinematically valid cycle (definitions in the module docstring).

    Parameters
    ----------
    markers : dict[str, (T, 3) float64], m
        LHEE, RHEE, pelvis markers; LMT2/RMT2 for the foot progression angle.
    events : iterable of Event
    cycles : iterable of Cycle
    rate_hz : float, Hz
    belt_speeds : dict or None, m/s
        ``{"left": (T,), "right": (T,)}`` or ``{"belt": (T,) or float}``; None overground.

    Returns
    -------
    dict name -> {"L": list of float, "R": list of float} in SI units (NaN where a cycle lacks
    the event a parameter needs), plus ``"cycle_start"`` (s) to align them with the cycles.
    """
    n = next(iter(markers.values())).shape[0] if markers else 0
    evs = [e for e in events if e.side in SIDES and np.isfinite(e.time)]
    hs = {s: np.array(sorted(e.time for e in evs if e.side == s and e.label == FOOT_STRIKE)) for s in SIDES}
    fo = {s: np.array(sorted(e.time for e in evs if e.side == s and e.label == FOOT_OFF)) for s in SIDES}
    heel = {s: np.asarray(markers[f"{s}HEE"], dtype=float) for s in SIDES if f"{s}HEE" in markers}
    belts = {s: _belt_array(belt_speeds, s, n) for s in SIDES}
    treadmill = bool(belt_speeds)
    pc = pelvis_centre(markers)
    fpa = foot_progression(markers)
    names = list(SPATIOTEMPORAL) + ["cycle_start"]
    out: dict[str, dict[str, list]] = {k: {"L": [], "R": []} for k in names}

    def first_in(arr, a, b):
        x = arr[(arr > a) & (arr < b)]
        return float(x[0]) if x.size else np.nan

    for c in sorted(cycles, key=lambda c: c.start):
        if not c.valid_kinematics:
            continue
        S, O = c.side, OTHER[c.side]
        t0, t1, t_fo = c.start, c.end, c.foot_off
        t_ohs, t_ofo = first_in(hs[O], t0, t1), first_in(fo[O], t0, t1)
        if np.isfinite(t_ofo) and np.isfinite(t_ohs) and t_ofo > t_ohs:
            t_ofo = np.nan          # the O foot off must come before the O strike
        stride = t1 - t0
        stance = t_fo - t0
        swing = t1 - t_fo
        ds = (t_ofo - t0) + (t_fo - t_ohs)
        ss = t_ohs - t_ofo
        v = dict.fromkeys(names, np.nan)
        v.update(cycle_start=t0, stride_time=stride, cadence=120.0 / stride, stance_time=stance,
                 swing_time=swing, stance_pct=100 * stance / stride, swing_pct=100 * swing / stride,
                 double_support_time=ds, double_support_pct=100 * ds / stride,
                 single_support_time=ss, single_support_pct=100 * ss / stride, step_time=t1 - t_ohs)
        if S in heel and O in heel and np.isfinite(t_ohs):
            hS0, hS1 = _interp(heel[S], t0, rate_hz), _interp(heel[S], t1, rate_hz)
            hO = _interp(heel[O], t_ohs, rate_hz)
            step_s = hS1[0] - hO[0] + belt_travel(belts[O], t_ohs, t1, rate_hz=rate_hz)
            step_o = hO[0] - hS0[0] + belt_travel(belts[S], t0, t_ohs, rate_hz=rate_hz)
            v.update(step_length=step_s, stride_length=step_s + step_o, step_width=abs(hS1[1] - hO[1]))
        p0, p1 = _interp(pc, t0, rate_hz), _interp(pc, t1, rate_hz)
        if treadmill:
            belt_mean = np.nanmean([np.mean(belts[s][int(t0 * rate_hz):int(np.ceil(t1 * rate_hz)) + 1])
                                    for s in SIDES if belts[s] is not None])
            v["walking_speed"] = (p1[0] - p0[0]) / stride + belt_mean
        else:
            v["walking_speed"] = np.hypot(p1[0] - p0[0], p1[1] - p0[1]) / stride
        if S in fpa and np.isfinite(stance):
            f0 = int(np.ceil((t0 + MID_STANCE[0] * stance) * rate_hz))
            f1 = int(np.floor((t0 + MID_STANCE[1] * stance) * rate_hz))
            seg = fpa[S][max(f0, 0):f1 + 1]
            if np.isfinite(seg).any():
                v["foot_progression"] = float(np.radians(np.nanmean(seg)))
        for k in names:
            out[k][S].append(float(v[k]))
    return out


def spatiotemporal(markers: dict[str, np.ndarray], events, cycles, *, rate_hz: float,
                   belt_speeds: dict | None = None) -> dict:
    """Spatio-temporal parameters per side as ``{name: {"L": (mean, sd, n), "R": ..., "": ...}}`` (manual §6).

    Mean, SD (ddof = 1; NaN for a single cycle) and n over the kinematically valid cycles of
    each side; ``""`` pools both sides. See :func:`spatiotemporal_per_cycle` for the
    definitions and arguments. SI units (:data:`PARAMETERS`).
    """
    per = spatiotemporal_per_cycle(markers, events, cycles, rate_hz=rate_hz, belt_speeds=belt_speeds)
    return _aggregate(per)


def _aggregate(per: dict) -> dict:
    out = {}
    for name in SPATIOTEMPORAL:
        vals = per[name]
        out[name] = {"L": mean_sd(vals["L"]), "R": mean_sd(vals["R"]), "": mean_sd(vals["L"] + vals["R"])}
    return out


def _kinematics_mask(trial: Trial, kinematics: Kinematics | None) -> dict[str, np.ndarray]:
    """Per side (T,) bool: frames whose kinematics are complete.

    From ``kinematics.dof_status`` (pelvis, trunk excluded, and the side's leg DOFs not
    missing) where given, else from the side's heel, toe and pelvis markers being present.
    """
    from gaittool.dofs import PELVIS_DOFS, side_dofs
    out = {}
    if kinematics is not None:
        status = np.asarray(kinematics.dof_status)
        for s in SIDES:
            cols = list(PELVIS_DOFS) + list(side_dofs(s).values())
            out[s] = np.all(status[:, cols] != 2, axis=1)
        return out
    pc = pelvis_centre(trial.markers)
    for s in SIDES:
        ok = np.isfinite(pc).all(axis=1)
        for pt in (trial.markers.get(f"{s}HEE"), toe_marker(trial.markers, s)):
            ok &= np.zeros(trial.n_frames, bool) if pt is None else np.isfinite(pt).all(axis=1)
        out[s] = ok
    return out


def _trial_events(trial: Trial, plate: list, belt_speeds: dict | None, *, use_file_events: bool, heels: bool,
                  tolerance_frames: float, notes: list) -> tuple[list, list]:
    """(events, disagreements) of :func:`analyse_gait`: plate and kinematic events fused, or the file's
    events compared against them; what was used is appended to ``notes``."""
    markers, rate = trial.markers, trial.rate
    if plate and sum(e.label == FOOT_STRIKE for e in plate) >= 1 and sum(e.label == FOOT_OFF for e in plate) >= 1:
        kinematic = velocity_events(markers, rate_hz=rate, calibrate_from=plate, belt_speeds=belt_speeds)
        kin_name = "foot velocity (thresholds calibrated on this trial's plate contacts)"
    else:
        kinematic = zeni_events(markers, rate_hz=rate) if heels else []
        kin_name = "Zeni et al. 2008"
    detected, disagreements = fuse_events(plate, kinematic, tolerance_frames=tolerance_frames, rate_hz=rate)

    file_events = [e for e in normalise_event_labels(trial.events) if e.label in (FOOT_STRIKE, FOOT_OFF) and e.side in SIDES]
    file_events = [Event(e.label, e.side, e.time, "file") for e in file_events]
    if use_file_events:
        if not file_events:
            raise InputError(trial.source or None, "has no foot strike or foot off events stored",
                             "run without --events file to detect them")
        events = file_events
        disagreements = compare_events(file_events, detected, rate_hz=rate, tolerance_frames=tolerance_frames)
        notes.append(f"events from the file ({len(file_events)}); detected events ({kin_name}) used only for comparison")
    else:
        events = detected
        if file_events:
            disagreements += compare_events(file_events, detected, rate_hz=rate, tolerance_frames=tolerance_frames)
            notes.append(f"{len(file_events)} events stored in the file were kept aside (not used); "
                         "use the file's events to analyse with them")
        if kinematic:
            notes.append(f"kinematic events by {kin_name}")
    return events, disagreements


def _cycle_notes(events: list, cycles, contacts: list) -> list[str]:
    """Per side, why there are few or no (valid) cycles, for :func:`analyse_gait`'s notes."""
    notes = []
    for s, name in (("L", "left"), ("R", "right")):
        n_hs = sum(e.side == s and e.label == FOOT_STRIKE for e in events)
        side_cycles = [c for c in cycles if c.side == s]
        n_valid = sum(c.valid_kinematics for c in side_cycles)
        if n_hs < 2:
            notes.append(f"{n_hs} {name} heel strike{'s' if n_hs != 1 else ''}: no {name} gait cycle")
        elif n_valid == 0:
            notes.append(f"no valid {name} cycle ({len(side_cycles)} excluded): no {name} parameters")
        elif n_valid == 1:
            notes.append(f"a single valid {name} stride: no SD")
        excluded = len(side_cycles) - n_valid
        if excluded and n_valid:
            notes.append(f"{excluded} of {len(side_cycles)} {name} cycles excluded (see their reasons)")
        if not any(c.valid_kinetics for c in side_cycles) and contacts and \
                any(c.clean and c.side == s for c in contacts):
            notes.append(f"no {name} cycle has complete kinetics (a clean plate contact and a known swing)")
    return notes


def analyse_gait(trial: Trial, *, grf: GroundReactions | None = None, kinematics: Kinematics | None = None,
                 use_file_events: bool = False, kinematics_valid=None, kinetics_valid=None,
                 threshold_n: float = 20.0, tolerance_frames: float = 3, treadmill: bool | None = None) -> GaitAnalysis:
    """Events, gait cycles and spatio-temporal parameters of one trial.

    Events: plate contacts (:func:`plate_events`) where a clean contact exists, kinematic
    events elsewhere (foot velocity calibrated on the plate events when there are any,
    else Zeni et al. 2008), fused by :func:`fuse_events`; or, with ``use_file_events``, the
    events stored in the file, compared against the detected ones (never overwritten).

    Parameters
    ----------
    trial : Trial
        Canonical-frame markers (HBM-Gait names), ``events`` from the file, ``belt_speeds``.
    grf : GroundReactions or None
        Plate loads at the marker rate; None when the trial has no plates.
    kinematics : Kinematics or None
        Its ``dof_status`` defines complete kinematics where ``kinematics_valid`` is None.
    use_file_events : bool
        Use the file's events instead of detecting them.
    kinematics_valid : (T,) bool or dict side -> (T,) bool, optional
    kinetics_valid : dict side -> (T,) bool, optional
        ``Dynamics.kinetics_valid``; derived from the clean plate contacts where None.
    threshold_n : float, N
        Vertical force threshold of a plate contact.
    tolerance_frames : float
        Events of two sources further apart than this are reported in ``disagreements``.
    treadmill : bool or None
        Whether the trial is on a treadmill, as the session decided it (session.toml
        ``[treadmill] enabled``, else :func:`is_treadmill`; the plate assignment uses the same
        answer); None: :func:`is_treadmill` decides here.

    Returns
    -------
    GaitAnalysis with ``notes`` stating what could not be computed and why.
    """
    markers, rate, T = trial.markers, trial.rate, trial.n_frames
    notes: list[str] = []
    missing = [m for m in ("LHEE", "RHEE") if m not in markers]
    if len(missing) == 2 and not (use_file_events and trial.events):
        raise InputError(trial.source or None, "has neither LHEE nor RHEE", "label the heel markers or map them in session.toml")

    contacts, plate = [], []
    if grf is not None and np.asarray(grf.force).shape[1] > 0:
        contacts = plate_contacts(grf, rate_hz=rate, threshold_n=threshold_n)
        plate = plate_events(grf, rate_hz=rate, threshold_n=threshold_n)
        for s, name in (("L", "left"), ("R", "right")):
            if not any(c.clean and c.side == s for c in contacts):
                notes.append(f"the {name} foot had no clean plate contact: no kinetic cycles for it")
    else:
        notes.append("no force plates: kinematic events only, no kinetic cycles")

    if treadmill is None:
        treadmill = is_treadmill(markers, rate_hz=rate, belt_speeds=trial.belt_speeds) if len(missing) < 2 else False
    belt_speeds = dict(trial.belt_speeds) if trial.belt_speeds else None
    events, disagreements = _trial_events(trial, plate, belt_speeds, use_file_events=use_file_events,
                                          heels=len(missing) < 2, tolerance_frames=tolerance_frames, notes=notes)

    if treadmill and not belt_speeds:
        vb = estimate_belt_speed(markers, events, rate_hz=rate)
        if np.isfinite(vb):
            belt_speeds = {"belt": np.full(T, vb)}
            notes.append(f"treadmill trial without belt speed in the file: belt speed estimated from the stance "
                         f"foot as {vb:.3f} m/s")
        else:
            notes.append("treadmill trial without belt speed: walking speed and step lengths exclude the belt travel")

    if kinematics_valid is None:
        kinematics_valid = _kinematics_mask(trial, kinematics)
    kinetics_reasons = None
    if kinetics_valid is None and contacts:
        feet = None if treadmill else {
            s: np.stack([markers.get(f"{s}{n}", np.full((T, 3), np.nan)) for n in ("HEE", "MT2", "MT5")], axis=1)
            for s in SIDES}
        kinetics_valid, kinetics_reasons = kinetics_mask(events, contacts, grf, n_frames=T, rate_hz=rate,
                                                         foot_points=feet)
    cycles = gait_cycles(events, rate_hz=rate, n_frames=T, kinematics_valid=kinematics_valid,
                         kinetics_valid=kinetics_valid, kinetics_reasons=kinetics_reasons)

    per = spatiotemporal_per_cycle(markers, events, cycles, rate_hz=rate, belt_speeds=belt_speeds) if len(missing) < 2 else \
        {k: {"L": [], "R": []} for k in list(SPATIOTEMPORAL) + ["cycle_start"]}
    params = _aggregate(per)
    if params["walking_speed"][""][2] == 0 and len(missing) < 2:
        v = trial_walking_speed(markers, rate_hz=rate, belt_speeds=belt_speeds)
        if np.isfinite(v):
            params["walking_speed"][""] = (v, float("nan"), 1)
            notes.append("no valid cycle: walking speed from the pelvis displacement over the whole trial")
    notes.extend(_cycle_notes(events, cycles, contacts))
    if not any(f"{s}MT2" in markers for s in SIDES):
        notes.append("no MT2 markers: foot progression angle from the MT1/MT5 fall-back" if
                     any(toe_marker(markers, s) is not None for s in SIDES) else
                     "no toe markers: no foot progression angle and no toe-off detection")
    return GaitAnalysis(events=tuple(events), cycles=cycles, parameters=params,
                        disagreements=tuple(disagreements), notes=tuple(dict.fromkeys(notes)), per_cycle=per)


def format_gait_table(gait: GaitAnalysis) -> str:
    """Plain-text table of the spatio-temporal parameters: parameter, unit, left and right mean ± SD (clinical units).

    Values are converted with :data:`PARAMETERS` (angles to deg); a missing value prints
    "-", a missing SD (single stride) prints the mean alone. The pooled walking speed (both
    sides, or the whole trial) and the notes follow the table.
    """
    def fmt(mean, sd, n, k, digits):
        if n == 0 or not np.isfinite(mean):
            return "-"
        m = f"{mean * k:.{digits}f}"
        return f"{m} ± {sd * k:.{digits}f}" if np.isfinite(sd) else m

    rows = [("Parameter", "Unit", "Left", "Right", "n (L/R)")]
    for name, (label, _, unit, k) in PARAMETERS.items():
        stats = gait.parameters.get(name)
        if stats is None:
            continue
        digits = {"m/s": 2, "m": 3, "s": 3, "%": 1, "deg": 1, "steps/min": 1, "mm": 1}.get(unit, 2)
        L, R = stats.get("L", (np.nan, np.nan, 0)), stats.get("R", (np.nan, np.nan, 0))
        rows.append((label, unit, fmt(*L, k, digits), fmt(*R, k, digits), f"{L[2]}/{R[2]}"))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    lines = ["  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    ws = gait.parameters.get("walking_speed", {}).get("", (np.nan, np.nan, 0))
    if ws[2] and np.isfinite(ws[0]):
        lines.append(f"Walking speed, both sides: {fmt(*ws, 1.0, 2)} m/s (n = {ws[2]})")
    if gait.notes:
        lines.append("")
        lines.extend(f"note: {n}" for n in gait.notes)
    return "\n".join(lines)


def print_gait_table(gait: GaitAnalysis) -> str:
    """The table :func:`format_gait_table` makes (the name the ``gaittool events`` command calls)."""
    return format_gait_table(gait)
