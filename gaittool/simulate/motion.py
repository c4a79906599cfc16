"""One periodic stride of foot-contact-consistent walking, on a fine time grid.

The gait pattern (``gait.py``) gives every joint angle; three things are then solved so that
the motion is physically plausible (notation: s stance fraction, phi cycle phase):

1. **Speed.** The sagittal hip excursion is scaled until the pattern's natural stance
   displacement (heel pivot at contact to forefoot pivot at toe-off, plus the roll-over
   distance) equals speed x stance time.
2. **Stance feet planted.** Each stance foot follows a designed pose: fixed footprint
   (position and yaw), sole level, pitch rolling about a heel pivot (loading, toe up ->
   flat), flat, then about the forefoot pivot (heel rise) — ``forefoot`` contact rolls about
   the forefoot pivot only. The six leg DOFs are solved exactly for that pose (Newton,
   finite-difference Jacobian of the model's forward kinematics); in swing the correction
   to the pattern is bridged: each end's second-order Taylor extrapolation (value, velocity,
   acceleration at toe-off and at the next initial contact) faded out by a smootherstep
   window of at most 0.12 s, so the joint paths stay C2.
3. **Dynamically plausible centre of pressure.** The pelvis horizontal path is iterated
   with the linear inverted pendulum relation p = x - (z/g) x'' (Kajita et al. 2003): on the
   periodic stride the update of harmonic k is dx_k = e_k / (1 + z w_k^2 / g) for a centre
   of pressure error e between a designed heel-to-toe path and the one that the whole-body
   Newton-Euler equations (``loads.py``) give.

Everything is periodic over the stride (overground: plus the constant progression v t), so
derivatives are spectral: d/dt <-> i w_k on the grid's FFT (exact for the trigonometric
interpolant). Treadmill walking is the same stride seen from a frame moving at the belt speed
(Galilean: identical accelerations and loads).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaittool.errors import SolveError
from gaittool.kinematics.fk import forward_kinematics
from gaittool.model.dofs import DOF, SEGMENT
from gaittool.simulate.gait import GaitPattern, make_pattern
from gaittool.simulate.subject import Subject

G = 9.81
LEG_DOFS = {s: [DOF[f"{s}HipFlex"], DOF[f"{s}HipAbAd"], DOF[f"{s}HipRot"], DOF[f"{s}KneeFlex"],
                DOF[f"{s}AnkleFlex"], DOF[f"{s}AnklePron"]] for s in "RL"}
FOOT_SEG = {"R": SEGMENT["RFoot"], "L": SEGMENT["LFoot"]}
HS_PHASE = {"R": 0.0, "L": 0.5}
#: harmonics kept in the pelvis translation (stride frequency ~0.9 Hz: up to ~3.6 Hz)
PELVIS_HARMONICS = 4
#: harmonics of the centre-of-pressure updates of the pelvis path
COM_HARMONICS = 3
#: harmonics kept in the stance-leg corrections
CORRECTION_HARMONICS = 6
#: stance fractions: end of the heel rocker (foot flat) and heel off
S_FOOT_FLAT, S_HEEL_OFF = 0.12, 0.55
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
    info: dict

    @property
    def N(self) -> int:
        return self.q.shape[0]


def spectral_derivative(x: np.ndarray, *, period: float, order: int = 1) -> np.ndarray:
    """d^order x / dt^order of periodic samples x (N, ...) over one period (s), by FFT.

    (d/dt)^n <-> (i 2 pi k / T)^n on the discrete Fourier transform (Trefethen 2000, ch. 3);
    the Nyquist term is dropped for odd orders.
    """
    N = x.shape[0]
    X = np.fft.rfft(x, axis=0)
    k = np.arange(X.shape[0])
    w = (2j * np.pi * k / period) ** order
    if order % 2 and N % 2 == 0:
        w[-1] = 0.0
    return np.fft.irfft(X * w.reshape((-1,) + (1,) * (x.ndim - 1)), n=N, axis=0)


def _smootherstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u * u)


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(np.shape(a) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(np.shape(a) + (3, 3))
    out[..., 0, 0], out[..., 0, 2], out[..., 2, 0], out[..., 2, 2], out[..., 1, 1] = c, s, -s, c, 1.0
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
        """(N, 2) load shares of the right and left feet (smooth transfer in double support)."""
        w = np.zeros((self.N, 2))
        for i, side in enumerate("RL"):
            other = "L" if side == "R" else "R"
            s = self.stance_fraction(side)
            so = self.stance_fraction(other)
            ds = np.isfinite(s) & np.isfinite(so)
            single = np.isfinite(s) & ~np.isfinite(so)
            w[single, i] = 1.0
            tau = (self.phase - HS_PHASE[side]) % 1.0
            lead = ds & (tau < 0.5)          # this foot has just landed
            ds_len = self.to - 0.5
            w[lead, i] = _smootherstep(tau[lead] / ds_len)
            trail = ds & (tau >= 0.5)
            w[trail, i] = 1.0 - _smootherstep((tau[trail] - 0.5) / ds_len)
        return w

    # -- pattern kinematics -----------------------------------------------------------------
    def pattern_q(self, pattern: GaitPattern) -> np.ndarray:
        return pattern.q(self.phase)

    def sole_world(self, P, side, key):
        Rf, of = P.R[:, FOOT_SEG[side]], P.o[:, FOOT_SEG[side]]
        return of + Rf @ self.subject.sole[side][key]

    def flat_offset(self, side, yaw):
        """World vector heel pivot -> forefoot pivot of a level foot with this yaw."""
        sole = self.subject.sole[side]
        return (_rz(yaw) @ R0) @ (sole["mt"] - sole["heel"])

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
        lead = "heel" if pattern.contact == "heel" else "mt"
        rel = {(s, k): self.sole_world(P, s, k) for s in "RL" for k in ("heel", "mt")}
        i1, i2 = 0, N // 2     # at each initial contact (the leading leg is nearly straight)
        yaw = {}
        for side in "RL":
            i_mid = int(round((HS_PHASE[side] + 0.4 * self.to) * N)) % N
            yaw[side] = float(foot_pitch_yaw(P.R[i_mid, FOOT_SEG[side]])[1])
        d = {s: self.flat_offset(s, yaw[s]) for s in "RL"}
        lead_off = {s: (np.zeros(3) if lead == "heel" else d[s]) for s in "RL"}
        # heel_L = heel_R + d_R + (r_L,lead - r_R,mt)(t2) - lead_off_L
        step_rl = d["R"][0] + rel[("L", lead)][i2, 0] - rel[("R", "mt")][i2, 0] - lead_off["L"][0]
        step_lr = d["L"][0] + rel[("R", lead)][i1, 0] - rel[("L", "mt")][i1, 0] - lead_off["R"][0]
        return float(step_rl + step_lr), {"step_rl": float(step_rl), "yaw": yaw, "P": P, "rel": rel}

    # -- designed stance foot pose and COP --------------------------------------------------
    def foot_targets(self, side, fp, s, contact, R_pat):
        """World rotation (n, 3, 3) and origin (n, 3) of the stance foot at stance fractions s.

        Orientation: the pattern's foot orientation R_pat in the rocker phases, level with the
        footprint's yaw in foot flat, blended on SO(3): R = R_flat exp(alpha log(R_flat^T R_pat)),
        alpha = 1 - smootherstep(s / s_ff) before mid-stance and smootherstep((s - s_ho) / 0.15)
        after it (``forefoot`` contact: alpha = 1, the heel never comes down). Position: the
        rocker pivot (heel, then forefoot) stays on its footprint point.
        """
        sole = self.subject.sole[side]
        Rflat = _rz(fp["yaw"]) @ R0
        if contact == "heel":
            alpha = np.where(s < 0.35, 1 - _smootherstep(s / S_FOOT_FLAT), _smootherstep((s - S_HEEL_OFF) / 0.15))
        else:
            alpha = np.ones_like(s)
        rel = _vee_log(np.einsum("ji,njk->nik", Rflat, R_pat))
        R = Rflat @ _exp(alpha[:, None] * rel)
        heel_w = fp["heel"]
        mt_w = heel_w + Rflat @ (sole["mt"] - sole["heel"])
        use_heel = (s < 0.35) if contact == "heel" else np.zeros_like(s, bool)
        pivot_w = np.where(use_heel[:, None], heel_w, mt_w)
        pivot_l = np.where(use_heel[:, None], sole["heel"], sole["mt"])
        o = pivot_w - np.einsum("nij,nj->ni", R, pivot_l)
        return R, o

    def cop_path(self, side, fp, s, contact):
        """Designed centre of pressure (n, 3) on the floor under the stance foot."""
        sole = self.subject.sole[side]
        sgn = 1.0 if side == "R" else -1.0
        W = np.ptp(sole["outline"][:, 1])
        z_end = sole["mt"][2] + 0.45 * (sole["toe"][2] - sole["mt"][2])
        if contact == "heel":
            u = np.clip((s - 0.5 * S_FOOT_FLAT) / (0.9 - 0.5 * S_FOOT_FLAT), 0, 1)
            f = 0.5 * _smootherstep(u) + 0.5 * u
            z = sole["heel"][2] + (z_end - sole["heel"][2]) * f
        else:
            z = sole["mt"][2] + (z_end - sole["mt"][2]) * _smootherstep(s)
        # lateral (-sgn Y) in mid-stance, medial under the first rays at push-off
        y = -sgn * 0.08 * W * np.sin(np.pi * np.clip(s, 0, 1)) + sgn * 0.10 * W * _smootherstep((s - 0.6) / 0.4)
        local = np.stack([np.full_like(s, sole["sole_x"]), y, z], -1)
        Rflat = _rz(fp["yaw"]) @ R0
        p = fp["heel"] + (local - sole["heel"]) @ Rflat.T
        p[:, 2] = 0.0
        return p

    # -- solver pieces ----------------------------------------------------------------------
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
        return _lowpass(z, harmonics)

    def ik_stance(self, q, side, R_t, o_t, idx):
        """Solve the 6 leg DOFs at frames idx for the foot pose (R_t, o_t); returns q updated."""
        q = q.copy()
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

    def bridge(self, c: np.ndarray, stance: np.ndarray) -> np.ndarray:
        """Fill swing samples of a periodic correction c (N, k) with C2 windowed extrapolations."""
        N, dt = self.N, 1.0 / self.rate
        out = c.copy()
        st = stance.astype(int)
        starts = np.flatnonzero((st - np.roll(st, 1)) == 1)   # first stance sample
        ends = np.flatnonzero((st - np.roll(st, -1)) == 1)    # last stance sample
        if len(starts) != 1 or len(ends) != 1:
            raise SolveError(None, "the simulated stance phase is not one interval per stride",
                             "check the preset's toe-off")
        i0, i1 = ends[0], starts[0]
        n_swing = (i1 - i0) % N
        m = 12
        def jet(idx_seq):
            tt = (np.arange(m) - (m - 1)) * dt
            y = c[idx_seq % N]
            V = np.vander(tt, 5, increasing=True)
            coef, *_ = np.linalg.lstsq(V, y, rcond=None)
            return coef[0], coef[1], 2 * coef[2]
        y0, v0, a0 = jet(np.arange(i0 - m + 1, i0 + 1))
        # at the next contact, time runs forwards from i1: reverse the sequence
        yr, vr, ar = jet(np.arange(i1 + m - 1, i1 - 1, -1))
        y1, v1, a1 = yr, -vr, ar
        # each end's second-order Taylor extrapolation, faded out by a C2 window
        Ts = n_swing * dt
        tw = min(0.12, 0.45 * Ts)
        tau0 = np.arange(1, n_swing) * dt
        tau1 = Ts - tau0
        W0 = 1 - _smootherstep(tau0 / tw)
        W1 = 1 - _smootherstep(tau1 / tw)
        h = ((y0 + np.outer(tau0, v0) + 0.5 * np.outer(tau0**2, a0)) * W0[:, None]
             + (y1 - np.outer(tau1, v1) + 0.5 * np.outer(tau1**2, a1)) * W1[:, None])
        out[(i0 + np.arange(1, n_swing)) % N] = h
        return out


def build_stride(subject: Subject, pattern: GaitPattern, *, rate: float = 1000.0, iterations: int = 0,
                 plant_feet: bool = True, plant_iterations: int = 6) -> Stride:
    """Solve one periodic stride of the pattern for the subject (module docstring).

    Parameters
    ----------
    subject : Subject
    pattern : GaitPattern (its ``hip_scale`` is re-tuned here to match the speed)
    rate : float, Hz, grid rate (the analog rate; marker frames are a sub-grid)
    iterations : int, centre-of-pressure (pendulum) iterations on the trunk

    Returns
    -------
    Stride
    """
    from gaittool.simulate.loads import whole_body_wrench, split_loads, true_joint_forces

    b = _Builder(subject, pattern, rate)
    # 1. speed: scale the sagittal hip excursion until the natural stride is speed x T
    scale = pattern.hip_scale
    target = b.v * b.T

    def remake(k):
        return make_pattern(pattern.name, speed=pattern.speed, cadence=pattern.cadence, asymmetry=pattern.asymmetry,
                            step_width=pattern.step_width, hip_scale=k)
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

    # 2. footprints: right heel pivot under its pattern position at contact, left one natural step on
    x0 = float(nat["rel"][("R", "heel")][0, 0])
    if pattern.contact != "heel":
        x0 = float(nat["rel"][("R", "mt")][0, 0] - b.flat_offset("R", nat["yaw"]["R"])[0])
    x_heel = {"R": x0, "L": x0 + nat["step_rl"]}
    footprint = {}
    for side in "RL":
        y_rel = float(nat["rel"][("R" if side == "R" else "L", "heel")][int(HS_PHASE[side] * N), 1])
        footprint[side] = {"heel": np.array([x_heel[side], 0.0, 0.0]), "yaw": nat["yaw"][side],
                           "t_hs": HS_PHASE[side] * T, "y_rel": y_rel}
    # lateral: footprints at +-step_width/2 about the progression line
    for side in "RL":
        footprint[side]["heel"][1] = (-0.5 if side == "R" else 0.5) * pattern.step_width

    def fp_now(side, idx):
        """Footprint heel position for stance frames idx (shifted by a stride for earlier contacts)."""
        fp = footprint[side]
        started = b.t[idx] - s_frac[side][idx] * b.to * T
        k = np.round((started - fp["t_hs"]) / T)
        return fp["heel"][None] + np.outer(k * v * T, [1.0, 0, 0])

    # 3. pelvis translation: each stance foot's rocker pivot held on its footprint point, the
    # heel pivot handing over to the forefoot pivot in mid-stance, feet blended by load share
    contact = np.zeros((N, 3))
    cop_d = np.full((N, 2, 3), np.nan)
    for i, side in enumerate("RL"):
        idx = np.flatnonzero(stance[:, i])
        heels = fp_now(side, idx)
        sole = subject.sole[side]
        off = b.flat_offset(side, footprint[side]["yaw"])
        sf = s_frac[side][idx]
        if pattern.contact == "heel":
            beta = _smootherstep((sf - 0.3) / 0.25)[:, None]
        else:
            beta = np.ones((len(idx), 1))
        r_heel = b.sole_world(P0, side, "heel")[idx]
        r_mt = b.sole_world(P0, side, "mt")[idx]
        by_heel = heels - r_heel
        by_mt = heels + off - r_mt
        contact[idx] += share[idx, i, None] * ((1 - beta) * by_heel + beta * by_mt)
        for shift in np.unique(heels[:, 0]):
            sel = heels[:, 0] == shift
            fp = dict(footprint[side], heel=heels[sel][0])
            cop_d[idx[sel], i] = b.cop_path(side, fp, sf[sel], pattern.contact)
    trend = np.outer(b.t, [v, 0.0, 0.0])
    q[:, :3] = trend + _lowpass(contact - trend, PELVIS_HARMONICS)
    cop_total_d = np.nansum(cop_d * share[:, :, None], 1)

    # 4. stance feet planted exactly: the six leg DOFs solved for the designed foot pose,
    # joining the pattern's own foot path at touch-down and lift-off (corrections vanish there)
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
                                                P0.R[idx[sel], FOOT_SEG[side]])
        ankle_t = o_t + R_t[:, :, 0] * subject.geometry.stj_offset[side]
        targets[side] = (idx, R_t, o_t, ankle_t)
    # 5. pelvis path: start from progression + lateral sway; the height keeps the binding
    # stance knee at its pattern flexion; then the horizontal path is iterated so that the
    # whole-body centre of pressure follows the designed heel-to-toe path (pendulum relation)
    ph = b.phase
    q[:, 0] = v * b.t
    q[:, 1] = -0.018 * np.cos(2 * np.pi * (ph - 0.5 * b.to))
    legs = LEG_DOFS["R"] + LEG_DOFS["L"]
    slip_history, history = [], []
    for it in range(iterations + 1):
        z_legs = b.pelvis_height(q, q, P0.R[:, 0], targets, harmonics=PELVIS_HARMONICS)
        q[:, 2] = z_legs - 0.004
        for _ in range(plant_iterations if (plant_feet and it == 0) else (2 if plant_feet else 0)):
            # fixed point: the pattern becomes the band-limited planted solution, so that the
            # touch-down and lift-off blends (where the foot follows the pattern) vanish too
            q_pat = q.copy()
            P_pat = forward_kinematics(b.model, q_pat)
            for i, side in enumerate("RL"):
                idx, R_t, o_t, _ = targets[side]
                o_pat = P_pat.o[idx, FOOT_SEG[side]]
                lam = _landing(s_frac[side][idx])
                o_tt = o_t + lam[:, None] * (o_pat - o_t)
                R_tt = R_t @ _exp(lam[:, None] * _vee_log(np.einsum("nji,njk->nik", R_t, P_pat.R[idx, FOOT_SEG[side]])))
                slip_history.append(float(np.max(np.linalg.norm(o_pat - o_t, axis=1))))
                q = b.ik_stance(q, side, R_tt, o_tt, idx)
            q[:, legs] = q_pat[:, legs] + _lowpass(q[:, legs] - q_pat[:, legs], CORRECTION_HARMONICS)
        wrench = whole_body_wrench(b.model, q, period=T, speed=v)
        err = cop_total_d[:, :2] - wrench["cop"][:, :2]
        history.append(float(np.max(np.abs(err))))
        if it == iterations:
            break
        zc = float(np.mean(wrench["com"][:, 2]))
        E = np.fft.rfft(err, axis=0)
        w = 2 * np.pi * np.arange(E.shape[0]) / T
        dx = np.fft.irfft(E / (1 + zc * w[:, None] ** 2 / G), n=N, axis=0)
        q[:, :2] += 0.6 * _lowpass(dx, COM_HARMONICS)
    qd = spectral_derivative(q - np.outer(b.t, _e0(v)), period=T) + _e0(v)
    qdd = spectral_derivative(q - np.outer(b.t, _e0(v)), period=T, order=2)
    loads = split_loads(wrench, share, stance, cop_d)
    tau = true_joint_forces(b.model, q, wrench, loads)
    info = {"cop_error_history_m": history, "hip_scale": scale, "natural_stride": stride_nat,
            "slip_history_m": slip_history}
    return Stride(pattern=pattern, rate=rate, T=T, speed=v, q=q, qd=qd, qdd=qdd, toe_off=b.to, stance=stance,
                  share=share, force=loads["force"], cop=loads["cop"], free_moment=loads["free_moment"], tau=tau,
                  footprint=footprint, cop_design=cop_d, info=info)


#: stance fraction over which the foot joins (touch-down) and leaves (lift-off) the pattern's path
S_LANDING = 0.10


def _landing(s):
    """Weight of the pattern's own foot path at the ends of stance (1 at contact and toe-off)."""
    return (1 - _smootherstep(s / S_LANDING)) + _smootherstep((s - 1 + S_LANDING) / S_LANDING)


def _e0(v):
    e = np.zeros(21)
    e[0] = v
    return e


def _lowpass(x: np.ndarray, harmonics: int) -> np.ndarray:
    """Keep the first ``harmonics`` Fourier harmonics of periodic samples."""
    X = np.fft.rfft(x, axis=0)
    X[harmonics + 1:] = 0
    return np.fft.irfft(X, n=x.shape[0], axis=0)
