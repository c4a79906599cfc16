"""Ground reaction loads and true joint moments from whole-body Newton-Euler equations.

Written independently of ``gaittool.dynamics`` (so each checks the other): it uses only the
model's forward kinematics and mass properties.

Total external wrench on the body (Newton-Euler for the 9 segments, world frame, about the
world origin; e.g. Winter 2009 ch. 5, Kajita et al. 2003 eq. 2):
    F = sum_i m_i (a_i - g),    M = sum_i [c_i x m_i (a_i - g) + dH_i/dt],
with H_i = R_i I_i R_i^T w_i the angular momentum about the segment's centre of mass.
All of it enters through the feet. On the floor (z = 0) the centre of pressure p and the
free moment T_z satisfy M = p x F + T_z e_z, so p_x = -M_y / F_z, p_y = M_x / F_z,
T_z = M_z - (p_x F_y - p_y F_x).

True generalised forces by the principle of virtual work (d'Alembert, e.g. Murray, Li &
Sastry 1994 ch. 4): tau_k = sum_i [J_v,i,k . m_i (a_i - g) + J_w,i,k . dH_i/dt]
- sum_feet [J_v,foot,k(p) . F_foot + J_w,foot,k . T_foot e_z], with J by central finite
differences of the forward kinematics (h = 1e-6). tau[:, :6] is replaced by the residual
wrench of the outside world on the pelvis in world Cartesian components (DESIGN §5), ~0.
"""
from __future__ import annotations

import numpy as np

from gaittool.model.fk import forward_kinematics, segment_com
from gaittool.dofs import N_DOF, SEGMENT
from gaittool.model.skeleton import Model
from gaittool.simulate.spectral import spectral_derivative

GRAVITY = np.array([0.0, 0.0, -9.81])
FOOT = (SEGMENT["RFoot"], SEGMENT["LFoot"])
#: weight of the trailing foot in taking up the centre-of-pressure difference in double support (fitted:
#: ``tools/fit_stance_design.py``)
TRAIL_BIAS = 40.0


def whole_body_wrench(model: Model, q: np.ndarray, *, period: float, speed: float = 0.0) -> dict:
    """Total external wrench of periodic motion q (N, 21) sampled over one period (s).

    ``speed`` (m/s) is the constant progression along X included in q (removed before the
    spectral derivatives). Returns dict with ``force`` (N, 3) N, ``moment`` (N, 3) N·m about
    the world origin, ``cop`` (N, 3) m on z = 0, ``free_moment`` (N,) N·m, ``com`` (N, 3)
    whole-body centre of mass, and per segment ``c`` (N, S, 3), ``a`` (N, S, 3),
    ``Hdot`` (N, S, 3).
    """
    N = q.shape[0]
    t = np.arange(N) * period / N
    P = forward_kinematics(model, q)
    c = segment_com(model, P)
    trend = np.zeros((N, 1, 3))
    trend[:, 0, 0] = speed * t
    a = spectral_derivative(c - trend, period=period, order=2)
    Rd = spectral_derivative(P.R, period=period, order=1)
    w_hat = Rd @ np.swapaxes(P.R, -1, -2)
    w = np.stack([w_hat[..., 2, 1], w_hat[..., 0, 2], w_hat[..., 1, 0]], -1)
    Iw = P.R @ model.inertia[None] @ np.swapaxes(P.R, -1, -2)
    H = np.einsum("nsij,nsj->nsi", Iw, w)
    Hdot = spectral_derivative(H, period=period, order=1)
    m = model.mass[None, :, None]
    f = m * (a - GRAVITY)
    F = f.sum(1)
    M = (np.cross(c, f) + Hdot).sum(1)
    cop = np.stack([-M[:, 1] / F[:, 2], M[:, 0] / F[:, 2], np.zeros(N)], -1)
    Tz = M[:, 2] - (cop[:, 0] * F[:, 1] - cop[:, 1] * F[:, 0])
    com = (m * c).sum(1) / model.mass.sum()
    return {"force": F, "moment": M, "cop": cop, "free_moment": Tz, "com": com, "c": c, "a": a, "Hdot": Hdot,
            "f": f, "poses": P}


def cop_shares(cop: np.ndarray, share: np.ndarray, cop_design: np.ndarray) -> np.ndarray:
    """Double-support load shares (N, 2) that put the body's centre of pressure p where the feet's
    designed centres of pressure place it.

    With the trailing and landing feet at their designed p_t and p_l, sum_s w_s p_s = p gives the
    landing share w_c = (p - p_t) . e / |e|^2, e = p_l - p_t (clipped to [0, 1]). The share used is
    w = w_d + beta (w_c - w_d), beta = min(1, 4 w_d (1 - w_d))^2, w_d the designed share, kept within
    [w_d / 4, 1 - (1 - w_d) / 4]: the design
    at contact and toe off (where it rises and falls steeply), the centre of pressure's in between.
    With the design alone, the body's centre of pressure lagging the design just after a heel strike
    pulled the trailing foot's back 10 cm from its toes (ankle moment 1.41 -> 0.33 N·m/kg within 2 %
    of the cycle)."""
    N = len(share)
    design = np.where(np.isfinite(cop_design), cop_design, 0.0)
    both = (share > 0).all(1)
    lead = np.where(np.gradient(share[:, 0]) > 0, 0, 1)       # the landing foot's share rises
    i = np.arange(N)
    p_l, p_t = design[i, lead], design[i, 1 - lead]
    e = p_l - p_t
    w_c = np.clip(np.einsum("ni,ni->n", cop - p_t, e) / np.maximum(np.einsum("ni,ni->n", e, e), 1e-9), 0.0, 1.0)
    w_d = share[i, lead]
    w = w_d + np.minimum(1.0, 4 * w_d * (1 - w_d)) ** 2 * (w_c - w_d)
    w = np.clip(w, 0.25 * w_d, 1 - 0.25 * (1 - w_d))          # both feet keep some load
    out = share.copy()
    out[i, lead] = np.where(both, w, w_d)
    out[i, 1 - lead] = np.where(both, 1 - w, share[i, 1 - lead])
    return out


def split_loads(wrench: dict, share: np.ndarray, cop_design: np.ndarray, fore_aft_design: np.ndarray) -> dict:
    """Share the total wrench between the feet.

    The designed shares are first moved towards the body's centre of pressure in double support
    (:func:`cop_shares`). Vertical force and free moment by the load shares w_s (sum_s w_s = 1): F_z,s = w_s F_z,
    T_s = w_s T_z; the centres of pressure p_s = p_s,design + k_s (p - sum_s w_s p_s,design),
    k_s = g_s / sum_s w_s g_s with g_s = b_s w_s^3, so that sum_s w_s p_s = p and a lightly loaded
    foot keeps its design; b_s = TRAIL_BIAS for the trailing foot (its share falling), 1 for the
    landing one: where the body's centre of pressure lags the design at a heel strike, the trailing
    foot's moves back from its toes towards mid-foot rather than the landing foot's behind its heel.
    Horizontal force: w_s F_h plus, in double support, an internal pair along
    the line joining the two centres of pressure (equal and opposite: no net force, no moment),
    sized so that each foot's fore-aft force is its design's, d_R = f_x,R - w_R (f_x,R + f_x,L):
    the leading foot brakes while the trailing one propels. The split reproduces the total wrench
    exactly. ``fore_aft_design`` (N, 2) N per foot. Returns ``force`` (N, 2, 3), ``cop``
    (N, 2, 3) (NaN without load), ``free_moment`` (N, 2), ``share`` (N, 2) the shares used.
    """
    F, p, Tz = wrench["force"], wrench["cop"], wrench["free_moment"]
    trailing = np.gradient(share, axis=0) < 0                 # of the designed shares
    share = cop_shares(p, share, cop_design)
    force = share[:, :, None] * F[:, None, :]
    design = np.where(np.isfinite(cop_design), cop_design, 0.0)
    mean_design = (share[:, :, None] * design).sum(1)
    delta = p - mean_design
    g = share**3 * np.where(trailing, TRAIL_BIAS, 1.0)
    k = g / (share * g).sum(1, keepdims=True)
    cop = design + k[:, :, None] * delta[:, None, :]
    cop[:, :, 2] = 0.0
    loaded = share > 0
    both = loaded.all(1)
    d = np.where(both, fore_aft_design[:, 0] - share[:, 0] * fore_aft_design.sum(1), 0.0)
    line = cop[:, 0] - cop[:, 1]
    ratio = np.where(both, line[:, 1] / np.where(both, line[:, 0], 1.0), 0.0)
    pair = np.stack([d, d * ratio, np.zeros_like(d)], 1)
    force[:, 0] += pair
    force[:, 1] -= pair
    cop = np.where(loaded[:, :, None], cop, np.nan)
    return {"force": force, "cop": cop, "free_moment": share * Tz[:, None], "loaded": loaded, "share": share}


def centre_of_mass(model: Model, q: np.ndarray) -> np.ndarray:
    """Whole-body centre of mass (N, 3), m, of poses q (N, 21): sum_i m_i c_i / sum_i m_i."""
    P = forward_kinematics(model, q)
    c = segment_com(model, P)
    return np.einsum("s,nsi->ni", model.mass, c) / model.mass.sum()


def true_joint_forces(model: Model, q: np.ndarray, wrench: dict, loads: dict, *, h: float = 1e-6) -> np.ndarray:
    """True generalised forces tau (N, 21) by virtual work (module docstring).

    tau[:, :3] is the residual force (N) and tau[:, 3:6] the residual moment (N·m, about the
    pelvis origin) of the outside world on the pelvis, world components; both ~0 here
    because the ground reactions balance the whole-body equations by construction.
    """
    P = wrench["poses"]
    c, f, Hdot = wrench["c"], wrench["f"], wrench["Hdot"]
    N = q.shape[0]
    tau = np.zeros((N, N_DOF))
    for k in range(N_DOF):
        qp, qm = q.copy(), q.copy()
        qp[:, k] += h
        qm[:, k] -= h
        Pp, Pm = forward_kinematics(model, qp), forward_kinematics(model, qm)
        cp = segment_com(model, Pp)
        cm = segment_com(model, Pm)
        Jv = (cp - cm) / (2 * h)
        dR = (Pp.R - Pm.R) / (2 * h) @ np.swapaxes(P.R, -1, -2)
        Jw = np.stack([dR[..., 2, 1] - dR[..., 1, 2], dR[..., 0, 2] - dR[..., 2, 0], dR[..., 1, 0] - dR[..., 0, 1]], -1) / 2
        val = np.einsum("nsi,nsi->n", Jv, f) + np.einsum("nsi,nsi->n", Jw, Hdot)
        for i, seg in enumerate(FOOT):
            Jo = (Pp.o[:, seg] - Pm.o[:, seg]) / (2 * h)
            p = np.where(np.isfinite(loads["cop"][:, i]), loads["cop"][:, i], P.o[:, seg])
            Jp = Jo + np.cross(Jw[:, seg], p - P.o[:, seg])
            val -= np.einsum("ni,ni->n", Jp, loads["force"][:, i]) + Jw[:, seg, 2] * loads["free_moment"][:, i]
        tau[:, k] = val
    # pelvis: Cartesian residual wrench about the pelvis origin
    o = P.o[:, 0]
    Fext = loads["force"].sum(1)
    cop = np.where(np.isfinite(loads["cop"]), loads["cop"], 0.0)
    Mext = (np.cross(cop - o[:, None], loads["force"]).sum(1)
            + np.stack([np.zeros(N), np.zeros(N), loads["free_moment"].sum(1)], -1))
    tau[:, :3] = f.sum(1) - Fext
    tau[:, 3:6] = (np.cross(c - o[:, None], f) + Hdot).sum(1) - Mext
    return tau
