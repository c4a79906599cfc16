"""The virtual subject: anthropometry and markers that the calibration rules turn back into its geometry."""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.dofs import SEGMENT
from gaittool.simulate.subject import harrington_hip_centres, make_subject, reynolds_s1l5


def test_harrington_equations_by_hand():
    # PW 250 mm, PD 160 mm: x = -0.24*160 - 9.9, y = -(0.33*250 + 7.3), z = -0.30*250 - 10.9 (mm)
    h = harrington_hip_centres(pelvic_width=0.250, pelvic_depth=0.160)
    np.testing.assert_allclose(h["R"] * 1000, [-48.3, -89.8, -85.9], atol=1e-9)
    np.testing.assert_allclose(h["L"] * 1000, [-48.3, 89.8, -85.9], atol=1e-9)


def test_reynolds_s1l5_by_hand():
    np.testing.assert_allclose(reynolds_s1l5(pelvic_width=0.25, pelvic_depth=0.16, sex="male"),
                               [-0.498888 * 0.16, 0.0, 0.111790 * 0.25])


def test_winter_segment_ratios_and_de_leva_mass():
    s = make_subject(height=1.80, mass=80.0, sex="female")
    assert s.geometry.thigh_length["R"] == pytest.approx((0.530 - 0.285) * 1.80)
    assert s.geometry.shank_length["L"] == pytest.approx((0.285 - 0.039) * 1.80)
    assert s.model.mass.sum() == pytest.approx(80.0)
    # de Leva (1996) Table 4, female thigh 14.78 % (scaled so the 9 segments sum to the body mass)
    assert s.model.mass[SEGMENT["RFemur"]] / 80.0 == pytest.approx(0.1478, rel=0.02)


def test_markers_sit_where_the_calibration_rules_need_them():
    s = make_subject()
    r = 0.5 * s.marker_diameter
    loc = {n: v[1] for n, v in s.markers.items()}
    for side in "RL":
        # epicondyles symmetric about the knee centre (0, 0, -L1) of the femur, kw/2 + r out
        mid = 0.5 * (loc[f"{side}LEK"] + loc[f"{side}MEK"])
        np.testing.assert_allclose(mid, [0, 0, -s.geometry.thigh_length[side]], atol=1e-12)
        assert np.linalg.norm(loc[f"{side}LEK"] - loc[f"{side}MEK"]) == pytest.approx(s.knee_width[side] + 2 * r)
        # HEE and MT2 at the same height on the foot's Z axis
        assert loc[f"{side}HEE"][0] == pytest.approx(loc[f"{side}MT2"][0])
        assert loc[f"{side}HEE"][1] == loc[f"{side}MT2"][1] == 0.0
    t1011 = loc["T10"] + 0.26 * (loc["XIPH"] - loc["T10"])
    np.testing.assert_allclose(t1011, 0.0, atol=1e-12)
