"""Global-optimisation inverse kinematics by batched Levenberg-Marquardt (manual §5.1).

Each frame minimises F(q) = sum_i w_i ||r_i - f_i(q)||^2 (manual eq. 6; Lu & O'Connor 1999;
van den Bogert & Su 2008) over the active DOFs, all frames at once: per frame the step is
(J^T W J + lam diag(J^T W J) + eps I) dq = J^T W r (Marquardt 1963; Press et al. 1992 §15.5),
with per-frame damping lam and a per-frame convergence mask. A missing marker (NaN) has
weight 0 in that frame. The initial guess comes from each frame's segment poses (weighted
Kabsch fits of each segment's markers plus its proximal joint centre), so no frame starts
far from its optimum; long trials are solved in chunks to bound memory.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from gaittool.kinematics.fk import forward_kinematics, marker_jacobian, marker_positions
from gaittool.model.dofs import DOF, N_DOF, SEGMENT
from gaittool.model.markerset import HBM
from gaittool.model.rotations import euler_yxz, euler_zxy
from gaittool.model.skeleton import Model

#: Median residual (m) above which an extra tracking marker is taken as not rigid with its segment.
LOOSE_MARKER_M = 0.020

#: Minimum valid markers on the pelvis for the root to be determined.
MIN_MARKERS = {"Pelvis": 3}
#: The DOFs each segment's joint carries.
JOINT_DOFS = {
    "Pelvis": [0, 1, 2, 3, 4, 5], "Thorax": [6, 7, 8],
    "RFemur": [9, 11, 13], "LFemur": [10, 12, 14], "RShank": [15], "LShank": [16],
    "RFoot": [17, 19], "LFoot": [18, 20],
}


@dataclass(frozen=True)
class IKResult:
    """Raw IK solution: q (T, 21) (NaN where undetermined), residuals (T, M) m (NaN where the
    marker is missing), iterations (T,), undetermined (T, 21) bool, outliers list of
    (marker, first_frame, last_frame), weights (T, M) used in the final fit."""

    q: np.ndarray
    residuals: np.ndarray
    iterations: np.ndarray
    undetermined: np.ndarray
    outliers: tuple
    weights: np.ndarray


def solve_ik(model: Model, markers: np.ndarray, *, max_iter: int = 40, tol: float = 1e-8,
             chunk: int = 500, outlier_mm: float = 30.0,
             progress: Callable[[float], None] | None = None) -> IKResult:
    """Fit the model to measured markers in every frame.

    Steps: (1) LM from each frame's segment-pose guess; (2) extra tracking markers that do not
    follow their segment are left out; (3) frames whose guess was incomplete or whose fit is poor
    restart from the solution interpolated between good neighbours; (4) swapped or ghost markers
    are dropped frame by frame; (5) joints the present markers do not determine are flagged.

    Parameters
    ----------
    model : Model
    markers : (T, M, 3) float64, m
        Measured markers in ``model.marker_names`` order, NaN where missing.
    max_iter : int
        LM iterations per frame at most.
    tol : float
        Relative cost decrease below which a step counts as converged (with its step norm).
    chunk : int
        Frames solved together (memory ~ chunk x M x 3 x 21 x 8 bytes x a few).
    outlier_mm : float
        A marker whose residual exceeds max(outlier_mm, 6 x its median residual) in a frame
        is treated as a swap or ghost there: weight 0 and the frame refitted; runs are reported.
    progress : callable(fraction), optional

    Returns
    -------
    IKResult
    """
    markers = np.asarray(markers, float)
    T, M, _ = markers.shape
    valid = np.all(np.isfinite(markers), axis=2)
    w = np.where(valid, model.marker_weight[None, :], 0.0)
    q = np.empty((T, N_DOF))
    iters = np.zeros(T, int)
    res = np.empty((T, M))
    chunks = [(a, min(T, a + chunk)) for a in range(0, T, chunk)]
    complete = np.ones(T, bool)
    lm = dict(max_iter=max_iter, tol=tol, chunk=chunk)

    for a, b in chunks:                                           # (1)
        q0, complete[a:b] = initial_guess(model, markers[a:b], w[a:b])
        _refit(model, markers, w, q, res, iters, np.arange(a, b), start=q0, **lm)
        if progress:
            progress(0.7 * b / T)

    extra = np.array([n not in HBM for n in model.marker_names]) & (w > 0).any(axis=0)   # (2)
    typical_res = np.zeros(M)
    typical_res[extra] = np.nanmedian(np.where(w[:, extra] > 0, res[:, extra], np.nan), axis=0)
    loose = np.flatnonzero(typical_res > LOOSE_MARKER_M)
    if loose.size:
        w[:, loose] = 0.0
        _refit(model, markers, w, q, res, iters, np.arange(T), **lm)

    rms = _weighted_rms(res, w)                                   # (3)
    typical = np.nanmedian(rms[complete]) if complete.any() else np.nanmedian(rms)
    suspect = ~complete | (rms > max(3.0 * typical, 0.005))
    good = np.flatnonzero(~suspect)
    if suspect.any() and good.size >= 2:
        frames = np.flatnonzero(suspect)
        start = np.column_stack([np.interp(frames, good, q[good, j]) for j in range(N_DOF)])
        _refit(model, markers, w, q, res, iters, frames, start=start, keep_better=True, **lm)
    if progress:
        progress(0.8)

    dropped = _drop_outliers(model, markers, w, q, res, iters, outlier_mm=outlier_mm, **lm)   # (4)
    outliers = [(model.marker_names[m], int(first), int(last))
                for m in np.flatnonzero(dropped.any(axis=0)) for first, last in _runs(dropped[:, m])]
    outliers += [(model.marker_names[i], 0, T - 1) for i in loose]

    # report angles on the branch nearest the static pose (LM may land 2 pi away)
    rot = np.arange(3, N_DOF)
    q[:, rot] = model.q_static[rot] + (q[:, rot] - model.q_static[rot] + np.pi) % (2 * np.pi) - np.pi
    cond = (np.concatenate([joint_conditioning(model, w[a:b], q[a:b]) for a, b in chunks]) if T
            else np.zeros((0, len(JOINT_DOFS))))                  # (5)
    und = undetermined_dofs(cond)
    if progress:
        progress(1.0)
    return IKResult(q=np.where(und, np.nan, q), residuals=np.where(valid, res, np.nan), iterations=iters,
                    undetermined=und, outliers=tuple(outliers), weights=w)


def _refit(model, markers, w, q, res, iters, frames, *, start=None, keep_better=False, max_iter, tol, chunk):
    """LM on ``frames`` in chunks, from ``start`` (default: the current q); updates q, res and
    iters in place (only where the new fit is better, with ``keep_better``)."""
    start = q[frames] if start is None else start
    for i in range(0, frames.size, chunk):
        f = frames[i:i + chunk]
        qf, it = _lm(model, markers[f], w[f], start[i:i + chunk], max_iter=max_iter, tol=tol)
        rf = _residuals(model, qf, markers[f])
        iters[f] += it
        if keep_better:
            better = _weighted_rms(rf, w[f]) < _weighted_rms(res[f], w[f])
            f, qf, rf = f[better], qf[better], rf[better]
        q[f], res[f] = qf, rf


def _drop_outliers(model, markers, w, q, res, iters, *, outlier_mm, max_iter, tol, chunk) -> np.ndarray:
    """Swaps and ghosts: a residual above max(outlier_mm, 6 x the marker's median residual).
    The worst marker of each offending frame gets weight 0 and the frame is refitted, up to
    three rounds (a ghost also drags its neighbours' residuals up). Returns the (T, M) mask of
    dropped samples; w, q, res and iters are updated in place."""
    T, M = res.shape
    fitted = (w > 0).any(axis=0)
    med = np.zeros(M)
    if fitted.any():
        med[fitted] = np.nanmedian(np.where(w[:, fitted] > 0, res[:, fitted], np.nan), axis=0)
    limit = np.maximum(outlier_mm / 1000.0, 6.0 * np.nan_to_num(med))
    dropped = np.zeros((T, M), bool)
    for _round in range(3):
        ratio = np.where(w > 0, res / limit[None, :], 0.0)
        frames = np.flatnonzero(ratio.max(axis=1) > 1.0)
        if frames.size == 0:
            break
        worst = ratio[frames].argmax(axis=1)
        dropped[frames, worst] = True
        w[frames, worst] = 0.0
        _refit(model, markers, w, q, res, iters, frames, max_iter=max_iter, tol=tol, chunk=chunk)
    return dropped


def _weighted_rms(res: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Per-frame RMS of the residuals (T, M) over the markers with weight > 0 (NaN if none)."""
    n = (w > 0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(np.where(w > 0, np.nan_to_num(res) ** 2, 0.0).sum(axis=1) / n)


def _residuals(model: Model, q: np.ndarray, markers: np.ndarray) -> np.ndarray:
    return np.linalg.norm(marker_positions(model, q) - markers, axis=2)


def _lm(model: Model, x: np.ndarray, w: np.ndarray, q: np.ndarray, *, max_iter: int, tol: float):
    """Batched Levenberg-Marquardt from q (T, 21); returns (q, iterations)."""
    T = x.shape[0]
    active = np.flatnonzero(model.dof_active)
    xm = np.nan_to_num(x)
    sw = np.sqrt(w)[:, :, None]                       # (T, M, 1)
    q = q.copy()
    lam = np.full(T, 1e-3)
    iters = np.zeros(T, int)
    P = forward_kinematics(model, q)
    f = marker_positions(model, P)
    r = (xm - f) * sw
    prior_dofs, prior_k = subtalar_prior(model, active)
    cost = np.einsum("tmi,tmi->t", r, r) + _prior_cost(model, q, prior_dofs, prior_k)
    todo = np.arange(T)
    eye = np.eye(len(active))
    for _ in range(max_iter):
        if todo.size == 0:
            break
        Pt = forward_kinematics(model, q[todo])
        ft = marker_positions(model, Pt)
        J = marker_jacobian(model, Pt, ft)[..., active] * sw[todo][..., None]   # (t, M, 3, A)
        J = J.reshape(len(todo), -1, len(active))
        rt = r[todo].reshape(len(todo), -1)
        Jt = np.swapaxes(J, 1, 2)
        H = Jt @ J
        g = (Jt @ rt[..., None])[..., 0]
        if prior_dofs.size:
            H[:, prior_dofs, prior_dofs] += prior_k
            g[:, prior_dofs] += prior_k * (model.q_static[active[prior_dofs]] - q[todo][:, active[prior_dofs]])
        diag = np.einsum("taa->ta", H)
        accepted = np.zeros(len(todo), bool)
        step_norm = np.zeros(len(todo))
        gain = np.ones(len(todo))        # relative cost decrease of the accepted step
        for _inner in range(6):   # raise lam where the step did not reduce the cost
            pending = ~accepted
            if not pending.any():
                break
            idx = np.flatnonzero(pending)
            A = H[idx] + (lam[todo[idx]][:, None, None] * (diag[idx][:, :, None] * eye)) + 1e-12 * eye
            dq = np.linalg.solve(A, g[idx][..., None])[..., 0]
            qn = q[todo[idx]].copy()
            qn[:, active] += dq
            fn = marker_positions(model, qn)
            rn = (xm[todo[idx]] - fn) * sw[todo[idx]]
            cn = np.einsum("tmi,tmi->t", rn, rn) + _prior_cost(model, qn, prior_dofs, prior_k)
            better = cn <= cost[todo[idx]]
            ok = idx[better]
            tt = todo[ok]
            dec = cost[tt] - cn[better]
            q[tt], r[tt] = qn[better], rn[better]
            step_norm[ok] = np.linalg.norm(dq[better], axis=1)
            rel = dec / np.maximum(cost[tt], 1e-30)
            gain[ok] = rel
            cost[tt] = cn[better]
            lam[tt] = np.maximum(lam[tt] / 10.0, 1e-9)
            accepted[ok] = True
            worse = todo[idx[~better]]
            lam[worse] = lam[worse] * 10.0
            # frames that converged this step
            step_norm[ok] = np.where(rel < tol, 0.0, step_norm[ok])
        iters[todo] += 1
        # converged: a step below 1e-5 rad (zero-residual data converge quadratically), or below
        # 1e-4 rad while the cost no longer falls (at the noise floor the steps shrink only
        # linearly, by ~0.15 a step, and further ones move q by less than 0.001 deg)
        small = (step_norm < 1e-5) | ((step_norm < 1e-4) & (gain < 1e-3))
        done = accepted & small | (~accepted & (lam[todo] > 1e8))
        todo = todo[~done]
    return q, iters


#: Stiffness of the subtalar angle's pull towards the static pose, as the lever (m/rad) of one
#: virtual marker: a 1 deg departure costs as much as a 1.7 mm marker residual (docs/validity.md).
SUBTALAR_PRIOR_M_PER_RAD = 0.10
def subtalar_prior(model: Model, active: np.ndarray) -> tuple[np.ndarray, float]:
    """The regularised subtalar DOFs (positions in ``active``) and the prior weight k (m^2/rad^2).

    On a foot whose IK markers are collinear (:attr:`Model.rearfoot_only`: heel and one forefoot
    marker, as Plug-in Gait's HEE and TOE) the IK cost gains k (q - q_static)^2 for its subtalar
    angle (Tikhonov regularisation towards the static pose; issue 17). Feet with three or more
    non-collinear markers (HEE, MT2, MT5) keep the free DOF."""
    dofs = [DOF[side + "AnklePron"] for side, rear in model.rearfoot_only.items() if rear]
    return np.flatnonzero(np.isin(active, dofs)), SUBTALAR_PRIOR_M_PER_RAD ** 2


def _prior_cost(model: Model, q: np.ndarray, dofs: np.ndarray, k: float) -> np.ndarray:
    """(T,) k sum (q - q_static)^2 over the prior's DOFs (indices into the active DOFs)."""
    if dofs.size == 0:
        return np.zeros(q.shape[0])
    active = np.flatnonzero(model.dof_active)[dofs]
    return k * ((q[:, active] - model.q_static[active]) ** 2).sum(axis=1)


def _runs(mask: np.ndarray):
    """(first, last) index pairs of the True runs of a 1-D bool array."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1))


def joint_conditioning(model: Model, w: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(T, J) how well the present markers determine each joint of JOINT_DOFS, in m/rad.

    The smallest singular value of the joint's weighted Jacobian block, sqrt(w) dr/dq: the least
    marker motion that a unit rotation of the joint can produce. The pelvis entry is the number of
    its own present markers instead (it needs three). Inactive joints are +inf.
    """
    T = w.shape[0]
    P = forward_kinematics(model, np.nan_to_num(q))
    J = (marker_jacobian(model, P) * np.sqrt(w)[:, :, None, None]).reshape(T, -1, N_DOF)
    H = np.swapaxes(J, 1, 2) @ J
    out = np.full((T, len(JOINT_DOFS)), np.inf)
    for j, (seg, dofs) in enumerate(JOINT_DOFS.items()):
        if not model.dof_active[dofs].any():
            continue
        if seg == "Pelvis":
            out[:, j] = (w[:, model.marker_segment == SEGMENT["Pelvis"]] > 0).sum(axis=1)
        else:
            out[:, j] = np.sqrt(np.maximum(np.linalg.eigvalsh(H[:, dofs][:, :, dofs])[:, 0], 0.0))
    return out


def undetermined_dofs(conditioning: np.ndarray, *, absolute: float = 2e-3, relative: float = 0.25) -> np.ndarray:
    """(T, 21) bool from :func:`joint_conditioning`: a joint is undetermined in a frame where its
    conditioning is below ``absolute`` (m/rad: no present marker moves with it) or below
    ``relative`` x its median over the trial (a marker it relies on is missing, so noise is
    amplified several-fold: such frames are bridged from their neighbours by the smoother).
    The pelvis needs three of its own markers; without the pelvis nothing is determined."""
    T = conditioning.shape[0]
    und = np.zeros((T, N_DOF), bool)
    for j, (seg, dofs) in enumerate(JOINT_DOFS.items()):
        c = conditioning[:, j]
        if np.isinf(c).all():
            continue
        if seg == "Pelvis":
            und[:, dofs] |= (c < MIN_MARKERS["Pelvis"])[:, None]
        else:
            typical = np.median(c) if T else 0.0
            und[:, dofs] |= (c < max(absolute, relative * typical))[:, None]
    und |= und[:, :1]
    return und


def initial_guess(model: Model, x: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame q from segment poses (weighted Kabsch per segment, proximal joint centre
    included as a point), falling back to the static pose where a segment has too few markers.

    Returns q0 (T, 21) and complete (T,) bool: every segment's pose came from its own markers."""
    T = x.shape[0]
    complete = np.ones(T, bool)
    q = np.tile(model.q_static, (T, 1))
    q[:, ~model.dof_active] = model.q_static[~model.dof_active]
    P0 = forward_kinematics(model, model.q_static[None])
    R0, o0 = P0.R[0], P0.o[0]
    R = np.tile(R0, (T, 1, 1, 1))
    o = np.tile(o0, (T, 1, 1))
    # pelvis
    s = SEGMENT["Pelvis"]
    idx = np.flatnonzero((model.marker_segment == s))
    Rk, ok_, good = _kabsch(model.marker_local[idx], x[:, idx], w[:, idx] > 0)
    R[good, s], o[good, s] = Rk[good], ok_[good]
    complete &= good
    # femurs, shanks, feet: markers + proximal joint centre (from the parent's pose)
    for seg in ("RFemur", "LFemur", "RShank", "LShank", "RFoot", "LFoot"):
        s = SEGMENT[seg]
        p = {"RFemur": 0, "LFemur": 0, "RShank": 3, "LShank": 4, "RFoot": 5, "LFoot": 6}[seg]
        joint_world = o[:, p] + np.einsum("tij,j->ti", R[:, p], model.joint_offset[s])
        idx = np.flatnonzero(model.marker_segment == s)
        # joint centre in the segment frame at the static pose
        joint_local = R0[s].T @ (o0[p] + R0[p] @ model.joint_offset[s] - o0[s])
        loc = np.vstack([model.marker_local[idx], joint_local])
        xs = np.concatenate([x[:, idx], joint_world[:, None]], axis=1)
        vs = np.concatenate([w[:, idx] > 0, np.ones((T, 1), bool)], axis=1)
        Rk, ok_, good = _kabsch(loc, xs, vs)
        R[good, s], o[good, s] = Rk[good], ok_[good]
        complete &= good
    # q from the poses
    pel = euler_zxy(R[:, 0])
    q[:, 0:3] = o[:, 0]
    q[:, DOF["PelvicRot"]], q[:, DOF["PelvicObl"]], q[:, DOF["PelvicTilt"]] = pel[:, 0], pel[:, 1], pel[:, 2]
    g = model.geometry
    for side in "RL":
        sign = 1.0 if side == "R" else -1.0
        f, sh, ft = SEGMENT[side + "Femur"], SEGMENT[side + "Shank"], SEGMENT[side + "Foot"]
        hip = euler_yxz(np.swapaxes(R[:, 0], 1, 2) @ R[:, f])
        q[:, DOF[side + "HipFlex"]], q[:, DOF[side + "HipAbAd"]], q[:, DOF[side + "HipRot"]] = (
            hip[:, 0], sign * hip[:, 1], sign * hip[:, 2])
        K = np.swapaxes(R[:, f], 1, 2) @ R[:, sh] @ g.knee_offset[side].T
        q[:, DOF[side + "KneeFlex"]] = np.arctan2(K[:, 0, 2], K[:, 2, 2])
        A = np.swapaxes(R[:, sh], 1, 2) @ R[:, ft] @ g.ankle_offset[side].T
        q[:, DOF[side + "AnkleFlex"]] = np.arctan2(A[:, 0, 2], A[:, 2, 2]) + np.pi
        q[:, DOF[side + "AnklePron"]] = 0.0
    q[:, [DOF["RAnkleFlex"], DOF["LAnkleFlex"]]] = (q[:, [DOF["RAnkleFlex"], DOF["LAnkleFlex"]]] + np.pi) % (2 * np.pi) - np.pi
    return np.where(np.isfinite(q), q, model.q_static[None, :]), complete


def _kabsch(local: np.ndarray, world: np.ndarray, valid: np.ndarray):
    """Weighted Kabsch fit per frame: R (T,3,3), o (T,3) with world ~ o + R local; good (T,) where
    at least 3 points are valid and not collinear."""
    wv = valid.astype(float)
    n = wv.sum(axis=1)
    good = n >= 3
    wn = wv / np.maximum(n, 1)[:, None]
    X = np.nan_to_num(world)
    cl = np.einsum("tk,ki->ti", wn, local)
    cw = np.einsum("tk,tki->ti", wn, X)
    H = np.einsum("tk,tki,tkj->tij", wn, local[None] - cl[:, None], X - cw[:, None])
    U, S, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.swapaxes(Vt, 1, 2) @ np.swapaxes(U, 1, 2)))
    D = np.zeros_like(H)
    D[:, 0, 0] = 1
    D[:, 1, 1] = 1
    D[:, 2, 2] = d
    Rm = np.swapaxes(Vt, 1, 2) @ D @ np.swapaxes(U, 1, 2)
    good &= S[:, 1] > 1e-8
    o = cw - np.einsum("tij,tj->ti", Rm, cl)
    return Rm, o, good
