"""Inverse dynamics on real recordings against published reference results (skipped where absent).

OpenSim's tutorial walk (subject01, TRC + .mot forces) through our whole pipeline against
OpenSim's reference inverse dynamics (gait2392, its own scaled model): a different model, so
the assertions are shape agreement (correlation) and a loose RMS bound; figures are printed for
the issue note (`pytest -s`).
"""
import numpy as np
import pytest

from gaittool.dynamics.residuals import measured_frames
from gaittool.pipeline import solve_session
from gaittool.io.mot import read_storage
from tests.conftest import SHARED_DATA

PIPE = SHARED_DATA / "opensim" / "opensim-models" / "Pipelines" / "Gait2392_Simbody"
ID_REF = PIPE / "OutputReference" / "ResultsInverseDynamics" / "InverseDynamicsOutput.sto"


@pytest.fixture(scope="module")
def opensim_session(tmp_path_factory):
    if not ID_REF.is_file():
        pytest.skip(f"{ID_REF} is absent")
    folder = tmp_path_factory.mktemp("opensim")
    for name in ("subject01_static.trc", "subject01_walk1.trc", "subject01_walk1_grf.mot"):
        (folder / name).symlink_to(PIPE / name)
    (folder / "session.toml").write_text(
        '[subject]\nmass = 72.6\nheight = 1.8034\nsex = "male"\n'
        '[trials]\nstatic = "subject01_static.trc"\nwalking = ["subject01_walk1.trc"]\n'
        '[labels]\n"R.Toe.Tip" = "RMT2"\n"L.Toe.Tip" = "LMT2"\n[options]\nmuscles = false\n')
    return solve_session(folder)[0]


# (our channel, OpenSim column, sign from OpenSim's to our clinical convention)
PAIRS = [("Moment RHipFlex", "hip_flexion_r_moment", -1), ("Moment RKneeFlex", "knee_angle_r_moment", 1),
         ("Moment RAnkleFlex", "ankle_angle_r_moment", -1), ("Moment LHipFlex", "hip_flexion_l_moment", -1),
         ("Moment LKneeFlex", "knee_angle_l_moment", 1), ("Moment LAnkleFlex", "ankle_angle_l_moment", -1)]


def test_opensim_tutorial_walk_moments(opensim_session):
    ref = read_storage(ID_REF)
    ch = opensim_session.results.channels
    rate = ch["Moment RHipFlex"].rate
    t = np.arange(len(ch["Moment RHipFlex"].data)) / rate
    out = []
    for ours, theirs, sign in PAIRS:
        x = np.interp(ref["time"], t, ch[ours].data)
        y = sign * ref[theirs] / 72.6
        r = np.corrcoef(x, y)[0, 1]
        rms = np.sqrt(np.mean((x - y) ** 2))
        out.append(f"{ours}: RMS {rms:.3f} N m/kg, r {r:.3f}")
        if "Ankle" in ours or "Knee" in ours:
            assert r > 0.9 and rms < 0.2
        else:
            assert r > 0.5 and rms < 0.4
    print("\n" + "\n".join(out))
    k = opensim_session.kinematics
    assert np.nanmean(k.frame_rms) < 0.010


def _session(tmp_path, files, toml):
    for link, target in files.items():
        (tmp_path / link).symlink_to(target)
    (tmp_path / "session.toml").write_text(toml)
    return solve_session(tmp_path)[0]


def _covered_frames(out):
    """Frames whose every external load was measured (gaittool.dynamics.residuals.measured_frames)."""
    return measured_frames(out.kinematics.time, out.gait.cycles)


def test_fukuchi_treadmill_pelvis_residuals(tmp_path):
    d = SHARED_DATA / "fukuchi-wbds"
    if not (d / "WBDS01walkT01.c3d").is_file():
        pytest.skip("Fukuchi data absent")
    out = _session(tmp_path, {"static.c3d": d / "WBDS01static1.c3d", "walkT01.c3d": d / "WBDS01walkT01.c3d"},
                   '[subject]\nsex = "male"\nmass = 74.3\nheight = 1.725\n[options]\nmuscles = false\n')
    frames = _covered_frames(out)
    assert frames.mean() > 0.8
    F = np.linalg.norm(out.dynamics.tau[frames, :3], axis=1)
    M = np.linalg.norm(out.dynamics.tau[frames, 3:6], axis=1)
    weight = 74.3 * 9.81
    # OpenSim's residual checklist calls a peak residual force of 10-25 N 'good' for a full-body model;
    # this marker set has no trunk markers (the trunk is rigid), so the bound here is looser
    assert np.sqrt(np.mean(F ** 2)) < 0.15 * weight
    print(f"\nFukuchi residuals over {frames.sum()} frames: force RMS {np.sqrt(np.mean(F ** 2)):.1f} N "
          f"({100 * np.sqrt(np.mean(F ** 2)) / weight:.1f} % BW), peak {F.max():.1f} N; moment RMS "
          f"{np.sqrt(np.mean(M ** 2)):.1f} N m, peak {M.max():.1f} N m")


def test_qualisys_moments_vs_pycgm2(tmp_path):
    from gaittool.io.c3d import read_c3d_model_outputs
    d = SHARED_DATA / "qualisys-cgm2"
    walk = d / "ClinicalGaitExample__processed__Gait_CGM2_2.c3d"
    if not walk.is_file():
        pytest.skip("Qualisys data absent")
    out = _session(tmp_path, {"static.c3d": d / "ClinicalGaitExample__Static_CGM2_1.c3d", "walk.c3d": walk},
                   '[subject]\nsex = "male"\n[options]\nmuscles = false\n')
    theirs = read_c3d_model_outputs(walk)
    ch = out.results.channels
    t = out.kinematics.time
    lines, corr = [], {}
    for c in out.gait.cycles:
        if not c.valid_kinetics:
            continue
        sel = (t >= c.start) & (t <= c.foot_off)      # stance on the plate
        if np.abs(theirs[f"{c.side}AnkleMoment"][sel, 0]).max() < 50.0:   # N mm/kg: all but zero
            continue   # pyCGM2 did not compute kinetics for this stance
        for joint in ("Hip", "Knee", "Ankle"):
            ours = ch[f"Moment {c.side}{joint}Flex"].data[sel]
            ref = theirs[f"{c.side}{joint}Moment"][sel, 0] / 1000.0    # N mm/kg -> N m/kg
            r = np.corrcoef(ours, ref)[0, 1]
            corr[(c.side, joint)] = r
            lines.append(f"{c.side}{joint} stance: RMS {np.sqrt(np.mean((ours - ref) ** 2)):.3f} N m/kg, r {r:.3f}")
    assert corr, "no cycle with valid kinetics"
    # knee and ankle are the meaningful check (SOURCES.md: pyCGM2's hip centres are misplaced)
    print("\n" + "\n".join(lines))
    assert all(corr[k] > 0.95 for k in corr if k[1] == "Ankle")
    assert all(corr[k] > 0.6 for k in corr if k[1] == "Knee")
