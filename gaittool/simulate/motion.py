"""One periodic stride of foot-contact-consistent, dynamically plausible walking on a fine grid.

The gait pattern (``gait.py``) gives every joint angle; then (s: stance fraction):

1. **Speed.** The sagittal hip excursion is scaled until the pattern's natural stride (the
   leading heel and the trailing forefoot both on their footprints at each initial contact)
   equals speed x stride time.
2. **Stance feet planted.** Each stance foot follows a designed pose: fixed footprint
   (position, yaw), rolling about a heel pivot (the pattern's orientation blended on SO(3)
   to level by s = S_FOOT_FLAT), level, then about the forefoot pivot from s = S_HEEL_OFF,
   turning back to the pattern's orientation over HEEL_RISE of stance (its foot without the
   subtalar's roll and pitch, turned to the heading the subtalar gives: ``_rigid_foot_orientation``;
   ``forefoot`` contact: forefoot pivot only). The six leg DOFs are solved exactly for that pose (Newton
   on a finite-difference Jacobian of the model's forward kinematics), joining the pattern's
   own foot path over the first and last 10 % of stance; the corrections are fitted smoothly
   (``spectral.smooth_fit``: stance frames weighted, swing frames pulled towards no correction,
   harmonics above ``CORRECTION_CORNER`` damped) and the solve is repeated with the corrected
   path as the pattern (a fixed point), which leaves a few millimetres of foot motion in stance.
3. **Pelvis.** Lateral sway towards the stance foot; a first height that keeps the binding
   stance knee at its pattern flexion (at least 6 deg). Each swing heel is brought onto its
   footprint's lateral position at contact by a hip ab/adduction offset faded over the swing
   and the following stance (no sideways slide of the landing heel).
4. **Swing clearance.** Knee (and half as much hip) flexion is added over the swing with a
   sin^2 window until the heel and forefoot pivots clear the floor by ``CLEARANCE`` mid-swing
   (stiff knee: hip hiking and hip flexion instead, on the final pelvis path). Last of all, knee
   flexion with half as much hip extension (stiff knee: ankle dorsiflexion) is added around foot
   off where a rigid point of the sole
   is below the floor between foot off and early swing (``clear_lift_off``), and the toes
   (``toes.py``, a kinematic toe segment hinged at the forefoot pivot line) lie on the floor from
   heel off to foot off and come back over the early swing.
5. **Centre of mass.** The designed ground reaction of each foot over its stance (Winter 1991
   means, ``gait.foot_grf``, delayed in late stance: :func:`late_stance_delay`) sums to a total
   force F_d; the whole-body centre of mass must then follow c'' = F_d / M + g, integrated
   spectrally (harmonics >= 1). The pelvis X and Z
   translations are corrected by the centre-of-mass error and the stance feet re-planted, a
   fixed point; the mean height is set so that the stance knees keep their pattern flexion
   on average over s = 0.2-0.85. The ground reaction that results is exactly that of the
   motion (``loads.py``), and close to the design: one braking-to-propulsion change at ~30 %
   of the cycle, a double-humped vertical force.
6. **Balance.** The trunk's tilt and lateral flexion are iterated so that the centre of
   pressure of the whole-body Newton-Euler wrench (``loads.py``) follows a designed
   heel-to-toe path: harmonic k of the error e gets dth_k = e_k / G(w_k) with the linear
   response G(w) = (m_t d / M)(1 + z_t w^2 / g) + I_t w^2 / (M g) of an upper body of mass
   m_t (inverted pendulum, Kajita et al. 2003, plus its pitch inertia). Steps 5 and 6
   alternate (``COM_ROUNDS``), and 5 comes last. The stride mean of the centre-of-pressure
   error (the body ahead of or behind its feet) is removed by :func:`build_stride` with a
   hip flexion offset.
7. **Feet.** The vertical load passes from the trailing to the landing foot in double support
   by the designed vertical forces' shares; the fore-aft force of each foot follows its design
   (the leading foot brakes while the trailing one propels) through an internal pair of forces
   along the line joining the two centres of pressure (``loads.split_loads``).
8. **Fitted design.** The stance constants below and three small corrections, sine series over the
   stance (the designed centre of pressure's forward shift ``COP_SHIFT``, each foot's fore-aft force
   ``FORE_AFT_SHIFT``, the load moved to the landing foot in double support ``SHARE_SHIFT``), were
   fitted by ``tools/fit_stance_design.py`` (Levenberg-Marquardt) so that the normal stride's sagittal
   angles, moments and powers, filtered as the report filters them, lie inside Schwartz et al. 2008's
   mean +- 1 SD with room to spare and its 14 features inside normal adult ranges
   (``normal_ranges.py``). Every preset uses them.

Everything is periodic over the stride (overground: plus the constant progression v t), so
derivatives are spectral: d/dt <-> i w_k on the grid's FFT (exact for the trigonometric
interpolant). Treadmill walking is the same stride seen from a frame moving at the belt speed
(Galilean: identical accelerations and loads).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gaittool.errors import SolveError
from gaittool.model.fk import forward_kinematics
from gaittool.dofs import DOF, SEGMENT
from gaittool.simulate.loads import centre_of_mass, split_loads, true_joint_forces, whole_body_wrench
from gaittool.simulate.gait import GaitPattern, foot_grf, make_pattern, sine_series
from gaittool.simulate.spectral import lowpass, smooth_fit, spectral_derivative
from gaittool.simulate.subject import Subject
from gaittool.simulate.toes import toe_angles, toe_geometry

G = 9.81
LEG_DOFS = {s: [DOF[f"{s}HipFlex"], DOF[f"{s}HipAbAd"], DOF[f"{s}HipRot"], DOF[f"{s}KneeFlex"],
                DOF[f"{s}AnkleFlex"], DOF[f"{s}AnklePron"]] for s in "RL"}
FOOT_SEG = {"R": SEGMENT["RFoot"], "L": SEGMENT["LFoot"]}
HS_PHASE = {"R": 0.0, "L": 0.5}
#: harmonics kept in the pelvis translation (stride frequency ~0.9 Hz: up to ~3.6 Hz)
PELVIS_HARMONICS = 4
#: minimum height of the swing foot's heel and forefoot pivots in mid-swing, m
CLEARANCE = 0.008
#: least height of the sole's rigid points (the hinge line is on the floor at foot off) (``toes.toe_geometry``) from foot off to the swing fraction
#: LIFT_WINDOW[1] (``_Builder.clear_lift_off``), m, and the swing fractions over which its window falls
LIFT_CLEARANCE, LIFT_WINDOW = 0.0, (0.15, 0.4)
#: harmonics of the trunk's balance corrections
BALANCE_HARMONICS = 12
#: harmonics of the pelvis corrections that make the centre of mass follow its designed path
COM_HARMONICS = 20
#: rounds of (centre of mass, balance), and centre-of-mass passes per round
COM_ROUNDS, COM_PASSES = 3, 2
#: factor on the designed vertical excursion of the centre of mass (fitted by ``tools/fit_stance_design.py``)
VERTICAL_GAIN = 1.0573
#: stance-leg corrections: harmonics kept, the harmonic above which they are damped as k^-4, and the
#: weight of the swing frames (where the correction is pulled to zero) relative to the stance frames
#: (``spectral.smooth_fit``: a hard cut-off rang at the cut-off, 5-6 Hz ripple in the joint moments)
CORRECTION_HARMONICS, CORRECTION_CORNER, SWING_WEIGHT = 12, 3.0, 0.2
#: fitted by ``tools/fit_stance_design.py`` (module docstring, step 8): S_FOOT_FLAT, S_HEEL_OFF, HEEL_RISE,
#: SHARE_POWER, COP_END, COP_PROGRESSION, COP_SHIFT, FORE_AFT_SHIFT, SHARE_SHIFT, S_LANDING, VERTICAL_GAIN,
#: LATE_STANCE_DELAY and loads.TRAIL_BIAS
#: stance fractions: end of the heel rocker (foot flat) and heel off
S_FOOT_FLAT, S_HEEL_OFF = 0.25, 0.5249
#: stance fraction over which the foot turns from level to the pattern's orientation after heel off
#: (0.15 turned it within ~100 ms: a 7 Hz swing of the stance leg's angular momentum)
HEEL_RISE = 0.4205
#: vertical load shares w_s = f_s^p / sum f^p of the designed forces f (``_Builder.shares``)
SHARE_POWER = 1.3
#: the forefoot rocker's pivot on the sole, FOREFOOT_AT of the way from the metatarsal heads to the toe
#: tip (the rigid foot has no toe joint: a pivot under the metatarsal heads pushes the toes through
#: the floor in terminal stance, one at the toe tip lifts the metatarsal heads)
FOREFOOT, FOREFOOT_AT = "forefoot", 0.3
#: how far from the metatarsal heads towards the toe tip the designed centre of pressure ends
COP_END = 0.6
#: exponent p of the designed centre of pressure's early progression along the foot, u = 1 - (1 - s / 0.9)^p
#: (``_Builder.cop_path``)
COP_PROGRESSION = 1.547
#: the designed stance's fitted corrections (``tools/fit_stance_design.py``; module docstring, step 8): coefficients
#: c_k of sum_k c_k sin(k pi u) for the centre of pressure's forward shift (fraction of the heel-to-toe-tip
#: length, u the stance fraction), each foot's fore-aft force (body weights, u the stance fraction) and the load
#: share moved to the landing foot (u its stance fraction over the double support's)
COP_SHIFT = [-0.14519, 0.08144, 0.02746, 2e-05, 0.00318, -0.04112, 0.05646, 0.00764]
FORE_AFT_SHIFT = [0.06, -0.01459, -0.00147, 0.01594, -0.02344, 0.00455, -0.01514, -0.0122]
SHARE_SHIFT = [0.04374, 0.16753]
#: how far Winter's per-foot ground reaction is delayed in late stance (``late_stance_delay``; fitted)
LATE_STANCE_DELAY = 0.0574


def late_stance_delay(s: np.ndarray) -> np.ndarray:
    """The stance fraction of Winter's per-foot ground reaction (``gait.foot_grf``) used at stance fraction s:
    w(s) = s - A sin^2(pi (s - 0.4) / 0.6) over s in [0.4, 1], else s (A = LATE_STANCE_DELAY; monotone for
    A < 0.6 / pi). Winter's curve (his stance 63.6 % of the cycle) stretched over the 60 % stance has its second
    vertical peak at 44 % and its propulsive peak at 46 % of the cycle; Schwartz et al. 2008 (free speed, toe
    off at 59 %) at 46 % and 52 %, and the trailing foot unloading over the double support: the late stance
    is delayed, its end kept."""
    g = np.where((s > 0.4) & (s < 1.0), np.sin(np.pi * (s - 0.4) / 0.6) ** 2, 0.0)
    return s - LATE_STANCE_DELAY * g


def designed_foot_grf(s: np.ndarray, component: str) -> np.ndarray:
    """Designed ground reaction of one foot per body weight at stance fractions s: Winter's
    (``gait.foot_grf``) at the delayed stance fraction (:func:`late_stance_delay`)."""
    return foot_grf(late_stance_delay(s), component)


#: R0: foot frame of a level foot pointing along +X (X up, Y left, Z backwards)
R0 = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class Stride:
    """One stride (right initial contact at t = 0) on a grid of ``N = T * rate`` samples.

    Attributes
    ----------
    pattern : GaitPattern (with the hip scale used)
    rate : float, Hz;  T : float, s;  speed : float, m/s
    q, qd, qdd : (N, 21) overground (PelvisX includes speed * t)
    toe_off : float, fraction of the cycle
    stance : (N, 2) bool, right and left foot in contact
    share : (N, 2) load share of each foot (sum 1)
    force : (N, 2, 3) N, ground reaction force on each foot
    cop : (N, 2, 3) m, centre of pressure (NaN when the foot carries no load)
    free_moment : (N, 2) N·m, vertical free moment about the COP
    tau : (N, 21) true generalised forces (pelvis: Cartesian residual wrench, ~0)
    footprint : dict side -> {"heel": (3,), "yaw": float} for the stance starting in [0, T)
    cop_design : (N, 2, 3) designed COP path (NaN out of stance)
    fore_aft_design : (N, 2) N, designed fore-aft force of each foot (``loads.split_loads``)
    toe : (N, 2) rad, dorsiflexion of the right and left toes (``toes.py``; kinematic, massless)
    """

    pattern: GaitPattern
    rate: float
    T: float
    speed: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    toe_off: float
    stance: np.ndarray
    share: np.ndarray
    force: np.ndarray
    cop: np.ndarray
    free_moment: np.ndarray
    tau: np.ndarray
    footprint: dict
    cop_design: np.ndarray
    fore_aft_design: np.ndarray
    toe: np.ndarray
    info: dict

    @property
    def N(self) -> int:
        return self.q.shape[0]


def _smootherstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u * u)


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(np.shape(a) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


def _vee_log(R):
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3)."""
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    th = np.arccos(c)
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    f = np.where(th < 1e-6, 1.0 + th**2 / 6, th / np.where(th < 1e-6, 1.0, np.sin(th)))
    return v * f[..., None]


def _exp(v):
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) (Rodrigues)."""
    th = np.linalg.norm(v, axis=-1)[..., None, None]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    small = th < 1e-8
    a = np.where(small, 1.0, np.sin(th) / np.where(small, 1.0, th))
    b = np.where(small, 0.5, (1 - np.cos(th)) / np.where(small, 1.0, th) ** 2)
    return np.eye(3) + a * K + b * (K @ K)


def foot_pitch_yaw(Rf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pitch (toe up > 0) and yaw of feet from their rotations (..., 3, 3), rad."""
    fwd = -Rf[..., :, 2]
    return np.arctan2(fwd[..., 2], np.hypot(fwd[..., 0], fwd[..., 1])), np.arctan2(fwd[..., 1], fwd[..., 0])


class _Builder:
    """Working state of the stride solver (internal)."""

    def __init__(self, subject: Subject, pattern: GaitPattern, rate: float):
        self.subject, self.model, self.rate = subject, subject.model, rate
        self.N = int(round(pattern.stride_time * rate))
        self.T = self.N / rate
        self.phase = np.arange(self.N) / self.N
        self.t = self.phase * self.T
        self.pattern = pattern
        self.to = pattern.toe_off
        self.v = pattern.speed

    # -- timing -----------------------------------------------------------------------------
    def stance_fraction(self, side: str) -> np.ndarray:
        """(N,) fraction of the current stance (0 at contact), NaN in swing."""
        tau = (self.phase - HS_PHASE[side]) % 1.0
        return np.where(tau < self.to, tau / self.to, np.nan)

    def shares(self) -> np.ndarray:
        """(N, 2) vertical load shares of the right and left feet: w_s = f_s^p / sum f^p (p = SHARE_POWER),
        f the designed vertical force of each foot (Winter 1991, ``gait.foot_grf``): the landing foot
        takes the load over the double support as the trailing one gives it up; then the fitted shift
        d(u) = sum_k c_k sin(k pi u) (``SHARE_SHIFT``) moves load to the landing foot, u its stance
        fraction over the double support's (module docstring, step 8). ``loads.split_loads`` splits the
        motion's total ground reaction between the feet by these shares."""
        s_r, s_l = self.stance_fraction("R"), self.stance_fraction("L")
        f = np.stack([designed_foot_grf(s_r, "vertical"), designed_foot_grf(s_l, "vertical")], 1) ** SHARE_POWER
        w = f / f.sum(1, keepdims=True)
        # fitted shift (SHARE_SHIFT) of load to the landing foot over the double support, u = its stance
        # fraction / the double support's (its stance fraction at the other foot's toe off)
        both = np.isfinite(s_r) & np.isfinite(s_l)
        right_lands = both & (s_r < s_l)           # NaN compares False
        u = np.where(right_lands, s_r, s_l) / ((self.to - 0.5) / self.to)
        d = np.where(both, sine_series(u, SHARE_SHIFT), 0.0) * np.where(right_lands, 1.0, -1.0)
        return np.clip(w + np.stack([d, -d], 1), 0.0, 1.0)

    def designed_grf(self) -> tuple[np.ndarray, np.ndarray]:
        """Designed ground reaction per body weight: total (N, 3) and each foot's fore-aft force (N, 2).

        Each foot's fore-aft force is Winter's (``gait.foot_grf``) plus the fitted sum_k c_k sin(k pi s)
        (``FORE_AFT_SHIFT``). The vertical total is scaled to a stride mean of 1 (the centre of mass
        returns to its height) and the fore-aft total has its mean removed (constant mean speed)."""
        s = {side: self.stance_fraction(side) for side in "RL"}
        fz_foot = np.stack([designed_foot_grf(s[side], "vertical") for side in "RL"], 1)
        fz = fz_foot.sum(1)
        fx_foot = np.stack([designed_foot_grf(s[side], "fore_aft") + sine_series(s[side], FORE_AFT_SHIFT)
                            for side in "RL"], 1)
        fx_foot -= fx_foot.sum(1).mean() * fz_foot / fz.mean()
        total = np.stack([fx_foot.sum(1), np.zeros(self.N), fz / fz.mean()], 1)
        return total, fx_foot

    # -- pattern kinematics -----------------------------------------------------------------
    def pattern_q(self, pattern: GaitPattern) -> np.ndarray:
        return pattern.q(self.phase)

    def sole_world(self, P, side, key):
        Rf, of = P.R[:, FOOT_SEG[side]], P.o[:, FOOT_SEG[side]]
        sole = self.subject.sole[side]
        return of + Rf @ (_forefoot(sole) if key == FOREFOOT else sole[key])

    def lowest_point(self, q, side: str, points: np.ndarray) -> float:
        """Lowest height (m) of the foot's sole ``points`` (k, 3, foot frame) over the poses ``q``."""
        P = forward_kinematics(self.model, q)
        Rf, of = P.R[:, FOOT_SEG[side]], P.o[:, FOOT_SEG[side]]
        return float((of[:, None] + np.einsum("nij,kj->nki", Rf, points))[..., 2].min())

    def raise_until_clear(self, q, rows, side: str, points, clearance: float, *, aim: float, iterations: int,
                          max_step_deg: float, gain: float, lift) -> float:
        """Call ``lift(step)`` (it changes ``q`` in place; step in rad) until the lowest of ``points`` over
        the frames ``rows`` reaches ``clearance`` (m) or stops rising; step = min(max_step_deg,
        gain (aim - lowest)) deg. Returns the summed step (rad)."""
        total, last = 0.0, -np.inf
        for _ in range(iterations):
            low = self.lowest_point(q[rows], side, points)
            if low >= clearance or low <= last:
                break
            last = low
            step = np.radians(min(max_step_deg, gain * (aim - low)))
            total += step
            lift(step)
        return total

    def flat_offset(self, side, yaw):
        """World vector heel pivot -> forefoot pivot of a level foot with this yaw."""
        sole = self.subject.sole[side]
        return (_rz(yaw) @ R0) @ (_forefoot(sole) - sole["heel"])

    def natural_stride(self, pattern: GaitPattern) -> tuple[float, dict]:
        """Stride length (m) that the pattern implies, and the footprints' relative x.

        At each initial contact the leading foot's pivot (heel, or forefoot for toe walking)
        and the trailing forefoot pivot are both on their footprints, so the footprints are
        separated by the pattern's pivot distance at that instant (the nearly straight
        leading leg could not reach further; the flexed trailing leg absorbs the rest).
        """
        q = self.pattern_q(pattern)
        P = forward_kinematics(self.model, q)
        N = self.N
        lead = "heel" if pattern.contact == "heel" else FOREFOOT
        rel = {(s, k): self.sole_world(P, s, k) for s in "RL" for k in ("heel", FOREFOOT)}
        i1, i2 = 0, N // 2     # at each initial contact (the leading leg is nearly straight)
        yaw = {}
        for side in "RL":
            i_mid = int(round((HS_PHASE[side] + 0.4 * self.to) * N)) % N
            yaw[side] = float(foot_pitch_yaw(P.R[i_mid, FOOT_SEG[side]])[1])
        d = {s: self.flat_offset(s, yaw[s]) for s in "RL"}
        lead_off = {s: (np.zeros(3) if lead == "heel" else d[s]) for s in "RL"}
        # heel_L = heel_R + d_R + (r_L,lead - r_R,mt)(t2) - lead_off_L
        step_rl = d["R"][0] + rel[("L", lead)][i2, 0] - rel[("R", FOREFOOT)][i2, 0] - lead_off["L"][0]
        step_lr = d["L"][0] + rel[("R", lead)][i1, 0] - rel[("L", FOREFOOT)][i1, 0] - lead_off["R"][0]
        return float(step_rl + step_lr), {"step_rl": float(step_rl), "yaw": yaw, "P": P, "rel": rel}

    # -- designed stance foot pose and COP --------------------------------------------------
    def foot_targets(self, side, fp, s, contact, R_pat):
        """World rotation (n, 3, 3) and origin (n, 3) of the stance foot at stance fractions s.

        Orientation: the pattern's foot orientation R_pat in the rocker phases, level with the
        footprint's yaw in foot flat, blended on SO(3): R = R_flat exp(alpha log(R_flat^T R_pat)),
        alpha = 1 - smootherstep(s / s_ff) before mid-stance and smootherstep((s - s_ho) / HEEL_RISE)
        after it (``forefoot`` contact: alpha = 1, the heel never comes down). Position: the
        rocker pivot (heel, then forefoot) stays on its footprint point.
        """
        sole = self.subject.sole[side]
        Rflat = _rz(fp["yaw"]) @ R0
        if contact == "heel":
            alpha = np.where(s < 0.35, 1 - _smootherstep(s / S_FOOT_FLAT), _smootherstep((s - S_HEEL_OFF) / HEEL_RISE))
        else:
            alpha = np.ones_like(s)
        rel = _vee_log(np.einsum("ji,njk->nik", Rflat, R_pat))
        R = Rflat @ _exp(alpha[:, None] * rel)
        heel_w = fp["heel"]
        mt_w = heel_w + Rflat @ (_forefoot(sole) - sole["heel"])
        use_heel = (s < 0.35) if contact == "heel" else np.zeros_like(s, bool)
        pivot_w = np.where(use_heel[:, None], heel_w, mt_w)
        pivot_l = np.where(use_heel[:, None], sole["heel"], _forefoot(sole))
        o = pivot_w - np.einsum("nij,nj->ni", R, pivot_l)
        return R, o

    def cop_path(self, side, fp, s, contact):
        """Designed centre of pressure (n, 3) on the floor under the stance foot.

        Heel contact: from the heel pivot forward along the sole,
        f(u) = (smootherstep(u) + u) / 2 with u = 1 - (1 - s / 0.9)^COP_PROGRESSION (leaving the heel
        at contact: a centre of pressure held at the heel in loading gave a -0.6 N·m/kg dorsiflexor
        moment, normal -0.1 to -0.2), to COP_END of the way from the metatarsal heads to the toe tip
        (e.g. Winter 2009 ch. 5). Forefoot contact: from the forefoot pivot, smootherstep. Then moved
        forward by the fitted L sum_k c_k sin(k pi s) (``COP_SHIFT``, L the heel-to-toe-tip length).
        Lateral in mid-stance, medial under the first rays at push-off."""
        sole = self.subject.sole[side]
        sgn = 1.0 if side == "R" else -1.0
        W = np.ptp(sole["outline"][:, 1])
        z_end = sole["mt"][2] + COP_END * (sole["toe"][2] - sole["mt"][2])
        if contact == "heel":
            u = 1 - (1 - np.clip(s / 0.9, 0, 1)) ** COP_PROGRESSION
            z = sole["heel"][2] + (z_end - sole["heel"][2]) * (0.5 * _smootherstep(u) + 0.5 * u)
        else:
            z = sole["mt"][2] + (z_end - sole["mt"][2]) * _smootherstep(s)
        # lateral (-sgn Y) in mid-stance, medial under the first rays at push-off
        z = z - (sole["heel"][2] - sole["toe"][2]) * sine_series(s, COP_SHIFT)
        y = -sgn * 0.08 * W * np.sin(np.pi * np.clip(s, 0, 1)) + sgn * 0.10 * W * _smootherstep((s - 0.6) / 0.4)
        local = np.stack([np.full_like(s, sole["sole_x"]), y, z], -1)
        Rflat = _rz(fp["yaw"]) @ R0
        p = fp["heel"] + (local - sole["heel"]) @ Rflat.T
        p[:, 2] = 0.0
        return p

    # -- solver pieces ----------------------------------------------------------------------
    def land_laterally(self, q, footprint):
        """Hip ab/adduction offsets that bring each swing heel onto its footprint's lateral position
        at contact, so the heel does not slide sideways as it lands: d = e_y / (d y_heel / d q_abad)
        (finite difference), faded in over the swing and out over the stance,
        w = smootherstep((tau - t_o) / (1 - t_o)) in swing, 1 - smootherstep(tau / t_o) in stance
        (tau the time since this side's contact, t_o the toe off, fractions of the cycle)."""
        q = q.copy()
        for side in "RL":
            i = int(round(HS_PHASE[side] * self.N)) % self.N
            dof = DOF[f"{side}HipAbAd"]
            pair = np.repeat(q[i:i + 1], 2, 0)
            pair[1, dof] += 1e-4
            y = self.sole_world(forward_kinematics(self.model, pair), side, "heel")[:, 1]
            delta = (footprint[side]["heel"][1] - y[0]) / ((y[1] - y[0]) / 1e-4)
            tau = (self.phase - HS_PHASE[side]) % 1.0
            w = np.where(tau >= self.to, _smootherstep((tau - self.to) / (1 - self.to)), 1 - _smootherstep(tau / self.to))
            q[:, dof] += delta * w
        return q

    def clear_swing(self, q):
        """Swing clearance: where the sole's heel or forefoot pivot comes closer to the floor
        than CLEARANCE in mid-swing (sin^2(pi u) > 1/4, u the swing fraction), add knee flexion (and
        half as much hip flexion, keeping the foot's fore-aft path) over the swing with a sin^2 window;
        with ``pattern.swing_clearance == "hip_hike"`` (stiff knee) half of it as pelvic obliquity
        raising the swing side, and as much hip flexion, instead, checked over sin^2 > 1/2 (the early
        swing, where hip flexion lowers a foot still behind the body, is left to ``clear_lift_off``).
        Returns q and the added peak (knee) angle per side (deg)."""
        q = q.copy()
        boost = {}
        for side in "RL":
            sole = self.subject.sole[side]
            points = np.stack([sole["heel"], _forefoot(sole)])
            swing = ~np.isfinite(self.stance_fraction(side))
            u = np.clip(((self.phase - HS_PHASE[side] - self.to) % 1.0) / (1.0 - self.to), 0, 1)
            window = np.where(swing, np.sin(np.pi * u) ** 2, 0.0)
            hike = self.pattern.swing_clearance == "hip_hike"
            mid = window > (0.5 if hike else 0.25)      # hip hiking: early swing is clear_lift_off's
            def lift(step, side=side, window=window, hike=hike):
                if hike:
                    q[:, DOF["PelvicObl"]] += (-1.0 if side == "R" else 1.0) * 0.5 * step * window
                else:
                    q[:, DOF[f"{side}KneeFlex"]] += step * window
                q[:, DOF[f"{side}HipFlex"]] -= 0.5 * step * window

            total = self.raise_until_clear(q, mid, side, points, CLEARANCE, aim=CLEARANCE, iterations=6,
                                           max_step_deg=10.0, gain=600.0, lift=lift)
            boost[side] = float(np.degrees(total))
        return q, boost

    def clear_lift_off(self, q):
        """Lift-off clearance: where a rigid point of the sole (heel and metatarsal-head corners, the toe
        hinge line; ``toes.toe_geometry``) is below LIFT_CLEARANCE between foot off and a swing fraction of
        LIFT_WINDOW[1], add knee flexion (and half as much hip extension, which lifts a foot behind the
        body) with a window that rises over the last S_LANDING of stance (where the stance foot joins
        the pattern's own path, which may already be below the floor) and falls over
        LIFT_WINDOW; a stiff knee (``pattern.swing_clearance == "hip_hike"``) gets ankle dorsiflexion
        instead, so that its knee stays stiff. Returns q and the added angle per side (deg; 0 for the
        normal stride)."""
        q = q.copy()
        boost = {}
        for side in "RL":
            points = toe_geometry(self.subject.sole[side], FOREFOOT_AT)["rigid"]
            s = self.stance_fraction(side)
            u = ((self.phase - HS_PHASE[side] - self.to) % 1.0) / (1.0 - self.to)
            a, b = LIFT_WINDOW
            window = np.where(np.isfinite(s), _smootherstep((np.nan_to_num(s) - 1 + S_LANDING) / S_LANDING),
                              1 - _smootherstep((u - a) / (b - a)))
            check = ~np.isfinite(s) & (u <= b)
            def lift(step, side=side, window=window):
                if self.pattern.swing_clearance == "hip_hike":
                    q[:, DOF[f"{side}AnkleFlex"]] -= step * window
                else:
                    q[:, DOF[f"{side}KneeFlex"]] += step * window
                    q[:, DOF[f"{side}HipFlex"]] -= 0.5 * step * window

            total = self.raise_until_clear(q, check, side, points, LIFT_CLEARANCE, aim=LIFT_CLEARANCE + 0.001,
                                           iterations=10, max_step_deg=8.0, gain=500.0, lift=lift)
            boost[side] = float(np.degrees(total))
        return q, boost

    def follow_com(self, q, com_design, targets, s_frac, q_pat):
        """Pelvis X and Z moved so the whole-body centre of mass follows v t + com_design (harmonics >= 1).

        Fixed point: each pass shifts the pelvis by the centre-of-mass error (``COM_HARMONICS``
        harmonics) and re-plants the stance feet, which moves the legs' share of the mass back a
        little; ``COM_PASSES`` passes. The mean height is raised or lowered by the leg-length
        change that brings the stance knees' flexion over s = 0.2-0.85 to the pattern's on average:
        dL = L(k_solved) - L(k_pattern), L(k) = sqrt(L1^2 + L2^2 + 2 L1 L2 cos k).
        """
        g = self.subject.geometry
        for _ in range(COM_PASSES):
            rel = centre_of_mass(self.model, q) - np.outer(self.t, [self.v, 0.0, 0.0])
            d = com_design - (rel - rel.mean(0))
            lift = []
            for side in "RL":
                mid = (s_frac[side] > 0.2) & (s_frac[side] < 0.85)
                L1, L2 = g.thigh_length[side], g.shank_length[side]
                k_now, k_pat = q[mid, DOF[f"{side}KneeFlex"]], q_pat[mid, DOF[f"{side}KneeFlex"]]
                leg = lambda k: np.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * np.cos(k))
                lift.append(np.mean(leg(k_pat) - leg(k_now)))
            q = q.copy()
            q[:, 0] += lowpass(d[:, 0], COM_HARMONICS)
            q[:, 2] += lowpass(d[:, 2], COM_HARMONICS) + float(np.mean(lift))
            q = self.plant(q, targets, s_frac, 1)
        return q

    def balance(self, q, corr, cop_target, iterations):
        """Trunk tilt and lateral flexion corrections (N, 2), rad, that put the whole-body centre of
        pressure on ``cop_target`` (harmonics 1..BALANCE_HARMONICS; module docstring).

        Harmonic k of the error e gets dth_k = e_k / G(w_k), G(w) = (m_t d / M)(1 + z_t w^2 / g)
        + I_t w^2 / (M g) (upper body of mass m_t, centre of mass d above S1/L5 and z_t above the
        floor, pitch inertia I_t; body mass M); an iterate that does not lower the worst error is
        not taken. Returns q, the corrections and the worst remaining error (m).
        """
        trunk = [DOF["TrunkTilt"], DOF["TrunkFlex"]]
        base = q[:, trunk] - corr
        model = self.model
        wrench = whole_body_wrench(model, q, period=self.T, speed=self.v)
        err = cop_target[:, :2] - wrench["cop"][:, :2]
        worst = float(np.max(np.abs(err)))
        th, ab = SEGMENT["Thorax"], SEGMENT["Abdomen"]
        M_body = float(model.mass.sum())
        m_t = float(model.mass[th] + 0.5 * model.mass[ab])
        I_t = float(model.inertia[th, 1, 1] + model.inertia[ab, 1, 1])
        for _ in range(iterations):
            P = wrench["poses"]
            d = float(np.mean(wrench["c"][:, th, 2] - P.o[:, ab, 2]))
            z_t = float(np.mean(wrench["c"][:, th, 2]))
            E = np.fft.rfft(err, axis=0)
            w = 2 * np.pi * np.arange(E.shape[0]) / self.T
            gain = (m_t * d / M_body) * (1 + z_t * w**2 / G) + I_t * w**2 / (M_body * G)
            dth = E / gain[:, None]
            dth[0] = 0.0
            dth[BALANCE_HARMONICS + 1:] = 0.0
            step = np.fft.irfft(dth, n=self.N, axis=0)
            c_try = np.clip(corr + 0.8 * step * [1.0, -1.0], -np.radians(12), np.radians(12))
            q_try = q.copy()
            q_try[:, trunk] = base + c_try
            w_try = whole_body_wrench(model, q_try, period=self.T, speed=self.v)
            e_try = cop_target[:, :2] - w_try["cop"][:, :2]
            if not np.max(np.abs(e_try)) < worst:
                break
            q, corr, wrench, err, worst = q_try, c_try, w_try, e_try, float(np.max(np.abs(e_try)))
        return q, corr, worst

    def pelvis_height(self, q, q_pat, R_pelvis, targets, *, min_knee_deg: float = 6.0, harmonics: int = 30):
        """Pelvis height (N,) that keeps each stance knee at its pattern flexion (at least min_knee).

        For a leg with hip centre h (pelvis frame) and target ankle centre A, the hip-ankle
        distance at knee flexion k is L(k) = sqrt(L1^2 + L2^2 + 2 L1 L2 cos k); the height
        follows from |p + R_pelvis h - A| = L(k). With two stance legs the lower (binding)
        height is used (smooth minimum), then the path is kept to ``harmonics`` harmonics.
        """
        g = self.subject.geometry
        big = 10.0
        zs = np.full((self.N, 2), big)
        for i, side in enumerate("RL"):
            idx, _, _, A = targets[side]
            L1, L2 = g.thigh_length[side], g.shank_length[side]
            k = q_pat[idx, DOF[f"{side}KneeFlex"]]
            m = np.radians(min_knee_deg)
            k = m + np.log1p(np.exp(40 * (k - m))) / 40      # smooth max(k, min_knee)
            Leff = np.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * np.cos(k))
            h = np.einsum("nij,j->ni", R_pelvis[idx], g.hip[side])
            dxy = q[idx, :2] + h[:, :2] - A[:, :2]
            dz = np.sqrt(np.maximum(Leff**2 - (dxy**2).sum(1), 1e-6))
            zs[idx, i] = A[:, 2] + dz - h[:, 2]
        kk = 400.0
        zmin = zs.min(1, keepdims=True)
        z = zmin[:, 0] - np.log(np.exp(-kk * (zs - zmin)).sum(1)) / kk
        return lowpass(z, harmonics)

    def ik_stance(self, q, side, R_t, o_t, idx):
        """Solve the 6 leg DOFs at frames idx for the foot pose (R_t, o_t); returns q updated.

        A target whose ankle centre is beyond 99.8 % of the leg's reach from the hip centre is
        pulled towards the hip along that line (the foot then slides there instead of failing).
        """
        q = q.copy()
        g = self.subject.geometry
        Lmax = 0.998 * (g.thigh_length[side] + g.shank_length[side])
        hip = forward_kinematics(self.model, q[idx]).o[:, SEGMENT[f"{side}Femur"]]
        ankle = o_t + R_t[:, :, 0] * g.stj_offset[side]
        d = ankle - hip
        r = np.linalg.norm(d, axis=1)
        over = np.maximum(r - Lmax, 0.0)
        o_t = o_t - d / r[:, None] * over[:, None]
        dofs = LEG_DOFS[side]
        seg = FOOT_SEG[side]
        h = 1e-6
        qs = q[idx]
        for _ in range(12):
            base = forward_kinematics(self.model, qs)
            e = np.concatenate([o_t - base.o[:, seg], _vee_log(R_t @ np.swapaxes(base.R[:, seg], 1, 2))], -1)
            if np.max(np.abs(e)) < 1e-11:
                break
            stack = np.repeat(qs[None], 6, 0)
            for j, d in enumerate(dofs):
                stack[j, :, d] += h
            P = forward_kinematics(self.model, stack.reshape(-1, qs.shape[1]))
            Ro = P.R[:, seg].reshape(6, -1, 3, 3)
            oo = P.o[:, seg].reshape(6, -1, 3)
            J = np.empty((len(idx), 6, 6))
            for j in range(6):
                J[:, :3, j] = (oo[j] - base.o[:, seg]) / h
                J[:, 3:, j] = _vee_log(Ro[j] @ np.swapaxes(base.R[:, seg], 1, 2)) / h
            lam = 1e-9
            JT = np.swapaxes(J, 1, 2)
            dq = np.linalg.solve(JT @ J + lam * np.eye(6), np.einsum("nij,nj->ni", JT, e)[..., None])[..., 0]
            qs[:, dofs] += np.clip(dq, -0.3, 0.3)
        else:
            raise SolveError(None, f"the simulated {side} stance leg could not reach its footprint "
                             f"(residual {np.max(np.abs(e)) * 1000:.2f} mm)",
                             "use a speed and cadence closer to the preset's defaults")
        q[idx] = qs
        return q

    def plant(self, q, targets, s_frac, passes: int) -> np.ndarray:
        """Stance feet on their designed poses: fixed-point passes of exact IK, band-limited.

        Each pass solves the stance legs (joining the current path at touch-down and lift-off
        with the ``_landing`` weights), then fits the correction smoothly (``smooth_fit`` with
        CORRECTION_HARMONICS, CORRECTION_CORNER, SWING_WEIGHT); the corrected path becomes the next
        pass's pattern, so the blends vanish.
        """
        legs = LEG_DOFS["R"] + LEG_DOFS["L"]
        for _ in range(passes):
            q_pat = q.copy()
            P_pat = forward_kinematics(self.model, q_pat)
            for side in "RL":
                idx, R_t, o_t, _ = targets[side]
                lam = _landing(s_frac[side][idx])
                o_tt = o_t + lam[:, None] * (P_pat.o[idx, FOOT_SEG[side]] - o_t)
                rel = _vee_log(np.einsum("nji,njk->nik", R_t, P_pat.R[idx, FOOT_SEG[side]]))
                q = self.ik_stance(q, side, R_t @ _exp(lam[:, None] * rel), o_tt, idx)
            for side in "RL":
                dofs = LEG_DOFS[side]
                w = np.where(np.isfinite(s_frac[side]), 1.0, SWING_WEIGHT)
                q[:, dofs] = q_pat[:, dofs] + smooth_fit(q[:, dofs] - q_pat[:, dofs], w, harmonics=CORRECTION_HARMONICS,
                                                         corner=CORRECTION_CORNER)
        return q


def build_stride(subject: Subject, pattern: GaitPattern, *, rate: float = 1000.0, **options) -> Stride:
    """Solve one periodic stride of the pattern for the subject (module docstring).

    Up to four passes: each adds a hip flexion offset (feet further forward under the body)
    that removes the stride's mean centre-of-pressure error of the previous pass (a constant
    offset between the body and its feet, which the trunk cannot remove); a pass whose stance
    legs cannot reach their footprints takes half the step. ``options`` go to
    :func:`_build_stride_once`.

    Returns
    -------
    Stride
    """
    key = (subject.height, subject.mass, subject.sex, subject.marker_diameter, repr(pattern), rate,
           tuple(sorted(options.items())))
    if key in _CACHE:
        return _CACHE[key]
    g = subject.geometry
    leg = g.thigh_length["R"] + g.shank_length["R"]
    best = _build_stride_once(subject, pattern, rate=rate, **options)
    for _ in range(3):
        err = _mean_cop_error(best)
        if abs(err) < 0.003:
            break
        step = float(np.degrees(-err / leg))
        for frac in (1.0, 0.5, 0.25):
            try:
                trial = _build_stride_once(subject, replace(best.pattern, hip_offset=best.pattern.hip_offset + frac * step),
                                           rate=rate, **options)
            except SolveError:
                continue
            if abs(_mean_cop_error(trial)) < abs(err):
                best = trial
                break
        else:
            break
    best.info["hip_offset_deg"] = best.pattern.hip_offset
    best.info["mean_cop_error_m"] = _mean_cop_error(best)
    _CACHE[key] = best
    return best


#: strides already solved in this process (the solver is deterministic; Stride is never mutated)
_CACHE: dict = {}


def _mean_cop_error(st: Stride) -> float:
    """Stride mean of (designed - dynamic) whole-body COP along X, m."""
    cop_d = np.nansum(st.cop_design * st.share[:, :, None], 1)
    total = np.nansum(st.cop * st.force[:, :, 2:3], 1) / st.force[:, :, 2].sum(1)[:, None]
    return float(np.mean(cop_d[:, 0] - total[:, 0]))


def _footprints_and_targets(b: _Builder, nat: dict, s_frac: dict, stance: np.ndarray, P0) -> tuple:
    """Footprints, designed centres of pressure (N, 2, 3) and stance-foot pose targets of the stride.

    The right heel pivot lies under its pattern position at contact and the left one a natural
    step on (``_Builder.natural_stride``), at +-step_width/2 about the progression line; targets
    maps side -> (stance frames, foot rotations, foot origins, ankle centres).
    """
    pattern, subject, N, T, v = b.pattern, b.subject, b.N, b.T, b.v
    x0 = float(nat["rel"][("R", "heel")][0, 0])
    if pattern.contact != "heel":
        x0 = float(nat["rel"][("R", FOREFOOT)][0, 0] - b.flat_offset("R", nat["yaw"]["R"])[0])
    x_heel = {"R": x0, "L": x0 + nat["step_rl"]}
    # lateral: footprints at +-step_width/2 about the progression line
    footprint = {side: {"heel": np.array([x_heel[side], (-0.5 if side == "R" else 0.5) * pattern.step_width, 0.0]),
                        "yaw": nat["yaw"][side], "t_hs": HS_PHASE[side] * T} for side in "RL"}

    def fp_now(side, idx):
        """Footprint heel position for stance frames idx (shifted by a stride for earlier contacts)."""
        fp = footprint[side]
        started = b.t[idx] - s_frac[side][idx] * b.to * T
        k = np.round((started - fp["t_hs"]) / T)
        return fp["heel"][None] + np.outer(k * v * T, [1.0, 0, 0])

    # designed centre of pressure under each stance foot (heel -> forefoot -> toes)
    cop_d = np.full((N, 2, 3), np.nan)
    for i, side in enumerate("RL"):
        idx = np.flatnonzero(stance[:, i])
        heels = fp_now(side, idx)
        for shift in np.unique(heels[:, 0]):
            sel = heels[:, 0] == shift
            fp = dict(footprint[side], heel=heels[sel][0])
            cop_d[idx[sel], i] = b.cop_path(side, fp, s_frac[side][idx[sel]], pattern.contact)

    # designed pose of each stance foot (the pattern's own orientation at touch-down and lift-off)
    R_ref = _rigid_foot_orientation(b, P0)
    targets = {}
    for i, side in enumerate("RL"):
        idx = np.flatnonzero(stance[:, i])
        heels = fp_now(side, idx)
        R_t = np.empty((len(idx), 3, 3))
        o_t = np.empty((len(idx), 3))
        for shift in np.unique(heels[:, 0]):
            sel = heels[:, 0] == shift
            fp = dict(footprint[side], heel=heels[sel][0])
            R_t[sel], o_t[sel] = b.foot_targets(side, fp, s_frac[side][idx[sel]], pattern.contact,
                                                R_ref[side][idx[sel]])
        ankle_t = o_t + R_t[:, :, 0] * subject.geometry.stj_offset[side]
        targets[side] = (idx, R_t, o_t, ankle_t)
    return footprint, cop_d, targets


def _rigid_foot_orientation(b: _Builder, P0) -> dict:
    """The orientation (N, 3, 3) per side that the stance foot's designed pose blends to (``foot_targets``'s
    R_pat): the pattern's foot with its subtalar joint at zero (placed by the leg and the ankle hinge alone),
    turned about the vertical to the heading of the pattern's foot with its subtalar motion.

    The rigid foot stands on its forefoot pivot line from heel off: the rearfoot's inversion in terminal
    stance turns the foot in (the heading kept here), but rolling and pitching the whole rigid foot with it
    would lift the pivot line off the floor, where the real forefoot stays loaded under the first rays
    (``cop_path``). Taking the pattern's foot as it stands (the subtalar's roll and pitch too) flexed the
    pre-swing knee and hip by 1-2 deg more (the Schwartz +-1 SD coverage of the hip angle 0.93 -> 0.88).
    """
    q = b.pattern_q(b.pattern)
    for side in "RL":
        q[:, DOF[f"{side}AnklePron"]] = 0.0
    P_rigid = forward_kinematics(b.model, q)
    out = {}
    for side in "RL":
        seg = FOOT_SEG[side]
        turn = foot_pitch_yaw(P0.R[:, seg])[1] - foot_pitch_yaw(P_rigid.R[:, seg])[1]
        out[side] = _rz(turn) @ P_rigid.R[:, seg]
    return out


def _build_stride_once(subject: Subject, pattern: GaitPattern, *, rate: float = 1000.0, plant_passes: int = 6,
                       balance_iterations: int = 12) -> Stride:
    """Solve one periodic stride of the pattern for the subject (module docstring).

    Parameters
    ----------
    subject : Subject
    pattern : GaitPattern (its ``hip_scale`` is re-tuned here to match the speed)
    rate : float, Hz, grid rate (the analog rate; marker frames are a sub-grid)
    plant_passes : int, fixed-point passes of the stance-foot solve
    balance_iterations : int, trunk iterations for the centre of pressure

    Returns
    -------
    Stride
    """
    b = _Builder(subject, pattern, rate)
    # 1. speed: scale the sagittal hip excursion until the natural stride is speed x T
    scale = pattern.hip_scale
    target = b.v * b.T

    def remake(k):
        return make_pattern(pattern.name, speed=pattern.speed, cadence=pattern.cadence, asymmetry=pattern.asymmetry,
                            step_width=pattern.step_width, hip_scale=k, hip_offset=pattern.hip_offset)
    for _ in range(5):
        s1 = b.natural_stride(remake(scale))[0]
        s2 = b.natural_stride(remake(scale * 1.05))[0]
        scale = float(np.clip(scale + (target - s1) * 0.05 * scale / (s2 - s1), 0.3, 2.5))
    pattern = remake(scale)
    b.pattern = pattern
    stride_nat, nat = b.natural_stride(pattern)
    q = b.pattern_q(pattern)
    N, T, v = b.N, b.T, b.v
    share = b.shares()
    s_frac = {s: b.stance_fraction(s) for s in "RL"}
    stance = np.stack([np.isfinite(s_frac["R"]), np.isfinite(s_frac["L"])], 1)
    P0 = forward_kinematics(b.model, q)         # pelvis translation zero: positions relative to the pelvis

    # 2-4. footprints, the designed centre of pressure and the stance feet's designed poses
    footprint, cop_d, targets = _footprints_and_targets(b, nat, s_frac, stance, P0)
    cop_total_d = np.nansum(cop_d * share[:, :, None], 1)
    # 5. pelvis path: progression at constant speed, lateral sway towards the stance foot;
    # the height keeps the binding stance knee at its pattern flexion (at least 6 deg)
    ph = b.phase
    q[:, 0] = v * b.t
    q[:, 1] = -0.018 * np.cos(2 * np.pi * (ph - 0.5 * b.to))
    q[:, 2] = b.pelvis_height(q, q, P0.R[:, 0], targets, harmonics=PELVIS_HARMONICS) - 0.004
    q = b.land_laterally(q, footprint)
    q = b.plant(q, targets, s_frac, plant_passes)
    hike = pattern.swing_clearance == "hip_hike"
    q, info_clearance = (q, {}) if hike else b.clear_swing(q)
    # 6. centre of mass: the pelvis translation makes the whole-body centre of mass follow the path
    # whose accelerations give the designed ground reaction, c'' = F_design / M + g (harmonics >= 1);
    # 7. balance: the trunk's tilt and lateral flexion move the centre of pressure onto its designed
    # path. The two alternate (each moves what the other set), with the stance feet re-planted;
    # the swing clearance is restored last (the pelvis moved), then the centre of mass once more.
    grf_d, fx_foot_d = b.designed_grf()
    M_body = float(subject.model.mass.sum())
    com_d = spectral_derivative(G * (grf_d - [0.0, 0.0, 1.0]), period=T, order=-2) * [1.0, 1.0, VERTICAL_GAIN]
    q_pattern = b.pattern_q(pattern)
    history = []
    corr = np.zeros((N, 2))
    for _ in range(COM_ROUNDS):
        q = b.follow_com(q, com_d, targets, s_frac, q_pattern)
        q, corr, err = b.balance(q, corr, cop_total_d, balance_iterations)
        history.append(err)
    q = b.follow_com(q, com_d, targets, s_frac, q_pattern)
    if hike:        # measured on the final pelvis path (the centre-of-mass passes raise the stiff-knee pelvis)
        q, info_clearance = b.clear_swing(q)
    q, info_lift = b.clear_lift_off(q)
    wrench = whole_body_wrench(b.model, q, period=T, speed=v)
    BW = M_body * G
    peak = float(np.max(np.abs(wrench["force"]))) / BW
    if not peak < 3.0:
        raise SolveError(None, f"the simulated {pattern.name} gait at {v:.2f} m/s needs ground reactions of "
                         f"{peak:.1f} x body weight", "choose a speed and cadence closer to the preset's defaults")
    qd = spectral_derivative(q - np.outer(b.t, _e0(v)), period=T) + _e0(v)
    qdd = spectral_derivative(q - np.outer(b.t, _e0(v)), period=T, order=2)
    loads = split_loads(wrench, share, cop_d, fx_foot_d * BW)
    tau = true_joint_forces(b.model, q, wrench, loads)
    info = {"cop_error_history_m": history, "hip_scale": scale, "natural_stride": stride_nat,
            "swing_knee_boost_deg": info_clearance, "lift_off_knee_boost_deg": info_lift}
    swing_fraction = {side: np.where(np.isfinite(s_frac[side]), np.nan,
                                     ((b.phase - HS_PHASE[side] - b.to) % 1.0) / (1.0 - b.to)) for side in "RL"}
    toe = toe_angles(b.model, q, {side: toe_geometry(subject.sole[side], FOREFOOT_AT) for side in "RL"},
                     s_frac, swing_fraction, S_FOOT_FLAT)
    return Stride(pattern=pattern, rate=rate, T=T, speed=v, q=q, qd=qd, qdd=qdd, toe_off=b.to, stance=stance,
                  share=share, force=loads["force"], cop=loads["cop"], free_moment=loads["free_moment"], tau=tau,
                  footprint=footprint, cop_design=cop_d, fore_aft_design=fx_foot_d * BW, toe=toe, info=info)


#: stance fraction over which the foot joins (touch-down) and leaves (lift-off) the pattern's path
S_LANDING = 0.03


def _landing(s):
    """Weight of the pattern's own foot path at the ends of stance (1 at contact and toe-off)."""
    return (1 - _smootherstep(s / S_LANDING)) + _smootherstep((s - 1 + S_LANDING) / S_LANDING)


def _forefoot(sole: dict) -> np.ndarray:
    """Forefoot rocker pivot (3,) in the foot frame."""
    return sole["mt"] + FOREFOOT_AT * (sole["toe"] - sole["mt"])


def _e0(v):
    e = np.zeros(21)
    e[0] = v
    return e
