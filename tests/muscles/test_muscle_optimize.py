"""Static optimisation: constraints, optimality against an independent solver, reserves, physiology, NaN."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from gaittool.errors import InputError
from gaittool.dofs import DOF, MUSCLE_DOFS
from gaittool.muscles.optimize import DEFAULT_RESERVE_WEIGHT, solve_muscles
from gaittool.muscles.polynomial import load_muscle_model, moment_arms

sys.path.insert(0, str(Path(__file__).resolve().parent))
from muscle_walk import simulated_walk  # noqa: E402


@pytest.fixture(scope="module")
def model():
    return load_muscle_model()


@pytest.fixture(scope="module")
def walk(model):
    q, tau, phase = simulated_walk(n_frames=200)
    return q, tau, phase, solve_muscles(model, q, tau)


def test_every_frame_satisfies_the_moment_equation_and_bounds(model, walk):
    q, tau, _, res = walk
    D = moment_arms(model, q)
    for side in ("R", "L"):
        F, r = res.force[side], res.reserve[side]
        assert np.isfinite(F).all() and (F >= 0).all()
        resid = np.einsum("tkm,tm->tk", D[side], F) + r - tau[:, list(MUSCLE_DOFS[side])]
        assert np.abs(resid).max() < 1e-6
        np.testing.assert_allclose(res.activation[side], F / model.max_isometric_force)
    assert res.names == model.names and res.muscle_dofs == MUSCLE_DOFS


def test_optimum_matches_bounded_least_squares(model, walk):
    """Eliminating r = tau - B a turns the QP into min |V^1/2 a|^2 + w |B a - tau|^2, a >= 0: lsq_linear."""
    q, tau, _, res = walk
    D = moment_arms(model, q)
    rng = np.random.default_rng(5)
    V, w, fmax = model.volume_weight, DEFAULT_RESERVE_WEIGHT, model.max_isometric_force
    for t in rng.choice(len(q), 3, replace=False):
        for side in ("R", "L"):
            B = D[side][t] * fmax
            tau_t = tau[t, list(MUSCLE_DOFS[side])]
            A = np.vstack([np.diag(np.sqrt(V)), np.sqrt(w) * B])
            b = np.r_[np.zeros(len(V)), np.sqrt(w) * tau_t]
            ref = lsq_linear(A, b, bounds=(0, np.inf), method="bvls", tol=1e-14).x
            np.testing.assert_allclose(res.activation[side][t], ref, atol=1e-6)
            # KKT: gradient of the reduced cost is zero on active muscles and >= 0 on the bound
            g = 2 * V * ref + 2 * w * B.T @ (B @ ref - tau_t)
            assert np.abs(g[ref > 1e-6]).max() < 1e-5 and g[ref <= 1e-6].min() > -1e-5


def test_reserves_stay_below_one_percent_on_a_normal_walk(walk):
    _, tau, _, res = walk
    for side in ("R", "L"):
        peak_tau = np.abs(tau[:, list(MUSCLE_DOFS[side])]).max(axis=0)
        peak_r = np.abs(res.reserve[side]).max(axis=0)
        assert (peak_r < 0.01 * peak_tau).all(), peak_r / peak_tau


def test_physiological_timing_on_the_simulated_walk(model, walk):
    """Peaks (percent of the right gait cycle): Perry & Burnfield 2010 EMG timing."""
    _, _, phase, res = walk
    F = res.force["R"]

    def peak(name):
        return phase[np.argmax(F[:, model.names.index(name)])]

    assert 30 <= peak("soleus") <= 55 and 30 <= peak("med_gas") <= 55        # late stance
    assert peak("tib_ant") <= 12 or peak("tib_ant") >= 60                     # heel strike / swing
    assert 3 <= peak("vas_lat") <= 20 and 3 <= peak("vas_med") <= 20          # loading response
    assert 12 <= peak("glut_med1") <= 50                                      # single support
    ta = F[:, model.names.index("tib_ant")]
    assert ta[(phase > 65) & (phase < 95)].mean() > 5 * ta[(phase > 25) & (phase < 45)].mean()


def test_warm_start_does_not_change_the_solution(model, walk):
    q, tau, _, res = walk
    sub = solve_muscles(model, q[120:121], tau[120:121])
    for side in ("R", "L"):
        np.testing.assert_allclose(sub.force[side][0], res.force[side][120], atol=1e-4)


def test_nan_frames_give_nan_and_do_not_break_the_rest(model, walk):
    q, tau, _, res = walk
    q2, tau2 = q[:20].copy(), tau[:20].copy()
    q2[5, DOF["RKneeFlex"]] = np.nan
    tau2[9, DOF["LAnklePron"]] = np.nan
    out = solve_muscles(model, q2, tau2)
    assert np.isnan(out.force["R"][5]).all() and np.isnan(out.reserve["R"][5]).all()
    assert np.isnan(out.force["L"][9]).all()
    ok_r = np.delete(np.arange(20), 5)
    np.testing.assert_allclose(out.force["R"][ok_r], res.force["R"][ok_r], atol=1e-4)
    np.testing.assert_allclose(out.force["L"][5], res.force["L"][5], atol=1e-4)


def test_zero_moments_need_no_force(model):
    q, _, _ = simulated_walk(n_frames=4)
    res = solve_muscles(model, q, np.zeros_like(q))
    assert np.abs(res.force["R"]).max() < 1e-6 and np.abs(res.reserve["L"]).max() < 1e-9


def test_reserves_fall_as_one_over_their_weight(model, walk):
    """With the active set fixed, r = (I + w B_S V_S^-1 B_S^T)^-1 tau, so w r tends to a constant."""
    q, tau, _, _ = walk
    t = slice(90, 91)
    r3 = solve_muscles(model, q[t], tau[t], reserve_weight=1e3).reserve["R"][0]
    r4 = solve_muscles(model, q[t], tau[t], reserve_weight=1e4).reserve["R"][0]
    np.testing.assert_allclose(1e4 * r4, 1e3 * r3, rtol=0.02, atol=1e-6 * np.abs(1e3 * r3).max())


def test_input_errors(model):
    q, tau, _ = simulated_walk(n_frames=5)
    with pytest.raises(InputError, match="tau"):
        solve_muscles(model, q, tau[:4])
    with pytest.raises(InputError, match="reserve_weight"):
        solve_muscles(model, q, tau, reserve_weight=0.0)


def test_progress_is_reported(model):
    q, tau, _ = simulated_walk(n_frames=300)
    calls = []
    solve_muscles(model, q[:300], tau[:300], progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (600, 600) and all(t == 600 for _, t in calls) and len(calls) >= 3


def test_blocks_of_frames_give_the_same_solution(model, monkeypatch):
    """Frames are independent QPs: solving in blocks of 64 frames (memory bound on long trials) gives the
    one-block result exactly, on the batched path and on PIQP alone (each leg's solver carries on across
    blocks)."""
    import gaittool.muscles.optimize as opt

    q, tau = _noisy_walk(200)
    for fast_path in (True, False):
        monkeypatch.setattr(opt, "BLOCK_FRAMES", 4096)
        whole = solve_muscles(model, q, tau, fast_path=fast_path)
        monkeypatch.setattr(opt, "BLOCK_FRAMES", 64)
        blocks = solve_muscles(model, q, tau, fast_path=fast_path)
        for side in "RL":
            np.testing.assert_array_equal(blocks.force[side], whole.force[side])
            np.testing.assert_array_equal(blocks.reserve[side], whole.reserve[side])
        assert blocks.solver_paths == whole.solver_paths
        assert whole.solver_paths["piqp"] == (0.0 if fast_path else 1.0)


def _noisy_walk(n_frames=400, seed=0):
    """A simulated walk whose moments carry 2 % noise (not exactly reachable by the muscles)."""
    q, tau, _ = simulated_walk(n_frames=n_frames, cycles=n_frames / 100.0)
    return q, tau * (1.0 + 0.02 * np.random.default_rng(seed).standard_normal(tau.shape))


def _cost(model, D, tau_s, a, w=DEFAULT_RESERVE_WEIGHT):
    r = tau_s - np.einsum("tkm,tm->tk", D * model.max_isometric_force, a)
    return (model.volume_weight * a ** 2).sum(axis=1) + w * (r ** 2).sum(axis=1)


def test_certified_fast_path_equals_piqp(model):
    """Every frame the active-set path certifies is PIQP's optimum: same activations to PIQP's interior-point
    accuracy, a cost no higher than PIQP's (to rounding), D F + r = tau and F >= 0."""
    q, tau = _noisy_walk()
    fast = solve_muscles(model, q, tau)
    piqp_only = solve_muscles(model, q, tau, fast_path=False)
    assert fast.solver_paths["active_set_certified"] > 0.9 and piqp_only.solver_paths == {
        "active_set_certified": 0.0, "piqp": 1.0}
    D = moment_arms(model, q)
    for side in ("R", "L"):
        tau_s = tau[:, list(MUSCLE_DOFS[side])]
        np.testing.assert_allclose(fast.activation[side], piqp_only.activation[side], atol=1e-3)
        c_fast = _cost(model, D[side], tau_s, fast.activation[side])
        c_piqp = _cost(model, D[side], tau_s, piqp_only.activation[side])
        assert (c_fast <= c_piqp * (1 + 1e-9) + 1e-12).all()
        assert (fast.force[side] >= 0).all()
        resid = np.einsum("tkm,tm->tk", D[side], fast.force[side]) + fast.reserve[side] - tau_s
        assert np.abs(resid).max() < 1e-6


def test_uncertified_frames_are_solved_by_piqp(model, monkeypatch):
    """One Newton step leaves many frames uncertified; they go to PIQP and the result is unchanged."""
    import gaittool.muscles.optimize as opt
    q, tau = _noisy_walk(200, seed=1)
    ref = solve_muscles(model, q, tau, fast_path=False)
    monkeypatch.setattr(opt, "FAST_ITERATIONS", 1)
    one = solve_muscles(model, q, tau)
    assert 0.0 < one.solver_paths["piqp"] < 1.0
    assert one.solver_paths["piqp"] + one.solver_paths["active_set_certified"] == pytest.approx(1.0)
    for side in ("R", "L"):
        np.testing.assert_allclose(one.activation[side], ref.activation[side], atol=1e-3)


def test_certificate_is_the_kkt_conditions(model):
    """A frame is certified only at a KKT point: the converged active set passes, the all-muscles-at-bound
    start (lam = 2 w_r tau, no Newton step) does not where muscles must pull."""
    from gaittool.muscles.optimize import active_set_solve
    q, tau = _noisy_walk(100, seed=2)
    B = moment_arms(model, q)["R"] * model.max_isometric_force
    tau_s = tau[:, list(MUSCLE_DOFS["R"])]
    a, ok = active_set_solve(B, tau_s, model.volume_weight, DEFAULT_RESERVE_WEIGHT)
    assert ok.all()
    # KKT by hand: with lam = 2 w_r r, 2 V a - B^T lam >= 0 with equality where a > 0
    r = tau_s - np.einsum("tkm,tm->tk", B, a)
    grad = 2 * model.volume_weight * a - np.einsum("tkm,tk->tm", B, 2 * DEFAULT_RESERVE_WEIGHT * r)
    assert np.abs(grad[a > 0]).max() < 1e-6 and grad.min() > -1e-6
    _, ok0 = active_set_solve(B, tau_s, model.volume_weight, DEFAULT_RESERVE_WEIGHT, iterations=0)
    assert not ok0.any()
