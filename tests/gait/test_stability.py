"""Whole-body CoM, extrapolated CoM, margins of stability and minimum toe clearance
(gait/stability.py): analytic cases, a published standing CoM height, and simulator truth."""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gaittool.gait.stability import (G, extrapolated_com, leg_length, minimum_toe_clearance, stability,
                                     whole_body_com)
from gaittool.model.fk import marker_positions
from gaittool.model.skeleton import neutral_pose
from gaittool.pipeline import calibrate_session, solve_session
from gaittool.simulate.effects import Effects
from gaittool.simulate.session import SessionSpec, simulate_session


@pytest.fixture(scope="module", params=[False, True], ids=["overground", "treadmill"])
def solved(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp("stab")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        simulate_session(folder, SessionSpec(seed=1, functional=False, n_walks=1, treadmill=request.param,
                                             treadmill_duration=8.0,
                                             effects=dataclasses.replace(Effects.none(), noise=True)))
        out = solve_session(folder)[0]
    model, _, _ = calibrate_session(folder)
    return model, out, np.load(folder / f"{out.path.stem}.truth.npz")


def test_standing_centre_of_mass_height_is_published_fraction_of_stature(solved):
    """Standing adults carry their CoM at about 55-57 % of stature (Hellebrandt et al. 1938;
    Winter 2009, ch. 4); the de Leva segments of the neutral pose must land there."""
    model = solved[0]
    q0 = neutral_pose(1)
    com = whole_body_com(model, q0)[0]
    sole = np.min(marker_positions(model, q0)[0, :, 2]) - 0.007
    assert 0.53 < (com[2] - sole) / model.subject["height"] < 0.59


def test_xcom_is_com_plus_velocity_over_omega0():
    """Hof 2005: xi = x + v / sqrt(g / l); a CoM moving at 1.2 m/s with l = 0.9 m leads by 0.3629 m."""
    t = np.linspace(0, 1, 101)
    com = np.stack([1.2 * t, 0.05 * np.ones_like(t), 0.95 * np.ones_like(t)], axis=1)
    v = np.tile([1.2, 0.0, 0.0], (101, 1))
    xi, omega0 = extrapolated_com(com, v, 0.9)
    assert omega0 == pytest.approx(np.sqrt(G / 0.9))
    np.testing.assert_allclose(xi[:, 0] - com[:, 0], 1.2 * np.sqrt(0.9 / G), rtol=1e-12)
    np.testing.assert_allclose(xi[:, 1:], com[:, 1:])


def test_minimum_toe_clearance_finds_the_mid_swing_dip():
    """A swing toe path 12 mm above the floor plus lift-off and pre-strike peaks: the clearance is
    12 mm plus the peaks' tails at the dip, found in mid swing, not at foot off or heel strike."""
    s = np.linspace(0, 1, 61)
    bumps = 0.06 * np.exp(-((s - 0.2) / 0.1) ** 2) + 0.04 * np.exp(-((s - 0.85) / 0.08) ** 2)
    mtc, k = minimum_toe_clearance(0.03 + 0.012 + bumps, 0.03, 0, 60)
    assert 20 < k < 45
    assert mtc == pytest.approx(0.012 + bumps[k])
    assert mtc == pytest.approx(0.012 + np.min(bumps[12:51]))
    assert 0.012 < mtc < 0.0125


def test_minimum_toe_clearance_without_a_dip_is_nan():
    z = np.linspace(0.0, 0.1, 40)  # rising all through swing: no mid-swing minimum
    assert np.isnan(minimum_toe_clearance(z, 0.0, 0, 39)[0])


def test_margins_and_clearance_match_simulator_truth(solved):
    """From the pipeline's filtered IK vs from the simulator's true coordinates (same model and
    cycles), 0.5 mm marker noise: per cycle within 6 mm (AP at heel strike), 3 mm (ML), 2 mm (MTC)."""
    model, out, truth = solved
    belts = [np.asarray(v, float) for v in (out.trial.belt_speeds or {}).values()]
    belt = np.mean(belts, axis=0) if belts else None
    cycles = list(out.gait.cycles)
    est = stability(model, out.kinematics.q, rate_hz=out.kinematics.rate, cycles=cycles, belt_speed=belt)
    ref = stability(model, truth["q"].astype(float), rate_hz=out.kinematics.rate, cycles=cycles, belt_speed=belt)
    for key, tol in (("mos_ap_hs", 0.006), ("mos_ml_hs", 0.003), ("mtc", 0.002)):
        a = np.array([r[key] for r in est.per_cycle])
        b = np.array([r[key] for r in ref.per_cycle])
        assert np.isfinite(b).sum() >= 3
        assert np.nanmax(np.abs(a - b)) < tol, key
    # physiological levels for a healthy adult (Hof 2005 fig. 6; Winter 1992: MTC of the toe 1-2 cm; MT2, the
    # point measured here, passes ~17 mm above the toe tip in mid-swing: the sample's toe tip clears by 13.3 mm,
    # its MT2 by 30.2, tests/simulate/test_swing_clearance.py)
    ml = np.nanmean([r["mos_ml_hs"] for r in ref.per_cycle])
    mtc = np.nanmean([r["mtc"] for r in ref.per_cycle])
    assert 0.02 < ml < 0.10 and 0.005 < mtc < 0.035
    assert np.sqrt(np.nanmean((est.mos_ml - ref.mos_ml) ** 2)) < 0.003


def test_pipeline_writes_stability_to_sidecar_and_channels(solved):
    model, out, _ = solved
    side = out.results.sidecar
    assert side["stability"]["leg_length_m"] == pytest.approx(leg_length(model))
    assert len(side["stability"]["per_cycle"]) == len(out.gait.cycles)
    mean, sd, n = side["parameters"]["min_toe_clearance"][""]
    rows = [r["mtc"] for r, c in zip(side["stability"]["per_cycle"], out.gait.cycles)
            if c.valid_kinematics and r["mtc"] is not None]
    assert n == len(rows) and mean == pytest.approx(np.mean(rows))
    com = out.results.channels["CoM.Z"].data
    assert 0.85 < np.nanmean(com) < 1.05
