"""Muscle polynomials: analytic moment arms vs finite differences, mirroring, scaling, file validation."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.dofs import DOF, MUSCLE_DOFS, N_DOF
from gaittool.muscles.polynomial import (
    DEFAULT_PATH, VARIABLES, joint_variables, lengths, load_muscle_model, moment_arms, monomial_exponents,
    monomials,
)


@pytest.fixture(scope="module")
def model():
    return load_muscle_model()


def _random_q(rng, n):
    """Random poses within the gait range (clinical deg -> model q)."""
    q = np.zeros((n, N_DOF))
    for side in ("R", "L"):
        d = {k: v for k, v in zip(("HipFlex", "HipAbAd", "HipRot", "KneeFlex", "AnkleFlex", "AnklePron"),
                                  MUSCLE_DOFS[side])}
        q[:, d["HipFlex"]] = -np.radians(rng.uniform(-20, 45, n))
        q[:, d["HipAbAd"]] = np.radians(rng.uniform(-12, 12, n))
        q[:, d["HipRot"]] = np.radians(rng.uniform(-15, 15, n))
        q[:, d["KneeFlex"]] = np.radians(rng.uniform(0, 75, n))
        q[:, d["AnkleFlex"]] = np.radians(90 - rng.uniform(-30, 20, n))
        q[:, d["AnklePron"]] = np.radians(rng.uniform(-12, 12, n))
    return q


def test_monomial_count_and_derivative():
    E = monomial_exponents(4)
    assert E.shape == (math.comb(8, 4), 4)
    assert (E.sum(axis=1) <= 4).all() and len({tuple(e) for e in E}) == len(E)
    u = np.array([[0.3, -0.7, 1.1, 0.2]])
    # d/du1 of u0^1 u1^3 = 3 u0 u1^2
    row = int(np.flatnonzero((E == [1, 3, 0, 0]).all(axis=1))[0])
    assert monomials(u, E, derivative=1)[0, row] == pytest.approx(3 * 0.3 * 0.7 ** 2)
    assert monomials(u, E)[0, row] == pytest.approx(0.3 * (-0.7) ** 3)


def test_moment_arms_equal_central_differences_of_lengths(model):
    rng = np.random.default_rng(1)
    q = _random_q(rng, 40)
    D = moment_arms(model, q)
    h = 1e-6
    for side in ("R", "L"):
        for k, dof in enumerate(MUSCLE_DOFS[side]):
            qp, qm = q.copy(), q.copy()
            qp[:, dof] += h
            qm[:, dof] -= h
            fd = -(lengths(model, qp)[side] - lengths(model, qm)[side]) / (2 * h)
            np.testing.assert_allclose(D[side][:, k], fd, atol=2e-8, rtol=1e-6)


def test_piecewise_iliacus_uses_the_upper_piece_beyond_45_deg(model):
    i = model.names.index("iliacus")
    q = np.zeros((2, N_DOF))
    q[:, DOF["RAnkleFlex"]] = q[:, DOF["LAnkleFlex"]] = math.pi / 2
    q[:, DOF["RHipFlex"]] = -np.radians([44.0, 60.0])
    L = lengths(model, q)["R"][:, i]
    # each side of the breakpoint uses its own piece: evaluate the pieces by hand
    cols = [c for c in range(len(model.piece_muscle)) if model.piece_muscle[c] == i]
    u = joint_variables(q, "R")
    by_piece = monomials(u, model.exponents) @ model.coefficients[:, cols]
    lo = [c for c, col in enumerate(cols) if model.piece_domain[col, 2] < np.inf][0]
    np.testing.assert_allclose(L, [by_piece[0, lo], by_piece[1, 1 - lo]], rtol=1e-12)


def test_left_leg_is_the_mirror_of_the_right(model):
    rng = np.random.default_rng(2)
    q = _random_q(rng, 10)
    q_swapped = q.copy()
    q_swapped[:, list(MUSCLE_DOFS["L"])] = q[:, list(MUSCLE_DOFS["R"])]
    np.testing.assert_array_equal(lengths(model, q_swapped)["L"], lengths(model, q)["R"])
    np.testing.assert_array_equal(moment_arms(model, q_swapped)["L"], moment_arms(model, q)["R"])


def test_known_muscle_actions_in_model_convention(model):
    """Textbook signs: tau = D F, so D > 0 means the muscle drives q up (conventions.md)."""
    q = np.zeros((1, N_DOF))
    q[:, [DOF["RAnkleFlex"], DOF["LAnkleFlex"]]] = math.pi / 2
    q[:, DOF["RKneeFlex"]] = np.radians(20)
    D = moment_arms(model, q)["R"][0]
    n = model.names.index
    assert D[0, n("glut_max1")] > 0.02      # hip extensor: q[HipFlex] > 0 is extension
    assert D[0, n("iliacus")] < -0.01       # hip flexor
    assert D[1, n("glut_med2")] < -0.02     # abductor: q[HipAbAd] > 0 is adduction
    assert D[3, n("vas_lat")] < -0.03       # knee extensor: q[KneeFlex] > 0 is flexion
    assert D[3, n("bifemsh")] > 0.01
    assert D[4, n("soleus")] > 0.03         # plantar flexor: q[AnkleFlex] increasing = plantar flexion
    assert D[4, n("tib_ant")] < -0.02
    assert D[5, n("per_long")] < -0.005     # evertor (pronator): q[AnklePron] > 0 is supination
    assert D[5, n("tib_post")] > 0.005      # invertor


def test_nan_frames_give_nan(model):
    q = _random_q(np.random.default_rng(3), 3)
    q[1, DOF["LKneeFlex"]] = np.nan
    L, D = lengths(model, q), moment_arms(model, q)
    assert np.isnan(L["L"][1]).all() and np.isnan(D["L"][1]).all()
    assert np.isfinite(L["L"][[0, 2]]).all() and np.isfinite(L["R"]).all() and np.isfinite(D["R"]).all()


def test_uniform_scaling_scales_lengths_and_moment_arms(model):
    q = _random_q(np.random.default_rng(4), 5)
    scaled = load_muscle_model(scale={"pelvis": 1.08, "thigh": 1.08, "shank": 1.08, "foot": 1.08})
    np.testing.assert_allclose(lengths(scaled, q)["R"], 1.08 * lengths(model, q)["R"], rtol=1e-12)
    np.testing.assert_allclose(moment_arms(scaled, q)["L"], 1.08 * moment_arms(model, q)["L"], rtol=1e-12)
    # a longer shank lengthens the soleus (tibia-calcaneus) but not the gluteus medius (pelvis-femur)
    shank = load_muscle_model(scale={"shank": 1.1})
    n = model.names.index
    assert shank.length_scale[n("soleus")] > 1.08
    assert shank.length_scale[n("glut_med1")] == pytest.approx(1.0, abs=1e-3)


def test_file_content_and_recorded_fit_errors(model):
    assert model.n_muscles == 43 and len(set(model.names)) == 43
    assert "CC BY 3.0" in model.metadata["attribution"]["license"]
    V = model.max_isometric_force * model.optimal_fiber_length
    np.testing.assert_allclose(model.volume_weight, V / V.mean(), rtol=1e-9)
    assert model.fit_errors["length_rms_gait"].max() < 0.2e-3
    assert model.fit_errors["moment_arm_rms_gait"].max() < 1e-3
    assert set(model.reference_segment_lengths) == {"pelvis", "thigh", "shank", "foot"}
    assert 0.35 < model.reference_segment_lengths["thigh"] < 0.45
    assert DEFAULT_PATH.stat().st_size < 1_000_000


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(format="other"), "not a gaittool muscle polynomial file"),
    (lambda d: d["muscles"].pop(), "has 42 muscles"),
    (lambda d: d["muscles"][0]["pieces"][0]["coefficients"].__setitem__(0, None), "malformed piece"),
    (lambda d: d["muscles"][3]["pieces"][0]["exponents"].__setitem__(1, [5, 0, 0]), "total degree"),
    (lambda d: d["muscles"][5].update(max_isometric_force=-1.0), "not positive"),
    (lambda d: d["muscles"][5].update(dofs=["HipFlexion", "Elbow"]), "unknown or repeated"),
    (lambda d: d["reference_segment_lengths"].pop("foot"), "reference_segment_lengths.foot"),
    (lambda d: d["muscles"][7]["scale_weights"].update(thigh=3.0), "summing to"),
])
def test_broken_file_raises_input_error(tmp_path, edit, match):
    doc = json.loads(DEFAULT_PATH.read_text())
    edit(doc)
    path = tmp_path / "poly.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=match):
        load_muscle_model(path=path)


def test_unreadable_file_and_bad_scale(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_muscle_model(path=bad)
    with pytest.raises(InputError, match="cannot be read"):
        load_muscle_model(path=tmp_path / "missing.json")
    with pytest.raises(InputError, match="unknown segment"):
        load_muscle_model(scale={"arm": 1.0})
    with pytest.raises(InputError, match="ratio for thigh"):
        load_muscle_model(scale={"thigh": 0.0})
    with pytest.raises(InputError, match="expected"):
        lengths(load_muscle_model(), np.zeros((3, 20)))


def test_variable_map(model):
    q = np.zeros((1, N_DOF))
    q[0, [DOF["RHipFlex"], DOF["RHipAbAd"], DOF["RHipRot"], DOF["RKneeFlex"], DOF["RAnkleFlex"],
          DOF["RAnklePron"]]] = [0.1, 0.2, 0.3, 0.4, 1.5, 0.6]
    u = joint_variables(q, "R")[0]
    np.testing.assert_allclose(u, [-0.1, 0.2, 0.3, 0.4, math.pi / 2 - 1.5, -0.6])
    assert VARIABLES[4] == "AnkleDorsiflexion"


def test_clinical_pronation_shortens_the_evertors_and_lengthens_tibialis_posterior(model):
    """Anatomy (Perry & Burnfield 2010): the peronei evert (pronate) the foot, tibialis posterior inverts
    it. Clinical pronation of 10 deg (kinematics.angles, manual §5.2: + pronation), through the model's q
    and the polynomial variables, must shorten peroneus longus and brevis and lengthen tibialis
    posterior, on both legs (a sign slip between q and u swaps them)."""
    from gaittool.kinematics.angles import clinical_to_q
    for side in "RL":
        base = {f"{side}AnkleFlex": np.array([0.0, 0.0]), f"{side}AnklePron": np.array([0.0, 10.0])}
        L = lengths(model, clinical_to_q(base))[side]
        change = {name: L[1, model.names.index(name)] - L[0, model.names.index(name)]
                  for name in ("per_long", "per_brev", "tib_post")}
        assert change["per_long"] < -1e-3 and change["per_brev"] < -1e-3, change
        assert change["tib_post"] > 1e-3, change
