"""Muscles on OpenSim's gait2392 data: polynomials vs OpenSim, and forces vs its static-optimisation reference.

Data (../shared/data/opensim, SOURCES.md): the generic gait2392 model and the scaled subject01 model,
the tutorial walk's IK (Pipelines/Gait2392_Simbody/subject01_walk1_ik.mot) and the reference inverse
dynamics made from it (OutputReference/ResultsInverseDynamics/InverseDynamicsOutput.sto, 0.4-1.6 s), and
the reference static-optimisation muscle forces of the joint-reaction tutorial (100 Hz, 0.5-2.0 s; RRA
kinematics, unweighted squared activations with force-length-velocity: shape agreement is expected, not
equality).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from gaittool.dofs import DOF, MUSCLE_DOFS, N_DOF
from gaittool.muscles.optimize import solve_muscles
from gaittool.muscles.polynomial import VARIABLES, lengths, load_muscle_model, moment_arms


MODELS = ("opensim", "opensim-models")
PIPE = (*MODELS, "Pipelines", "Gait2392_Simbody")
SO_FORCE = (*MODELS, "Tutorials", "Estimating_Joint_Reaction_Loads", "OutputReference",
            "ResultsStaticOptimization", "subject01_StaticOptimization_force.sto")
#: gait2392 coordinate -> (q DOF suffix, sign, offset): q = sign * coordinate + offset (docs/muscles.md).
COORD_TO_Q = {"hip_flexion": ("HipFlex", -1.0, 0.0), "hip_adduction": ("HipAbAd", 1.0, 0.0),
              "hip_rotation": ("HipRot", 1.0, 0.0), "knee_angle": ("KneeFlex", -1.0, 0.0),
              "ankle_angle": ("AnkleFlex", -1.0, math.pi / 2), "subtalar_angle": ("AnklePron", 1.0, 0.0)}
MAJOR = ("soleus", "med_gas", "lat_gas", "tib_ant", "vas_lat", "vas_med", "vas_int", "rect_fem",
         "glut_med1", "glut_med2", "glut_med3", "glut_max1", "glut_max2", "semimem", "semiten", "bifemlh",
         "bifemsh", "iliacus", "psoas", "add_mag2")


def _file(root, *parts):
    path = root.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"{path} is absent")
    return path


def read_sto(path):
    """OpenSim .sto/.mot: (column names, (N, C) array, in_degrees)."""
    lines = path.read_text().splitlines()
    end = next(i for i, line in enumerate(lines) if line.strip() == "endheader")
    in_degrees = any(line.strip().lower() == "indegrees=yes" for line in lines[:end])
    names = lines[end + 1].split()
    data = np.array([[float(v) for v in line.split()] for line in lines[end + 2:] if line.strip()])
    return names, data, in_degrees


def opensim_to_q_tau(names, values, in_degrees, *, moments=False):
    """Map gait2392 coordinates (or their ID moments) of both legs to gaittool's (T, 21) q or tau."""
    out = np.zeros((len(values), N_DOF))
    if not moments:
        out[:, [DOF["RAnkleFlex"], DOF["LAnkleFlex"]]] = math.pi / 2
    for coord, (dof, sign, offset) in COORD_TO_Q.items():
        for s in ("r", "l"):
            col = names.index(f"{coord}_{s}_moment" if moments else f"{coord}_{s}")
            v = values[:, col]
            if moments:
                out[:, DOF[s.upper() + dof]] = sign * v
            else:
                out[:, DOF[s.upper() + dof]] = sign * (np.radians(v) if in_degrees else v) + offset
    return out


@pytest.fixture(scope="module")
def walk(shared_data):
    """q, tau at the ID frames (0.5-1.6 s) and OpenSim's SO forces interpolated to them."""
    ik_n, ik, ik_deg = read_sto(_file(shared_data, *PIPE, "subject01_walk1_ik.mot"))
    id_n, idv, _ = read_sto(_file(shared_data, *PIPE, "OutputReference", "ResultsInverseDynamics",
                                  "InverseDynamicsOutput.sto"))
    so_n, so, _ = read_sto(_file(shared_data, *SO_FORCE))
    t = idv[:, 0]
    t = t[(t >= max(ik[0, 0], so[0, 0]) - 1e-9) & (t <= min(ik[-1, 0], so[-1, 0]) + 1e-9)]
    ik_i = np.column_stack([np.interp(t, ik[:, 0], ik[:, c]) for c in range(ik.shape[1])])
    id_i = np.column_stack([np.interp(t, idv[:, 0], idv[:, c]) for c in range(idv.shape[1])])
    q = opensim_to_q_tau(ik_n, ik_i, ik_deg)
    tau = opensim_to_q_tau(id_n, id_i, False, moments=True)
    so_f = {n: np.interp(t, so[:, 0], so[:, so_n.index(n)]) for n in so_n[1:]}
    return t, q, tau, so_f


@pytest.fixture(scope="module")
def subject01_model():
    generic = load_muscle_model()
    ratios = generic.metadata["validation"]["subject_ratios"]
    return load_muscle_model(scale=ratios)


def test_forces_correlate_with_opensim_static_optimisation(walk, subject01_model):
    t, q, tau, so_f = walk
    res = solve_muscles(subject01_model, q, tau)
    D = moment_arms(subject01_model, q)
    corr = {}
    for side, s in (("R", "r"), ("L", "l")):
        F, r = res.force[side], res.reserve[side]
        assert (F >= 0).all()
        resid = np.einsum("tkm,tm->tk", D[side], F) + r - tau[:, list(MUSCLE_DOFS[side])]
        assert np.abs(resid).max() < 1e-6
        # reserves: below 1 % of the peak joint moments on the sagittal DOFs of this real walk
        peak = np.abs(tau[:, list(MUSCLE_DOFS[side])]).max(axis=0)
        assert (np.abs(r).max(axis=0)[[0, 3, 4]] < 0.01 * peak[[0, 3, 4]]).all()
        for name in MAJOR:
            ours, ref = F[:, subject01_model.names.index(name)], so_f[f"{name}_{s}"]
            corr[f"{name}_{s}"] = np.corrcoef(ours, ref)[0, 1] if ours.std() > 0 and ref.std() > 0 else np.nan
    vals = np.array([corr[f"{n}_r"] for n in ("soleus", "med_gas", "vas_lat", "glut_med1", "tib_ant")])
    print({k: round(v, 2) for k, v in corr.items()})
    assert np.nanmedian(vals) > 0.8, corr
    assert np.nanmedian(list(corr.values())) > 0.6, corr


def test_polynomials_match_opensim_at_random_gait_poses(shared_data):
    osim = pytest.importorskip("opensim")
    generic_path = _file(shared_data, *MODELS, "Models", "Gait2392_Simbody", "gait2392_thelen2003muscle.osim")
    _compare_with_opensim(osim, generic_path, load_muscle_model(), length_factor=2.0, n=150)


def test_scaled_polynomials_match_opensim_subject01(shared_data):
    osim = pytest.importorskip("opensim")
    path = _file(shared_data, *PIPE, "OutputReference", "subject01_simbody.osim")
    generic = load_muscle_model()
    scaled = load_muscle_model(scale=generic.metadata["validation"]["subject_ratios"])
    L_err = _compare_with_opensim(osim, path, scaled, length_factor=None, n=100)
    # the generic polynomial misses subject01 by ~12 mm median; the scaled one by ~1 mm (file's validation)
    assert np.median(L_err) < 2e-3 and L_err.max() < 12e-3


def _compare_with_opensim(osim, path, model, *, length_factor, n):
    """Lengths and OpenSim's own moment arms (computeMomentArm) vs ours at n random gait poses."""
    osim.Logger.removeFileSink()          # no opensim.log in the working directory
    rng = np.random.default_rng(11)
    gait = model.metadata["gait_range_deg"]
    u = np.column_stack([np.radians(rng.uniform(*gait[v], n)) for v in VARIABLES])
    om = osim.Model(str(path))
    state = om.initSystem()
    cs = om.getCoordinateSet()
    coords = [cs.get(c) for c in model.metadata["variables"]["gait2392_coordinate"]]
    csign = model.metadata["variables"]["gait2392_sign"]
    muscles = [om.getMuscles().get(name + "_r") for name in model.names]
    L_os = np.empty((n, 43))
    D_os = np.zeros((n, 6, 43))
    for i in range(n):
        for c, sgn, v in zip(coords, csign, u[i]):
            c.setValue(state, float(sgn * v), False)
        om.realizePosition(state)
        for m, mus in enumerate(muscles):
            L_os[i, m] = mus.getLength(state)
            for k, var in enumerate(VARIABLES):
                if var in model.spanned[m]:
                    D_os[i, k, m] = mus.computeMomentArm(state, coords[k])
    q = np.zeros((n, N_DOF))
    q[:, list(MUSCLE_DOFS["R"])] = (u - np.array(model.metadata["variables"]["offset"])) / \
        np.array(model.metadata["variables"]["sign"])
    L = lengths(model, q)["R"]
    D = moment_arms(model, q)["R"]
    # OpenSim's moment arm is -dL/dcoordinate; ours is -dL/dq with q = sign_q * (coordinate * csign) + offset
    conv = np.array(csign) / np.array(model.metadata["variables"]["sign"])
    D_ref = D_os * conv[None, :, None]
    L_rms = np.sqrt(np.mean((L - L_os) ** 2, axis=0))
    D_rms = np.array([np.sqrt(np.mean((D[:, [VARIABLES.index(v) for v in model.spanned[m]], m]
                                        - D_ref[:, [VARIABLES.index(v) for v in model.spanned[m]], m]) ** 2))
                      for m in range(43)])
    if length_factor is not None:
        tol_L = length_factor * model.fit_errors["length_rms_gait"] + 2e-5
        tol_D = length_factor * model.fit_errors["moment_arm_rms_gait"] + 1e-4
        assert (L_rms < tol_L).all(), [model.names[i] for i in np.flatnonzero(L_rms >= tol_L)]
        assert (D_rms < tol_D).all(), [model.names[i] for i in np.flatnonzero(D_rms >= tol_D)]
    return np.abs(L - L_os)


def test_physiological_timing_on_the_tutorial_walk(shared_data, walk, subject01_model):
    """Right-leg peaks in the phases of Perry & Burnfield (2010), events from the right plate's vertical force."""
    names, grf, _ = read_sto(_file(shared_data, *PIPE, "subject01_walk1_grf.mot"))
    t_grf, fz = grf[:, 0], grf[:, names.index("ground_force_vy")]          # plate on calcn_r (grf.xml)
    on = fz > 20.0
    edges = np.flatnonzero(np.diff(on.astype(int)))
    hs = t_grf[edges[on[edges + 1]]]
    to = t_grf[edges[~on[edges + 1]]]
    hs0 = hs[(hs > 0.5) & (hs < 1.0)][0]                                     # 0.617 s
    to0 = to[to > hs0][0]                                                   # 1.408 s
    t, q, tau, _ = walk
    F = solve_muscles(subject01_model, q, tau).force["R"]

    def peak(name):
        return (t[np.argmax(F[:, subject01_model.names.index(name)])] - hs0) / (to0 - hs0)   # fraction of stance

    assert 0.6 < peak("soleus") < 1.0 and 0.6 < peak("med_gas") < 1.0        # late stance
    assert 0.0 < peak("tib_ant") < 0.2                                       # just after heel strike
    assert 0.05 < peak("vas_lat") < 0.3                                      # loading response
    assert 0.15 < peak("glut_med1") < 0.8                                    # single support
