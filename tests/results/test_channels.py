"""build_channels and normalise_cycles against values known by construction (tests/results/synthetic.py)."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.dofs import DOF
from gaittool.gait.cycles import normalise_cycles
from gaittool.results.channels import build_channels, channel_cycles
from gaittool.data import Cycle
from tests.results.synthetic import MASS, MUSCLES, make_stages

G = 9.80665


@pytest.fixture(scope="module")
def stages():
    return make_stages()


@pytest.fixture(scope="module")
def channels(stages):
    kin, dyn, mus, grf, gait = stages
    return build_channels(kinematics=kin, dynamics=dyn, muscles=mus, grf=grf, gait=gait, mass=MASS,
                          belt_speeds={"left": np.full(300, 1.1), "right": np.full(300, 1.3)},
                          foot_progression={"L": np.full(300, 5.0), "R": np.full(300, -2.0)})


def test_normalise_linear_signal_is_exact():
    # x = 3 + 2 t is reproduced exactly by linear interpolation at p% of [start, end].
    t = np.arange(0, 3.0, 0.01)
    x = 3.0 + 2.0 * t
    cyc = normalise_cycles(x, t, [(0.123, 1.2345), Cycle("L", 1.0, 2.5, np.nan, True, True)])
    assert cyc.shape == (2, 101)
    p = np.arange(101) / 100
    np.testing.assert_allclose(cyc[0], 3 + 2 * (0.123 + p * (1.2345 - 0.123)), atol=1e-12)
    np.testing.assert_allclose(cyc[1], 3 + 2 * (1.0 + p * 1.5), atol=1e-12)


def test_normalise_sine_within_interpolation_error_and_2d():
    # linear interpolation of sin(w t) errs by at most w² h² / 8
    h, w = 0.01, 2 * np.pi
    t = np.arange(0, 2.0, h)
    x = np.c_[np.sin(w * t), np.cos(w * t)]
    cyc = normalise_cycles(x, t, [(0.2, 1.2)])
    assert cyc.shape == (1, 101, 2)
    tq = 0.2 + np.arange(101) / 100
    assert np.max(np.abs(cyc[0, :, 0] - np.sin(w * tq))) <= w * w * h * h / 8 + 1e-12
    assert np.max(np.abs(cyc[0, :, 1] - np.cos(w * tq))) <= w * w * h * h / 8 + 1e-12


def test_normalise_outside_and_nan():
    t = np.arange(100) / 100.0
    x = t.copy()
    x[50] = np.nan
    cyc = normalise_cycles(x, t, [(0.5, 1.5)])
    assert np.isnan(cyc[0, 0])                    # t = 0.5 uses the NaN sample
    assert np.all(np.isnan(cyc[0, 50:]))          # beyond the last frame
    assert cyc[0, 10] == pytest.approx(0.6)
    assert normalise_cycles(x, t, []).shape == (0, 101)


def test_clinical_angles_follow_the_conventions_table(stages, channels):
    kin = stages[0]
    # docs/conventions.md: knee flexion = +q, hip flexion = -q, ankle = -q + 90, obliquity = -q.
    np.testing.assert_allclose(channels["Rotation RKneeFlex"].data, np.degrees(kin.q[:, DOF["RKneeFlex"]]))
    np.testing.assert_allclose(channels["Rotation LHipFlex"].data, -np.degrees(kin.q[:, DOF["LHipFlex"]]))
    np.testing.assert_allclose(channels["Rotation RAnkleFlex"].data, 90 - np.degrees(kin.q[:, DOF["RAnkleFlex"]]))
    np.testing.assert_allclose(channels["Rotation PelvicObl"].data, -np.degrees(kin.q[:, DOF["PelvicObl"]]))
    assert channels["Rotation PelvicTil"].unit == "deg" and channels["Rotation PelvicTil"].side == ""
    assert channels["Position PelvisX"].data[100] == pytest.approx(1.2)


def test_moments_powers_and_residuals(stages, channels):
    kin, dyn = stages[0], stages[1]
    # manual §5.2: knee moment extension + = -tau; hip flexion moment extension + = +tau
    np.testing.assert_allclose(channels["Moment RKneeFlex"].data, -dyn.tau[:, DOF["RKneeFlex"]] / MASS)
    np.testing.assert_allclose(channels["Moment LHipFlex"].data, dyn.tau[:, DOF["LHipFlex"]] / MASS)
    np.testing.assert_allclose(channels["Power RAnkleFlex"].data,
                               dyn.tau[:, DOF["RAnkleFlex"]] * kin.qd[:, DOF["RAnkleFlex"]] / MASS)
    assert channels["Moment RKneeFlex"].unit == "Nm/kg" and channels["Power RAnkleFlex"].unit == "W/kg"
    np.testing.assert_allclose(channels["Residual Pelvis.Force.Z"].data, dyn.tau[:, 2])
    np.testing.assert_allclose(channels["Residual Pelvis.Moment.X"].data, dyn.tau[:, 3])


def test_cycles_by_validity(stages, channels):
    kin = stages[0]
    # right: 2 kinematic cycles, 1 kinetic; left: 1 kinematic (the 2nd has a gap), 1 kinetic
    assert channels["Rotation RKneeFlex"].cycles.shape == (2, 101)
    assert channels["Rotation LKneeFlex"].cycles.shape == (1, 101)
    assert channels["Moment RKneeFlex"].cycles.shape == (1, 101)
    assert channels["Force soleus_r"].cycles.shape == (1, 101)
    # the right knee angle's second cycle starts at 1.10 s: frame 110
    assert channels["Rotation RKneeFlex"].cycles[1, 0] == pytest.approx(np.degrees(kin.q[110, DOF["RKneeFlex"]]))
    # side-less channels: a time series without cycles plus per-side normalised copies
    assert channels["Rotation PelvicTil"].cycles is None
    assert channels["L.Rotation PelvicTil"].cycles.shape == (1, 101)
    assert channels["R.Rotation PelvicTil"].cycles.shape == (2, 101)
    assert len(channels["R.Rotation PelvicTil"].data) == 0
    np.testing.assert_allclose(channels["R.Rotation PelvicTil"].cycles[1, 0], np.degrees(kin.q[110, DOF["PelvicTilt"]]))


def test_trunk_kinetic_cycle_needs_both_feet():
    kin, dyn, mus, grf, gait = make_stages()
    # make the left foot's load unknown in the middle of the right kinetic cycle (0.10-1.10 s)
    dyn.kinetics_valid["L"][50:60] = False
    ch = build_channels(kinematics=kin, dynamics=dyn, gait=gait, mass=MASS)
    assert np.all(np.isnan(ch["R.Moment TrunkTilt"].cycles[0]))
    assert np.all(np.isfinite(ch["Moment RKneeFlex"].cycles[0]))   # the leg itself is fine


def test_grf_percent_body_weight_and_plates(stages, channels):
    dyn = stages[1]
    stance = dyn.foot_loads["R"][:, 2] > 0
    np.testing.assert_allclose(channels["R.GRF.Z"].data[stance], 100.0)
    np.testing.assert_allclose(channels["R.GRF.Z"].data[~stance], 0.0)
    assert channels["R.GRF.Z"].unit == "%BW"
    assert channels["FP1.Force.Z"].data.max() == pytest.approx(MASS * G)
    assert channels["FP2.COP.X"].unit == "m"
    assert np.isnan(channels["FP2.COP.X"].data).any() and np.nanmax(channels["FP2.COP.X"].data) == 0.3


def test_muscles_speeds_parameters_residuals(stages, channels):
    kin, mus = stages[0], stages[2]
    for name in MUSCLES:
        assert f"Force {name}_r" in channels and f"Activation {name}_l" in channels
    np.testing.assert_allclose(channels["Force med_gas_l"].data, mus.force["L"][:, 2])
    assert channels["Activation soleus_r"].unit == "F/Fmax"
    assert channels["Reserve RKneeFlex"].data[0] == 0.25
    assert channels["L.Belt.Speed"].data[0] == 1.1 and channels["R.Belt.Speed"].side == "R"
    assert channels["L.Step.Length"].data.tolist() == [0.61] and channels["L.Step.Length"].unit == "m"
    assert channels["Step.Width"].data[0] == 0.12 and channels["Step.Width"].side == ""
    assert channels["Walking.Speed"].unit == "m/s" and channels["Cadence"].data[0] == 110.0
    assert channels["L.Foot.Progression"].data[0] == pytest.approx(np.degrees(0.1))   # rad inside -> deg
    assert channels["LProgression"].data[0] == 5.0 and channels["LProgression"].cycles.shape == (1, 101)
    np.testing.assert_allclose(channels["Residual Marker.LHEE"].data, kin.marker_residuals[:, 2] * 1000)
    assert channels["Residual Marker.RMS"].unit == "mm"


def test_channel_cycles_choose_by_kind_and_validity(stages):
    """Kinetic kinds take the side's cycles with valid kinetics, the others those with valid
    kinematics; the sidecar's JSON cycles, read by the store, give the same."""
    from gaittool.results.store import cycles_from_json, jsonable

    gait = stages[4]
    for cycles in (gait.cycles, cycles_from_json([jsonable(c) for c in gait.cycles])):
        assert [c.start for c in channel_cycles("moment", "R", cycles)] == [0.10]
        assert [c.start for c in channel_cycles("angle", "R", cycles)] == [0.10, 1.10]


def test_kinematics_only():
    kin = make_stages()[0]
    ch = build_channels(kinematics=kin, mass=MASS)
    assert "Moment RKneeFlex" not in ch and ch["Rotation RKneeFlex"].cycles is None
    with pytest.raises(ValueError, match="mass"):
        build_channels(kinematics=kin, mass=0)
