"""Muscle forces by volume-weighted static optimisation, per frame and leg, with PIQP (dense).

For every frame and leg (HBM-Gait manual §5.3, equation 10; van den Bogert et al. 2013):

    minimise   sum_i V_i (F_i / Fmax_i)^2 + w_r sum_j r_j^2
    subject to D(q) F + r = tau      (the leg's 6 muscle DOFs, model q convention)
               F >= 0

V_i = Fmax_i x optimal fibre length_i (normalised to mean 1), D = -dL/dq from
:mod:`gaittool.muscles.polynomial`, r the reserve actuator moments (N·m) whose high cost w_r keeps every
frame solvable (a DOF the muscles cannot actuate in one direction). The QP is solved in the activations
a = F / Fmax, which makes its Hessian diag(2V, 2 w_r) well scaled:
x = (a, r) in R^49, P = diag(2V, 2 w_r), A = [D diag(Fmax), I], b = tau, 0 <= a.

Axis convention: axis 0 is the frame T. q, tau (T, 21) in DESIGN's DOF order (rad, N·m);
forces (T, 43) N per leg, reserves (T, 6) N·m per leg.
NaN policy: a frame whose leg has a NaN in q or tau on the 6 muscle DOFs gets NaN force, activation and
reserve for that leg; the other leg is solved.

Two paths, one solution. The KKT conditions of the QP are, with multipliers lam (6) and z (43):
2 V a - B^T lam - z = 0, 2 w_r r = lam, B a + r = tau, a >= 0, z >= 0, a z = 0; so
a(lam) = max(0, B^T lam / (2 V)) and lam solves the piecewise-linear equation
B a(lam) + lam / (2 w_r) = tau. The fast path solves it for all frames at once by a semismooth
Newton (primal-dual active-set) iteration (Hintermueller, Ito & Kunisch 2002): with S the
muscles where B^T lam > 0, lam = (B_S V_S^-1 B_S^T / 2 + I / (2 w_r))^-1 tau, repeated until S
no longer changes. A frame is certified when its KKT residuals (stationarity, primal feasibility,
a >= 0, z >= 0, a z) are within PIQP's tolerances (eps_abs + eps_rel x scale); every other
frame is solved by PIQP, the solver of record.
"""
from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import piqp

from gaittool.errors import GaitWarning, InputError, SolveError
from gaittool.dofs import MUSCLE_DOFS, N_DOF
from gaittool.muscles.polynomial import MusclePolynomials, moment_arms
from gaittool.data import MuscleResult

#: Default reserve cost per (N·m)^2, relative to the volume weights (mean 1) times activation^2.
DEFAULT_RESERVE_WEIGHT = 10.0
N_RESERVE = 6
_PROGRESS_EVERY = 250
#: Semismooth Newton iterations of the fast path before the remaining frames go to PIQP.
FAST_ITERATIONS = 12
#: PIQP's default tolerances (absolute, relative), which certify a fast-path frame.
EPS_ABS, EPS_REL = 1e-8, 1e-9


def active_set_solve(B: np.ndarray, tau: np.ndarray, volume_weight: np.ndarray, reserve_weight: float,
                     *, iterations: int = FAST_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """The QP for all frames at once by semismooth Newton on its KKT conditions (module docstring).

    B (T, 6, 43) = D diag(Fmax), tau (T, 6). Returns activations a (T, 43) and certified (T,) bool:
    the frames whose KKT residuals are within PIQP's tolerances (the others' a are not a solution).
    """
    T = B.shape[0]
    hv = 0.5 / np.asarray(volume_weight, float)
    reg = np.eye(N_RESERVE) / (2.0 * reserve_weight)
    lam = tau * (2.0 * reserve_weight)                  # all muscles at the bound: r = tau
    S = np.einsum("tkm,tk->tm", B, lam) > 0.0
    todo = np.arange(T)
    for _ in range(iterations):
        Bt = B[todo]
        M = (Bt * (S[todo] * hv)[:, None, :]) @ np.swapaxes(Bt, 1, 2) + reg
        lam[todo] = np.linalg.solve(M, tau[todo][..., None])[..., 0]
        S_new = np.einsum("tkm,tk->tm", Bt, lam[todo]) > 0.0
        same = (S_new == S[todo]).all(axis=1)
        S[todo] = S_new
        todo = todo[~same]
        if todo.size == 0:
            break
    return _certify(B, tau, lam, hv, reserve_weight)


def _certify(B, tau, lam, hv, reserve_weight):
    """a = max(0, B^T lam / (2V)), z = max(0, -B^T lam), r = lam / (2 w_r) and the frames where
    PIQP's termination test holds: primal |B a + r - tau| and dual |2 V a - B^T lam - z| residuals
    below eps_abs + eps_rel x the largest term, and the duality gap |a^T z| likewise (z a = 0 and
    a, z >= 0 hold by construction)."""
    g = np.einsum("tkm,tk->tm", B, lam)                 # B^T lam
    a = np.maximum(0.0, g * hv)
    z = np.maximum(0.0, -g)
    r = lam / (2.0 * reserve_weight)
    Ba = np.einsum("tkm,tm->tk", B, a)
    primal = np.abs(Ba + r - tau).max(axis=1)
    p_scale = np.maximum.reduce([np.abs(Ba).max(axis=1), np.abs(r).max(axis=1), np.abs(tau).max(axis=1)])
    Pa = a / hv
    dual = np.abs(Pa - g - z).max(axis=1)
    d_scale = np.maximum(np.abs(Pa).max(axis=1), np.abs(g).max(axis=1))
    gap = np.abs((a * z).sum(axis=1))
    ok = ((primal <= EPS_ABS + EPS_REL * p_scale) & (dual <= EPS_ABS + EPS_REL * d_scale)
          & (gap <= EPS_ABS + EPS_REL * np.maximum(1.0, np.abs(a * Pa).sum(axis=1)))
          & np.isfinite(lam).all(axis=1))
    return a, ok


class _LegSolver:
    """One PIQP DenseSolver for one leg, set up once and updated frame by frame.

    PIQP's DenseSolver wants Fortran-ordered matrices of exact shapes, and ``solve()`` after a failed
    ``setup()`` crashes the process (DESIGN.md §5): shapes are checked before every setup and update, and
    the solver is never solved before a successful setup.
    """

    def __init__(self, volume_weight: np.ndarray, fmax: np.ndarray, reserve_weight: float):
        self.n_mus = len(fmax)
        self.n = self.n_mus + N_RESERVE
        self.fmax = np.asarray(fmax, dtype=float)
        self.P = np.asfortranarray(np.diag(np.r_[2.0 * volume_weight, np.full(N_RESERVE, 2.0 * reserve_weight)]))
        self.c = np.zeros(self.n)
        self.x_l = np.r_[np.zeros(self.n_mus), np.full(N_RESERVE, -np.inf)]
        self.x_u = np.full(self.n, np.inf)
        self.A = np.zeros((N_RESERVE, self.n), order="F")
        self.A[:, self.n_mus:] = np.eye(N_RESERVE)
        self.half_v_inv = 0.5 / np.asarray(volume_weight, dtype=float)     # a_S = B_S^T lam / (2 V_S)
        self.r_diag = np.eye(N_RESERVE) / (2.0 * reserve_weight)          # r = lam / (2 w_r)
        self.solver: piqp.DenseSolver | None = None

    def _new_solver(self, b: np.ndarray) -> None:
        n = self.n
        if (self.P.shape != (n, n) or not self.P.flags.f_contiguous or self.A.shape != (N_RESERVE, n)
                or not self.A.flags.f_contiguous or b.shape != (N_RESERVE,) or self.c.shape != (n,)
                or self.x_l.shape != (n,) or self.x_u.shape != (n,) or not np.isfinite(self.A).all()
                or not np.isfinite(b).all()):
            raise SolveError(None, "the muscle QP has inconsistent shapes or non-finite data",
                             "report this as a gaittool bug")
        solver = piqp.DenseSolver()
        solver.settings.verbose = False
        solver.settings.preconditioner_reuse_on_update = True
        solver.setup(self.P, self.c, self.A, b, None, None, None, self.x_l, self.x_u)
        self.solver = solver

    def solve(self, D: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """Forces (43,) N and reserves (6,) N·m for one frame; the flag is False if PIQP did not converge.

        On success the returned pair satisfies D F + r = tau to rounding (r is recomputed from the clipped F).
        """
        self.A[:, :self.n_mus] = D * self.fmax
        b = np.ascontiguousarray(tau, dtype=float)
        if self.solver is None:
            self._new_solver(b)
        else:
            if not (np.isfinite(self.A).all() and np.isfinite(b).all()):
                raise SolveError(None, "the muscle QP has non-finite data", "report this as a gaittool bug")
            self.solver.update(A=self.A, b=b)
        status = self.solver.solve()
        if status != piqp.Status.PIQP_SOLVED:
            # one retry on a fresh solver: no preconditioner or regularisation carried over
            self.solver = None
            self._new_solver(b)
            status = self.solver.solve()
            if status != piqp.Status.PIQP_SOLVED:
                self.solver = None
                return np.full(self.n_mus, np.nan), np.full(N_RESERVE, np.nan), False
        res = self.solver.result
        a = self._polish(res.x[:self.n_mus], res.z_bl[:self.n_mus], b)
        F = a * self.fmax
        return F, tau - D @ F, True

    def _polish(self, a: np.ndarray, z: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Exact optimum on PIQP's active set, kept only if it satisfies the KKT conditions.

        Muscles whose bound multiplier z exceeds their activation are at the bound (a = 0); on the others
        stationarity gives a_S = V_S^-1 B_S^T lam / 2, r = lam / (2 w_r) with
        (B_S V_S^-1 B_S^T + I / w_r) lam / 2 = tau. The result is accepted if a_S >= 0 and B_i^T lam <= 0
        on the bound set (multiplier >= 0); else PIQP's interior-point solution, clipped at 0, is kept.
        """
        free = a > z
        B = self.A[:, :self.n_mus]
        Bs = B[:, free]
        hv = self.half_v_inv[free]
        M = (Bs * hv) @ Bs.T + self.r_diag
        try:
            lam = np.linalg.solve(M, tau)
        except np.linalg.LinAlgError:
            return np.maximum(a, 0.0)
        a_free = hv * (Bs.T @ lam)
        g_bound = B[:, ~free].T @ lam
        scale = np.abs(lam).max() * np.abs(B).max() + 1e-300
        if a_free.min(initial=0.0) < 0.0 or g_bound.max(initial=0.0) > 1e-9 * scale:
            return np.maximum(a, 0.0)
        out = np.zeros(self.n_mus)
        out[free] = a_free
        return out


def _check(q: np.ndarray, tau: np.ndarray, reserve_weight: float) -> tuple[np.ndarray, np.ndarray]:
    q = np.asarray(q, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if q.ndim != 2 or q.shape[1] != N_DOF:
        raise InputError("q", f"has shape {q.shape}, expected (T, {N_DOF})", "pass the kinematics' q array")
    if tau.shape != q.shape:
        raise InputError("tau", f"has shape {tau.shape}, expected {q.shape} like q",
                         "pass the inverse dynamics of the same trial")
    if not np.isfinite(reserve_weight) or reserve_weight <= 0:
        raise InputError("reserve_weight", f"is {reserve_weight!r}", "give a positive finite cost")
    return q, tau


def solve_muscles(model: MusclePolynomials, q: np.ndarray, tau: np.ndarray, *,
                  reserve_weight: float = DEFAULT_RESERVE_WEIGHT, fast_path: bool = True,
                  progress: Callable[[int, int], None] | None = None) -> MuscleResult:
    """Muscle forces of both legs by volume-weighted static optimisation (manual §5.3, equation 10).

    Per frame and leg: min sum_i V_i (F_i/Fmax_i)^2 + w_r |r|^2 s.t. D(q) F + r = tau, F >= 0. All frames
    first go through the batched active-set path (:func:`active_set_solve`); the frames it does not certify
    by the KKT conditions to PIQP's tolerances are solved by PIQP's dense interior-point solver (Schwan et
    al. 2023), one solver per leg set up once and updated frame after frame (PIQP 0.7 has no primal-dual
    warm start: the update keeps the problem structure and the preconditioner of the previous frame).

    Parameters
    ----------
    model : MusclePolynomials
        From :func:`gaittool.muscles.polynomial.load_muscle_model` (scaled to the subject).
    q : (T, 21) float64, rad/m, model convention
    tau : (T, 21) float64, N·m/N, generalised forces of inverse dynamics (model convention)
    reserve_weight : float, 1/(N·m)^2
        Cost w_r of the reserve moments, relative to the volume-weighted squared activations (mean V = 1).
    fast_path : bool
        False solves every frame with PIQP.
    progress : callable(done, total) or None
        Called every 250 frames and at the end with frames done (both legs) and the total.

    Returns
    -------
    MuscleResult
        force (T, 43) N, activation F/Fmax (T, 43), reserve (T, 6) N·m per side, NaN in skipped frames;
        solver_paths: the fraction of the solved leg-frames each path solved.
        Every solved frame satisfies D F + r = tau to rounding and F >= 0.

    Warns
    -----
    GaitWarning
        Frames that PIQP could not solve (returned as NaN), with their count.
    """
    q, tau = _check(q, tau, reserve_weight)
    T = len(q)
    fmax = model.max_isometric_force
    force = {s: np.full((T, model.n_muscles), np.nan) for s in ("R", "L")}
    reserve = {s: np.full((T, N_RESERVE), np.nan) for s in ("R", "L")}
    legs = {s: _LegSolver(model.volume_weight, fmax, reserve_weight) for s in ("R", "L")}
    counts = {"failed": 0, "done": 0, "fast": 0, "piqp": 0}

    def report() -> None:
        if progress is not None:
            progress(counts["done"], 2 * T)

    for first in range(0, T, BLOCK_FRAMES):   # blocks of frames: memory bounded on long trials
        block = slice(first, min(first + BLOCK_FRAMES, T))
        D_all = moment_arms(model, q[block])
        for side in ("R", "L"):
            _solve_block(D_all[side], tau[block, list(MUSCLE_DOFS[side])], force[side][block],
                         reserve[side][block], legs[side], model, reserve_weight, fast_path, counts, report)
    act = {s: force[s] / fmax for s in force}
    failed, n_fast, n_piqp = counts["failed"], counts["fast"], counts["piqp"]
    if progress is not None:
        progress(2 * T, 2 * T)
    if failed:
        warnings.warn(f"PIQP did not solve the muscle QP in {failed} leg-frame(s); their forces are NaN",
                      GaitWarning, stacklevel=2)
    solved = max(n_fast + n_piqp, 1)
    return MuscleResult(names=model.names, force=force, activation=act, reserve=reserve,
                        muscle_dofs={s: tuple(MUSCLE_DOFS[s]) for s in ("R", "L")},
                        solver_paths={"active_set_certified": n_fast / solved, "piqp": n_piqp / solved})


#: Frames whose moment arms and batched solve are held at once (about 60 MB of temporaries).
BLOCK_FRAMES = 4096


def _solve_block(D: np.ndarray, tau_s: np.ndarray, F: np.ndarray, R: np.ndarray, leg: _LegSolver, model,
                 reserve_weight: float, fast_path: bool, counts: dict, report: Callable[[], None]) -> None:
    """One leg over one block of frames, into the views F (t, 43) and R (t, 6): the batched
    active-set path, then PIQP for the frames it does not certify (the leg's solver carries on
    from the previous block)."""
    fmax = model.max_isometric_force
    ok = np.isfinite(D).all(axis=(1, 2)) & np.isfinite(tau_s).all(axis=1)
    frames = np.flatnonzero(ok)
    if fast_path and frames.size:
        a, certified = active_set_solve(D[frames] * fmax, tau_s[frames], model.volume_weight, reserve_weight,
                                        iterations=FAST_ITERATIONS)
        fast = frames[certified]
        F[fast] = a[certified] * fmax
        R[fast] = tau_s[fast] - np.einsum("tkm,tm->tk", D[fast], F[fast])
        frames = frames[~certified]
        counts["fast"] += fast.size
        counts["done"] += fast.size
        report()
    for t in frames:
        F[t], R[t], solved = leg.solve(D[t], tau_s[t])
        counts["failed"] += not solved
        counts["done"] += 1
        if counts["done"] % _PROGRESS_EVERY == 0:
            report()
    counts["piqp"] += frames.size
    counts["done"] += int((~ok).sum())
