"""Inverse dynamics on real recordings against published reference results (skipped where absent).

OpenSim's tutorial walk (subject01, TRC + .mot forces) through our whole pipeline against
OpenSim's reference inverse dynamics (gait2392, its own scaled model): a different model, so
the assertions are shape agreement (correlation) and a loose RMS bound; figures are printed for
the issue note (`pytest -s`).
"""
import numpy as np
import pytest

from gaittool.pipeline import solve_session
from tests.conftest import SHARED_DATA

PIPE = SHARED_DATA / "opensim" / "opensim-models" / "Pipelines" / "Gait2392_Simbody"
ID_REF = PIPE / "OutputReference" / "ResultsInverseDynamics" / "InverseDynamicsOutput.sto"


def _read_sto(path):
    lines = path.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip() == "endheader")
    cols = lines[i + 1].split("\t")
    data = np.array([[float(v) for v in line.split()] for line in lines[i + 2:] if line.strip()])
    return {c: data[:, k] for k, c in enumerate(cols)}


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
    ref = _read_sto(ID_REF)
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
