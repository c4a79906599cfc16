"""Write a synthetic session: C3D trials, ``session.toml`` and a ground-truth file per trial.

Trials (markers 100 Hz, analogs 1000 Hz, canonical lab frame Z up, X forward, Y left):
``static`` (all markers, medial and trunk included), ``hip_right``/``hip_left`` (the star arc
of manual §3.2), ``knee_right``/``knee_left`` (five 0-90 deg flexions, §3.3), overground
``walkNN`` trials over a walkway of three plates (a right-foot plate, a left-foot plate and a
long plate that both feet hit in one double support) or one 60 s ``treadmill`` trial on a
dual-belt instrumented treadmill (one type-4 plate per belt, belt speed channels).

Each ``TRIAL.truth.npz`` holds, at the marker rate (float32 except ``time``): ``time``, ``q``,
``qd``, ``qdd``, ``tau`` (N·m; NaN where no dynamics is simulated), ``joint_centre_names`` /
``joint_centres`` (T, J, 3), ``segment_quat`` (T, 9, 4) (w, x, y, z; :func:`quat_to_matrix`)
and ``segment_o`` (T, 9, 3) segment poses, ``marker_names`` (the true markers are
``marker_positions(model, q)``), ``grf_force`` / ``grf_cop`` (T, 2, 3)
and ``grf_free_moment`` (T, 2) per foot (right, left), ``contact`` (T, 2), ``toe_angle`` (T, 2)
the simulator's toe dorsiflexion (rad; ``toes.py``, not a model DOF), ``plate_force`` /
``plate_cop`` (T, P, 3) the noise-free load of each force plate, the true events
(``event_time``, ``event_side``, ``event_label``) and spatio-temporal parameters
(``st_*`` scalars), plus ``meta`` (JSON text). Written byte-deterministically.
"""
from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from gaittool._version import __version__
from gaittool.errors import InputError
from gaittool.io.atomic import atomic_write_bytes, atomic_write_text
from gaittool.io.trial import Event, ForcePlate, Trial
from gaittool.kinematics.angles import clinical_to_q
from gaittool.model.fk import forward_kinematics, joint_centres, marker_positions
from gaittool.dofs import DOF, SEGMENT_NAMES
from gaittool.simulate import effects as fx
from gaittool.simulate.gait import make_pattern
from gaittool.simulate.loads import split_loads, true_joint_forces, whole_body_wrench
from gaittool.simulate.motion import Stride, _e0, _smootherstep, build_stride
from gaittool.simulate.spectral import spectral_derivative
from gaittool.simulate.subject import Subject, make_subject, offset_markers

MARKER_RATE = 100.0
ANALOG_RATE = 1000.0
JOINT_CENTRES = ("S1L5", "T10T11", "RHJC", "LHJC", "RKJC", "LKJC", "RAJC", "LAJC", "RSTJ", "LSTJ")


#: stride-to-stride variability (healthy young adults at their own speed: stride length and stride
#: time CV 1.5-3 %; Beauchet et al. 2009, Gerontology 55:702-706; Hausdorff et al. 1996, J Appl Physiol
#: 80:1448-1457): each stride is one of a few strides solved at these fractional changes of the stride
#: length at the same speed (so of the stride time as well), drawn at random (``tile``) ...
STRIDE_LENGTH_STEPS = (-0.035, 0.0, 0.035)
#: ... and its time varied further by a clock of this CV (``stride_clock``), which varies the speed
STRIDE_TIME_CV = 0.012
#: phase window of the join between consecutive strides: the right foot in single support (left toe off
#: at 0.10, left heel strike at 0.50), flat until heel off at 0.33 and then on its forefoot pivot, which
#: the variants put within 0.2 mm of each other; centred at 0.28, where the variants' centres of mass
#: coincide (a longer stride has it 0.9 mm further back per 1 % of the cycle), so the join adds
#: no net displacement of the body: a window [0.13, 0.32] centred 5 mm off put 20-30 % BW spikes
#: into the loading response's braking force
BLEND_WINDOW = (0.13, 0.43)


@dataclass(frozen=True)
class SessionSpec:
    """What to simulate.

    Attributes
    ----------
    preset : str (``normal``, ``crouch``, ``stiff_knee``, ``equinus``)
    seed : int
    speed, cadence : float or None (m/s, steps/min; None: the preset's defaults)
    asymmetry : float (left sagittal excursions reduced by this fraction)
    treadmill : bool (a treadmill trial instead of overground walks)
    n_walks : int (overground trials)
    walk_duration : float, s;  treadmill_duration : float, s
    functional : bool (hip star-arc and knee flexion trials)
    height, mass : float, m and kg;  sex : str
    effects : fx.Effects
    length_steps : tuple of float (stride-length variants, ``STRIDE_LENGTH_STEPS``; odd count, 0 in the middle)
    """

    preset: str = "normal"
    seed: int = 0
    speed: float | None = None
    cadence: float | None = None
    asymmetry: float = 0.0
    treadmill: bool = False
    n_walks: int = 2
    walk_duration: float = 4.0
    treadmill_duration: float = 60.0
    functional: bool = True
    height: float = 1.75
    mass: float = 72.0
    sex: str = "male"
    effects: fx.Effects = fx.Effects()
    length_steps: tuple = STRIDE_LENGTH_STEPS


# ------------------------------------------------------------------------------------ truth files
def save_npz(path: Path, arrays: dict) -> None:
    """Write an .npz whose bytes depend only on the arrays (fixed zip timestamps, sorted names)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            b = io.BytesIO()
            np.lib.format.write_array(b, np.asarray(arrays[name]), allow_pickle=False)
            zf.writestr(info, b.getvalue())
    atomic_write_bytes(path, buf.getvalue())


def true_joint_centres(truth_npz_or_session: str | Path, trial: str = "static") -> dict[str, np.ndarray]:
    """True joint centres (3,) in the lab frame, m, of a simulated trial (median over its frames).

    Parameters
    ----------
    truth_npz_or_session : a ``TRIAL.truth.npz`` file or a session folder
    trial : the trial's name when a session folder is given (default the static trial)
    """
    p = Path(truth_npz_or_session)
    if p.is_dir():
        p = p / f"{trial}.truth.npz"
    if not p.exists():
        raise InputError(p, "does not exist", "give a simulated session folder or a .truth.npz file")
    with np.load(p, allow_pickle=False) as z:
        names = [str(n) for n in z["joint_centre_names"]]
        jc = z["joint_centres"]
    return {n: np.median(jc[:, i], axis=0) for i, n in enumerate(names)}


# -------------------------------------------------------------------------------------- trials
def _standing_q(subject: Subject, n: int) -> np.ndarray:
    """Upright standing: 8 deg anterior pelvic tilt, thighs and shanks vertical, feet flat on z = 0."""
    ang = {"PelvicTilt": np.full(n, 8.0), "TrunkTilt": np.full(n, -8.0),
           "RHipFlex": np.full(n, 8.0), "LHipFlex": np.full(n, 8.0),
           "RAnkleFlex": np.zeros(n), "LAnkleFlex": np.zeros(n)}
    q = clinical_to_q(ang)
    P = forward_kinematics(subject.model, q[:1])
    sole_z = (P.o[0, 7] + P.R[0, 7] @ subject.sole["R"]["heel"])[2]
    q[:, 2] = -sole_z
    return q


def _profile(u: np.ndarray) -> np.ndarray:
    """Out-and-back: 0 -> 1 -> 0 smoothly over u in [0, 1]."""
    return 0.5 - 0.5 * np.cos(2 * np.pi * np.clip(u, 0, 1))


def functional_q(subject: Subject, kind: str, side: str, t: np.ndarray) -> np.ndarray:
    """q (T, 21) of a functional trial: ``kind`` "hip" (star arc) or "knee" (5 flexions)."""
    n = len(t)
    q = _standing_q(subject, n)
    ang = {}
    if kind == "hip":
        # manual §3.2: flexion; flexion + abduction; abduction; extension + abduction; circumduction
        seq = [(45.0, 0.0), (30.0, 25.0), (0.0, 35.0), (-20.0, 25.0)]
        flex = np.zeros(n)
        abd = np.zeros(n)
        d = 2.5
        for k, (f, a) in enumerate(seq):
            pr = _profile((t - 1.0 - k * d) / d)
            flex += f * pr
            abd += a * pr
        u = np.clip((t - 1.0 - 4 * d) / 4.0, 0, 1)
        flex += 30.0 * np.sin(2 * np.pi * u)
        abd += 15.0 * (1 - np.cos(2 * np.pi * u))
        ang[f"{side}HipFlex"] = 8.0 + flex
        ang[f"{side}HipAbAd"] = -abd
        ang[f"{side}KneeFlex"] = np.full(n, 15.0)
    else:
        u = np.clip((t - 1.0) / 12.0, 0, 1)
        ang[f"{side}HipFlex"] = np.full(n, 25.0)
        ang[f"{side}KneeFlex"] = 2.0 + 88.0 * 0.5 * (1 - np.cos(2 * np.pi * 5 * u))
    qa = clinical_to_q(ang)
    for name in ang:
        q[:, DOF[name]] = qa[:, DOF[name]]
    return q


def stride_variants(subject: Subject, pattern, steps=STRIDE_LENGTH_STEPS, *, rate: float = ANALOG_RATE) -> list[Stride]:
    """Strides of the pattern solved at stride lengths (1 + e) L for e in ``steps``: the same speed, the
    cadence divided by 1 + e (``build_stride`` on a grid of ``rate`` Hz; e = 0 is the pattern itself)."""
    out = []
    for e in steps:
        p = pattern if e == 0 else make_pattern(pattern.name, speed=pattern.speed, cadence=pattern.cadence / (1.0 + e),
                                                asymmetry=pattern.asymmetry, step_width=pattern.step_width)
        out.append(build_stride(subject, p, rate=rate))
    return out


def stride_clock(n_strides: int, T: float, rng: np.random.Generator, *, cv: float = STRIDE_TIME_CV):
    """Time of the gait phase phi (strides, 0 = a right contact) over n_strides periodic strides.

    t(phi) = T phi + delta(phi), delta the periodic cubic spline through delta_j = a (u_j - u_0)
    at phi = j, u_j ~ N(0, 1) (so t(0) = 0): stride j lasts T + delta_{j+1} - delta_j, with standard deviation
    a sqrt(2) = cv T, so a = cv T / sqrt(2); the strides total exactly n_strides T (and a treadmill
    walker drifts by no more than a few centimetres). Returns the spline t(phi).
    """
    u = rng.standard_normal(n_strides)
    d = cv * T / np.sqrt(2.0) * (u - u[0])
    delta = CubicSpline(np.arange(n_strides + 1.0), np.append(d, d[0]), bc_type="periodic")
    return lambda phi: T * np.asarray(phi, float) + delta(np.mod(phi, n_strides))


def _resample(a: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Per-grid values a (N, ...) of a periodic stride at phase fractions u, linearly (NaN-aware)."""
    N = a.shape[0]
    f = u * N
    lo = np.floor(f).astype(int) % N
    hi = (lo + 1) % N
    w = (f - np.floor(f)).reshape((-1,) + (1,) * (a.ndim - 1))
    A, B = a[lo], a[hi]
    A, B = np.where(np.isfinite(A), A, B), np.where(np.isfinite(B), B, A)
    return (1 - w) * A + w * B


def _on_phase(stride: Stride, u: np.ndarray) -> dict:
    """The stride at phase fractions u (M,): q (PelvisX with its progression L u), share, designed
    COP (x relative to the right footprint), designed fore-aft forces and toe angles."""
    N, v = stride.N, stride.speed
    trend = np.outer(np.arange(N) / stride.rate, _e0(v))
    spline = CubicSpline(np.arange(N + 1.0), np.vstack([stride.q - trend, stride.q[:1] - trend[:1]]),
                         bc_type="periodic")
    q = spline(u * N)
    q[:, 0] += v * stride.T * u
    x_r = stride.footprint["R"]["heel"][0]
    q[:, 0] -= x_r
    cop = _resample(stride.cop_design, u)
    cop[:, :, 0] -= x_r
    return {"q": q, "share": _resample(stride.share, u), "cop_design": cop,
            "fore_aft_design": _resample(stride.fore_aft_design, u), "toe": _resample(stride.toe, u)}


def tile(strides: list[Stride], subject: Subject, *, t0: float, duration: float, treadmill: bool,
         rng: np.random.Generator, draws: np.random.Generator, cv: float = STRIDE_TIME_CV) -> dict:
    """Strides drawn at random from ``strides`` (solved at the same speed, different stride lengths:
    :func:`stride_variants`) laid end to end over [t0, t0 + duration) at the grid (analog) rate, on a
    clock that varies each stride's time further (:func:`stride_clock`).

    Stride j of variant a_j starts with the right heel on its footprint x_j (x_{j+1} = x_j + L_{a_j})
    and, as functions of the phase phi, Q(phi) = (1 - w) Q_{a_{j-1}} + w Q_{a_j}, each variant placed
    with its right footprint at x_j, w a C2 smootherstep over ``BLEND_WINDOW`` of the stride, where
    the right foot is flat on that footprint in both (single support); then q(t) = Q(phi(t)) on the
    clock dt/dphi = (1 - w) T_{a_{j-1}} + w T_{a_j} (each variant's speed L / T kept through the join)
    plus the random part of :func:`stride_clock` (from ``rng``; the variants are drawn from ``draws``,
    so that the measurement effects that use ``rng`` afterwards do not depend on the draws).
    The motion is periodic over its strides (plus the progression), so its ground reactions and
    true joint forces are computed again from it (``loads.py``, spectral derivatives over the
    whole span): they stay exactly those of the motion. Returns q, qd, qdd, tau (Ta, 21), force /
    cop (Ta, 2, 3), free_moment (Ta, 2), stance (Ta, 2), contact id (Ta, 2) (global index of the
    stance: right 2j, left 2j+1), toe (Ta, 2) toe dorsiflexion (rad, ``toes.py``), heel_x
    {side: (K,)} the footprints' heel x of each stride, events [(time, side, label)] and tabs (Ta,) s.
    """
    nominal = strides[len(strides) // 2]
    N, rate, v, to = nominal.N, nominal.rate, nominal.speed, nominal.toe_off
    K = int(np.ceil((t0 + duration) / min(s.T for s in strides))) + 1
    pick = draws.integers(len(strides), size=K)
    L = np.array([strides[a].speed * strides[a].T for a in pick])
    x_r = nominal.footprint["R"]["heel"][0] + np.concatenate([[0.0], np.cumsum(L)])
    step = np.array([s.footprint["L"]["heel"][0] - s.footprint["R"]["heel"][0] for s in strides])
    u = np.arange(N) / N
    on = [_on_phase(s, u) for s in strides]
    w = _smootherstep((u - BLEND_WINDOW[0]) / (BLEND_WINDOW[1] - BLEND_WINDOW[0]))
    L_mean = float(L.mean())
    keys = ("q", "share", "cop_design", "fore_aft_design", "toe")
    comp = {k: np.empty((K * N,) + on[0][k].shape[1:]) for k in keys}
    for j in range(K):
        rows = slice(j * N, (j + 1) * N)
        drift = x_r[j] - L_mean * (j + u)             # world x minus the mean progression
        for k in keys:
            A, B = on[pick[j - 1]][k].copy(), on[pick[j]][k].copy()
            if k == "q":
                A[:, 0] += drift
                B[:, 0] += drift
            elif k == "cop_design":
                A[:, :, 0] += drift[:, None]
                B[:, :, 0] += drift[:, None]
            ww = w.reshape((-1,) + (1,) * (A.ndim - 1))
            comp[k][rows] = np.where(ww <= 0, A, np.where(ww >= 1, B, (1 - ww) * A + ww * B))
    # the clock: dt/dphi = (1 - w) T_prev + w T_this, blended as the motion is (so each variant keeps
    # its speed L / T through the join), plus the random part of stride_clock
    T_of = np.array([strides[a].T for a in pick])
    dt = ((1 - w)[None] * T_of[np.arange(K) - 1, None] + w[None] * T_of[:, None]).ravel() / N
    period = float(T_of.sum())
    grid = np.arange(K * N + 1) / N
    t_base = CubicSpline(grid, np.concatenate([[0.0], np.cumsum(dt)]))
    jitter = stride_clock(K, float(T_of.mean()), rng, cv=cv)

    def clock(p):
        return t_base(p) + jitter(p) - T_of.mean() * np.asarray(p, float)
    n_all = int(round(period * rate))
    t_all = np.arange(n_all) / rate
    phi = np.interp(t_all, clock(grid), grid)
    for _ in range(2):      # Newton on t(phi) = t (the linear interpolation leaves kinks at the grid points)
        phi -= (clock(phi) - t_all) / ((clock(phi + 1e-6) - clock(phi - 1e-6)) / 2e-6)
    phi = np.clip(phi, 0.0, np.nextafter(K, 0))
    Q = CubicSpline(np.arange(K * N + 1.0), np.vstack([comp["q"], comp["q"][:1]]), bc_type="periodic")
    q = Q(phi * N)
    q[:, 0] += L_mean * phi
    wrench = whole_body_wrench(subject.model, q, period=period, speed=v)
    j = np.floor(phi)

    def along(a):
        return _resample(a, phi / K)
    share = along(comp["share"])
    share[share < 1e-12] = 0.0
    cop_design = along(comp["cop_design"])
    cop_design[:, :, 0] += (L_mean * phi)[:, None]
    loads = split_loads(wrench, share, cop_design, along(comp["fore_aft_design"]))
    tau = true_joint_forces(subject.model, q, wrench, loads)
    moving = q - np.outer(t_all, _e0(v))
    qd = spectral_derivative(moving, period=period) + _e0(v)
    qdd = spectral_derivative(moving, period=period, order=2)
    if treadmill:
        q = moving
        qd[:, 0] -= v
    cut = slice(int(round(t0 * rate)), int(round(t0 * rate)) + int(round(duration * rate)))
    stance = np.stack([np.mod(phi, 1.0) < to, np.mod(phi - 0.5, 1.0) < to], 1)
    cid = np.stack([2 * j, 2 * np.floor(phi - 0.5) + 1], 1).astype(int)
    events = []
    for jj in range(K):
        for side, base in (("R", 0.0), ("L", 0.5)):
            for label, off in (("Foot Strike", 0.0), ("Foot Off", to)):
                te = float(clock(jj + base + off)) - t0
                if 0.0 <= te < duration:
                    events.append((round(te, 6), side, label))
    events.sort()
    cop = loads["cop"].copy()
    if treadmill:
        cop[:, :, 0] -= (v * t_all)[:, None]
    return {"q": q[cut], "qd": qd[cut], "qdd": qdd[cut], "tau": tau[cut], "force": loads["force"][cut],
            "cop": cop[cut], "free_moment": loads["free_moment"][cut], "stance": stance[cut], "contact": cid[cut],
            "toe": along(comp["toe"])[cut], "events": events, "tabs": t_all[cut] - t0,
            "heel_x": {"R": x_r[:K], "L": x_r[:K] + step[pick]}}


def _corners(cx: float, cy: float, length: float, width: float) -> np.ndarray:
    """C3D-order corners of a floor plate with plate x = lab X, y = lab -Y, z down."""
    a, b = 0.5 * length, 0.5 * width
    return np.array([[cx + a, cy - b, 0.0], [cx - a, cy - b, 0.0], [cx - a, cy + b, 0.0], [cx + a, cy + b, 0.0]])


def plate_channels(corners: np.ndarray, origin: np.ndarray, force: np.ndarray, cop: np.ndarray,
                   free_moment: np.ndarray) -> np.ndarray:
    """Type-2 channels (Ta, 6) [N, N·m] of a plate loaded by forces (Ta, k, 3) at COPs (Ta, k, 3).

    The inverse of the plate equations (as ``gaittool.dynamics.forceplates.plate_wrench`` applies them):
    lab moment about the surface centre c, M_c = sum (p - c) x F + T e_z; in plate axes A
    (columns x, y, z; z down), F_p = A^T F, M_p = A^T M_c; the channels are the moment about
    the transducer origin o (plate frame, z <= 0), M_o = M_p - F_p x o.
    """
    from gaittool.io.plates import plate_axes

    A = plate_axes(corners)
    c = corners.mean(0)
    F = np.nansum(force, 1)
    lever = np.nan_to_num(cop - c)
    M = np.cross(lever, force).sum(1)
    M[:, 2] += np.nansum(free_moment, 1)
    Fp, Mp = F @ A, M @ A
    o = np.asarray(origin, float).copy()
    if o[2] > 0:
        o = -o
    Mo = Mp - np.cross(Fp, o)
    return np.concatenate([Fp, Mo], 1)


TREADMILL_CAL = np.array([
    [500.0, 2.0, -1.5, 0.0, 0.0, 0.0],
    [-1.0, 500.0, 2.5, 0.0, 0.0, 0.0],
    [3.0, -2.0, 1000.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.5, 400.0, 1.0, 0.0],
    [0.0, 0.0, -0.5, -1.0, 400.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 200.0]])
"""Calibration matrix (N/V and N·m/V, with cross-talk) of the simulated treadmill plates (type 4)."""


def _write_trial(out: Path, name: str, trial_markers: dict, *, subject: Subject, plates=(), events=(),
                 belt=None, truth: dict, meta: str = "{}") -> None:
    from gaittool.io.c3d import write_c3d

    T = next(iter(trial_markers.values())).shape[0]
    tr = Trial(markers=trial_markers, rate=MARKER_RATE, analog_rate=ANALOG_RATE if plates or belt is not None else 0.0,
               force_plates=tuple(plates), events=tuple(Event(l, s, float(t), "simulated") for t, s, l in events),
               belt_speeds={} if belt is None else {"left": np.full(T, belt), "right": np.full(T, belt)},
               subject=subject.subject_dict, source=str(out / f"{name}.c3d"))
    write_c3d(out / f"{name}.c3d", tr)
    arrays = {k: v for k, v in truth.items() if not k.startswith("_")}
    arrays["meta"] = np.array(meta)
    save_npz(out / f"{name}.truth.npz", arrays)


def _measure(subject: Subject, model_w, q: np.ndarray, q_static: np.ndarray, eff: fx.Effects,
             rng: np.random.Generator, sta_gains: dict, *, static: bool) -> dict:
    """Written marker trajectories (m) from q through the measurement effects."""
    P = forward_kinematics(model_w, q)
    X = marker_positions(model_w, P)
    names = model_w.marker_names
    markers = {nm: X[:, i] for i, nm in enumerate(names)}
    if eff.soft_tissue and not static:
        R_seg = {nm: P.R[:, model_w.marker_segment[i]] for i, nm in enumerate(names)}
        markers = fx.apply_soft_tissue(markers, q, q_static, R_seg, sta_gains)
    if eff.noise:
        markers = fx.add_noise(markers, rng, sd=eff.noise_sd)
    if eff.remove_medial and not static:
        markers = {k: v for k, v in markers.items() if k not in fx.MEDIAL}
    if eff.gaps and not static:
        markers = fx.add_gaps(markers, rng)
    return markers


def _kinematic_truth(subject: Subject, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> dict:
    P = forward_kinematics(subject.model, q)
    jc = joint_centres(subject.model, P)
    X = marker_positions(subject.model, P)
    f4 = np.float32
    return {"q": q.astype(f4), "qd": qd.astype(f4), "qdd": qdd.astype(f4),
            "joint_centre_names": np.array(JOINT_CENTRES),
            "joint_centres": np.stack([jc[k] for k in JOINT_CENTRES], 1).astype(f4),
            "segment_quat": matrix_to_quat(P.R).astype(f4), "segment_o": P.o.astype(f4),
            "segment_names": np.array(SEGMENT_NAMES), "marker_names": np.array(subject.model.marker_names),
            "time": np.arange(len(q)) / MARKER_RATE, "_markers_true": X}


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) (w, x, y, z), w >= 0, of rotation matrices (..., 3, 3) (Shepperd 1978)."""
    from scipy.spatial.transform import Rotation

    shp = R.shape[:-2]
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], 1)
    wxyz *= np.where(wxyz[:, :1] < 0, -1.0, 1.0)
    return wxyz.reshape(shp + (4,))


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) (w, x, y, z)."""
    from scipy.spatial.transform import Rotation

    qv = np.asarray(quat, float)
    shp = qv.shape[:-1]
    xyzw = np.concatenate([qv.reshape(-1, 4)[:, 1:], qv.reshape(-1, 4)[:, :1]], 1)
    return Rotation.from_quat(xyzw).as_matrix().reshape(shp + (3, 3))


def spatiotemporal(events: list, heel: dict, *, time: np.ndarray, belt_speed: float = 0.0) -> dict:
    """True spatio-temporal parameters from events and the true heel (HEE) markers (manual §6).

    Step length: the heel's forward distance between consecutive contralateral contacts plus the
    belt's travel in between; stride = two steps; step width: lateral heel distance at them.
    ``st_stride_time_cv`` and ``st_stride_length_cv``: SD / mean (ddof 1) over the strides of both
    sides (a stride's length: the heel's travel between consecutive contacts of one foot, plus the belt's).
    """
    hs = [(t, s) for t, s, l in events if l == "Foot Strike"]
    to = {s: [t for t, ss, l in events if l == "Foot Off" and ss == s] for s in "RL"}
    def at(side, t):
        return np.array([np.interp(t, time, heel[side][:, k]) for k in range(3)])
    steps, widths, step_t = [], [], []
    for (t1, s1), (t2, s2) in zip(hs[:-1], hs[1:]):
        if s1 == s2:
            continue
        a, b = at(s1, t1), at(s2, t2)
        steps.append(b[0] - a[0] + belt_speed * (t2 - t1))
        widths.append(abs(b[1] - a[1]))
        step_t.append(t2 - t1)
    strides, lengths = [], []
    for s in "RL":
        on = [t for t, ss in hs if ss == s]
        for t1, t2 in zip(on[:-1], on[1:]):
            strides.append(t2 - t1)
            lengths.append(at(s, t2)[0] - at(s, t1)[0] + belt_speed * (t2 - t1))
    stance = []
    for t, s in hs:
        later = [x for x in to[s] if x > t]
        if later:
            stance.append(later[0] - t)
    stride_t = float(np.mean(strides)) if strides else np.nan
    step_len = float(np.mean(steps)) if steps else np.nan
    return {"st_walking_speed": 2 * step_len / stride_t if strides else np.nan, "st_stride_time": stride_t,
            "st_step_time": float(np.mean(step_t)) if step_t else np.nan, "st_step_length": step_len,
            "st_stride_length": 2 * step_len, "st_step_width": float(np.mean(widths)) if widths else np.nan,
            "st_stance_time": float(np.mean(stance)) if stance else np.nan,
            "st_swing_time": stride_t - float(np.mean(stance)) if stance else np.nan,
            "st_stance_percent": 100 * float(np.mean(stance)) / stride_t if stance else np.nan,
            "st_cadence": 120.0 / stride_t if strides else np.nan,
            "st_stride_time_cv": float(np.std(strides, ddof=1) / np.mean(strides)) if len(strides) > 1 else np.nan,
            "st_stride_length_cv": float(np.std(lengths, ddof=1) / np.mean(lengths)) if len(lengths) > 1 else np.nan}


def _walk_truth(subject: Subject, tl: dict, ratio: int, *, belt: float) -> dict:
    sel = slice(None, None, ratio)
    truth = _kinematic_truth(subject, tl["q"][sel], tl["qd"][sel], tl["qdd"][sel])
    f4 = np.float32
    truth.update({"tau": tl["tau"][sel].astype(f4), "grf_force": tl["force"][sel].astype(f4),
                  "grf_cop": tl["cop"][sel].astype(f4), "grf_free_moment": tl["free_moment"][sel].astype(f4),
                  "contact": tl["stance"][sel], "toe_angle": tl["toe"][sel].astype(f4)})
    ev = tl["events"]
    truth["event_time"] = np.array([e[0] for e in ev], float)
    truth["event_side"] = np.array([e[1] for e in ev])
    truth["event_label"] = np.array([e[2] for e in ev])
    names = list(subject.model.marker_names)
    heel = {s: truth["_markers_true"][:, names.index(f"{s}HEE")] for s in "RL"}
    truth.update(spatiotemporal(ev, heel, time=truth["time"], belt_speed=belt))
    return truth


def _overground_plates(tl: dict, subject: Subject, rng, eff: fx.Effects) -> list[ForcePlate]:
    """Three walkway plates: right foot clean, left foot clean, a long plate hit by both feet."""
    hs = [(t, s) for t, s, l in tl["events"] if l == "Foot Strike" and t >= 0.5]
    if len(hs) < 4:
        raise InputError("--duration", "is too short for three force-plate contacts",
                         "simulate overground trials of at least 3.5 s")
    Lf = subject.foot_length
    boxes = []
    for t, s in hs[:4]:
        m = int(np.ceil(t * ANALOG_RATE - 1e-9))          # the first sample of the contact
        i_side = 0 if s == "R" else 1
        c = tl["contact"][m, i_side]
        heel = tl["heel_x"][s][c // 2]
        boxes.append((heel - 0.25 * Lf, heel + 0.95 * Lf, s, c))
    specs = [((boxes[0][0] + boxes[0][1]) / 2, 0.464, 0.508, [boxes[0]], "FP1"),
             ((boxes[1][0] + boxes[1][1]) / 2, 0.464, 0.508, [boxes[1]], "FP2")]
    lo, hi = boxes[2][0], boxes[3][1]
    specs.append(((lo + hi) / 2, max(0.9, hi - lo + 0.1), 0.6, [boxes[2], boxes[3]], "FP3"))
    plates, pf, pc = [], [], []
    origin = np.array([0.0, 0.0, -0.040])
    for cx, length, width, members, name in specs:
        corners = _corners(cx, 0.0, length, width)
        k = len(members)
        force = np.zeros((len(tl["q"]), k, 3))
        cop = np.zeros((len(tl["q"]), k, 3))
        Tz = np.zeros((len(tl["q"]), k))
        for i, (_, _, s, c) in enumerate(members):
            i_side = 0 if s == "R" else 1
            on = tl["contact"][:, i_side] == c
            on &= tl["stance"][:, i_side]
            force[on, i] = tl["force"][on, i_side]
            cop[on, i] = np.nan_to_num(tl["cop"][on, i_side])
            Tz[on, i] = tl["free_moment"][on, i_side]
        ch = plate_channels(corners, origin, force, cop, Tz)
        pf.append(force.sum(1))
        pc.append(_combined_cop(force, cop))
        ch = fx.plate_noise(ch, rng, noise=eff.plate_noise, offset=eff.plate_offset)
        unloaded = not np.any(np.abs(force[:10 * int(ANALOG_RATE / MARKER_RATE)]).sum(-1) > 0)
        plates.append(ForcePlate(type=2, corners=corners, origin=origin, channels=ch, analog_rate=ANALOG_RATE,
                                 zero=(1, 10) if unloaded else (0, 0), units=("N", "N", "N", "Nm", "Nm", "Nm"),
                                 name=name))
    return plates, {"plate_force": np.stack(pf, 1), "plate_cop": np.stack(pc, 1)}


def _combined_cop(force: np.ndarray, cop: np.ndarray) -> np.ndarray:
    """COP (Ta, 3) of several loads (Ta, k, 3) at floor-level COPs: sum p_i Fz_i / sum Fz_i (NaN < 20 N)."""
    fz = force[:, :, 2]
    tot = fz.sum(1)
    p = (np.nan_to_num(cop) * fz[:, :, None]).sum(1) / np.where(tot > 0, tot, 1.0)[:, None]
    p[tot < 20.0] = np.nan
    return p


def _treadmill_plates(tl: dict, rng, eff: fx.Effects) -> list[ForcePlate]:
    """One type-4 plate per belt (right belt y < 0, left belt y > 0), 1.75 m x 0.25 m."""
    cx = float(np.nanmean(tl["cop"][:, :, 0]))
    plates, pf, pc = [], [], []
    origin = np.array([0.0, 0.0, -0.030])
    inv = np.linalg.inv(TREADMILL_CAL)
    for i, (side, cy, name) in enumerate((("R", -0.1325, "FP1"), ("L", 0.1325, "FP2"))):
        corners = _corners(cx, cy, 1.75, 0.25)
        on = tl["stance"][:, i]
        force = np.where(on[:, None], tl["force"][:, i], 0.0)[:, None]
        cop = np.nan_to_num(tl["cop"][:, i])[:, None]
        Tz = np.where(on, tl["free_moment"][:, i], 0.0)[:, None]
        w = plate_channels(corners, origin, force, cop, Tz)
        pf.append(force[:, 0])
        pc.append(_combined_cop(force, cop))
        w = fx.plate_noise(w, rng, noise=eff.plate_noise, offset=eff.plate_offset)
        plates.append(ForcePlate(type=4, corners=corners, origin=origin, channels=w @ inv.T,
                                 analog_rate=ANALOG_RATE, cal_matrix=TREADMILL_CAL.copy(),
                                 units=("V",) * 6, name=name))
    return plates, {"plate_force": np.stack(pf, 1), "plate_cop": np.stack(pc, 1)}


def simulate_session(outdir: str | Path, spec: SessionSpec = SessionSpec()) -> dict:
    """Write a synthetic session folder (module docstring) and return a summary dict."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    eff = spec.effects
    subject = make_subject(height=spec.height, mass=spec.mass, sex=spec.sex)
    pattern = make_pattern(spec.preset, speed=spec.speed, cadence=spec.cadence, asymmetry=spec.asymmetry)
    strides = stride_variants(subject, pattern, spec.length_steps)
    stride = strides[len(strides) // 2]
    base_rng = np.random.default_rng(spec.seed)
    model_w = offset_markers(subject, base_rng, sd=eff.placement_sd) if eff.placement else subject.model
    segs = [SEGMENT_NAMES[s] for s in model_w.marker_segment]
    sta = fx.soft_tissue_gains(model_w.marker_names, segs, base_rng, mm_per_rad=eff.sta_mm_per_rad)
    ratio = int(ANALOG_RATE / MARKER_RATE)
    trials: dict[str, str] = {}
    q_static = _standing_q(subject, 1)[0]

    def rng_for(k):
        return np.random.default_rng([spec.seed, k])

    meta = json.dumps({"generator": f"gaittool {__version__}", "preset": spec.preset, "seed": spec.seed,
                       "speed": stride.speed, "stride_time": stride.T, "toe_off": stride.toe_off,
                       "treadmill": spec.treadmill, "stride_length_steps": list(spec.length_steps), "effects": spec.effects.as_dict(),
                       "subject": subject.subject_dict, "hip_scale": stride.info["hip_scale"]}, sort_keys=True)

    # static
    n = int(2.0 * MARKER_RATE)
    q = _standing_q(subject, n)
    truth = _kinematic_truth(subject, q, np.zeros_like(q), np.zeros_like(q))
    truth["tau"] = np.full(q.shape, np.nan, np.float32)
    _write_trial(out, "static", _measure(subject, model_w, q, q_static, eff, rng_for(0), sta, static=True),
                 subject=subject, truth=truth, meta=meta)
    trials["static"] = "static.c3d"
    k = 1
    if spec.functional:
        for kind, dur in (("hip", 16.0), ("knee", 13.5)):
            for side, word in (("R", "right"), ("L", "left")):
                t = np.arange(int(dur * MARKER_RATE)) / MARKER_RATE
                q = functional_q(subject, kind, side, t)
                qd = np.gradient(q, t, axis=0)
                truth = _kinematic_truth(subject, q, qd, np.gradient(qd, t, axis=0))
                truth["tau"] = np.full(q.shape, np.nan, np.float32)
                name = f"{kind}_{word}"
                _write_trial(out, name, _measure(subject, model_w, q, q_static, eff, rng_for(k), sta, static=False),
                             subject=subject, truth=truth, meta=meta)
                trials[f"functional_{kind}_{word}"] = f"{name}.c3d"
                k += 1
    walks = []
    if spec.treadmill:
        rng = rng_for(k)
        tl = tile(strides, subject, t0=0.0, duration=spec.treadmill_duration, treadmill=True, rng=rng,
                  draws=np.random.default_rng([spec.seed, k, 1]))
        markers = _measure(subject, model_w, tl["q"][::ratio], q_static, eff, rng, sta, static=False)
        plates, ptruth = _treadmill_plates(tl, rng, eff)
        truth = _walk_truth(subject, tl, ratio, belt=stride.speed)
        truth.update({k: v[::ratio].astype(np.float32) for k, v in ptruth.items()})
        _write_trial(out, "treadmill", markers, subject=subject, plates=plates, events=tl["events"],
                     belt=stride.speed, truth=truth, meta=meta)
        walks.append("treadmill.c3d")
    else:
        for w in range(spec.n_walks):
            t0 = 0.5 * stride.T + w * 0.37 * stride.T
            rng = rng_for(k + w)
            tl = tile(strides, subject, t0=t0, duration=spec.walk_duration, treadmill=False, rng=rng,
                      draws=np.random.default_rng([spec.seed, k + w, 1]))
            markers = _measure(subject, model_w, tl["q"][::ratio], q_static, eff, rng, sta, static=False)
            plates, ptruth = _overground_plates(tl, subject, rng, eff)
            name = f"walk{w + 1:02d}"
            truth = _walk_truth(subject, tl, ratio, belt=0.0)
            truth.update({k: v[::ratio].astype(np.float32) for k, v in ptruth.items()})
            _write_trial(out, name, markers, subject=subject, plates=plates, events=tl["events"], truth=truth, meta=meta)
            walks.append(f"{name}.c3d")
    _write_toml(out, subject, trials, walks, spec, stride)
    return {"folder": str(out), "trials": list(trials.values()) + walks, "stride_time": stride.T,
            "speed": stride.speed, "preset": spec.preset, "stride_info": stride.info}


def _write_toml(out: Path, subject: Subject, trials: dict, walks: list, spec: SessionSpec, stride: Stride) -> None:
    s = subject.subject_dict
    lines = [f"# Synthetic session written by gaittool {__version__} (gaittool simulate).",
             f"# preset = {spec.preset}, seed = {spec.seed}, speed = {stride.speed:.3f} m/s, "
             f"stride time = {stride.T:.3f} s, treadmill = {str(spec.treadmill).lower()}",
             "# effects: " + ", ".join(f"{k}={v}" for k, v in spec.effects.as_dict().items()),
             "# Ground truth of every trial: TRIAL.truth.npz (see docs/simulate.md).", "",
             "[subject]", f'name = "{s["name"]}"', f"mass = {s['mass']:.3f}", f"height = {s['height']:.4f}",
             f'sex = "{s["sex"]}"', f"marker_diameter = {s['marker_diameter']:.4f}"]
    for key in ("left_knee_width", "right_knee_width", "left_ankle_width", "right_ankle_width"):
        lines.append(f"{key} = {s[key]:.4f}")
    lines += ["", "[trials]"]
    for key, val in trials.items():
        lines.append(f'{key} = "{val}"')
    lines.append("walking = [" + ", ".join(f'"{w}"' for w in walks) + "]")
    if spec.treadmill:
        lines += ["", "[treadmill]", "enabled = true"]
    atomic_write_text(out / "session.toml", "\n".join(lines) + "\n")
