"""The solve summary's pelvis residual headline: over the frames whose every load was measured."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gaittool.commands.solve import _residual_line
from gaittool.data import Cycle


def _outputs(cycles):
    T = 300
    time = np.arange(T) / 100.0
    tau = np.zeros((T, 21))
    tau[:, 2] = 600.0                                        # a foot beside the plates: its weight is residual
    tau[100:201, 2] = 10.0                                   # both feet measured over 1.00-2.00 s
    return SimpleNamespace(kinematics=SimpleNamespace(time=time),
                           dynamics=SimpleNamespace(tau=tau, mass=60.0), gait=SimpleNamespace(cycles=cycles))


def test_headline_is_over_measured_frames_and_all_frames_are_labelled():
    cycles = (Cycle("R", 0.9, 2.0, 1.5, True, True), Cycle("L", 1.0, 2.1, 1.6, True, True),
              Cycle("R", 2.0, 3.0, 2.6, True, False))
    first, second = _residual_line(_outputs(cycles)).splitlines()
    # measured frames: inside a kinetically valid cycle of both sides, 1.00-2.00 s (101 frames of 10 N)
    assert first.strip() == ("pelvis residual force RMS 10.0 N (1.7 % BW), peak 10.0 N over the 101 frames "
                             "with every load measured")
    rms_all = np.sqrt((101 * 10.0 ** 2 + 199 * 600.0 ** 2) / 300)
    assert second.strip() == (f"pelvis residual force over all frames (a foot beside the plates is not "
                              f"measured): RMS {rms_all:.1f} N, peak 600.0 N")


def test_without_measured_frames_the_headline_says_so():
    line = _residual_line(_outputs((Cycle("R", 0.9, 2.0, 1.5, True, True),)))
    assert line.splitlines()[0].strip() == ("pelvis residual force: no frame has every load measured "
                                            "(both feet on plates or in swing)")
    assert "over all frames" in line.splitlines()[1]


def test_pelvis_residuals_over_all_and_over_measured_frames():
    from gaittool.dynamics.residuals import measured_frames, pelvis_residuals

    o = _outputs((Cycle("R", 0.9, 2.0, 1.5, True, True), Cycle("L", 1.0, 2.1, 1.6, True, True)))
    o.dynamics.tau[:, 3] = 4.0                               # a constant 4 N m root moment
    o.dynamics.tau[0, :] = np.nan                            # a frame IK could not solve is left out
    every = pelvis_residuals(o.dynamics.tau, 60.0)
    rms = np.sqrt((101 * 10.0 ** 2 + 198 * 600.0 ** 2) / 299)
    assert every["force_rms_N"] == pytest.approx(rms) and every["force_max_N"] == 600.0
    assert every["force_rms_percent_bw"] == pytest.approx(100 * rms / (60.0 * 9.80665))
    assert every["moment_rms_Nm"] == pytest.approx(4.0) and "frames" not in every
    measured = pelvis_residuals(o.dynamics.tau, 60.0, measured_frames(o.kinematics.time, o.gait.cycles))
    assert measured["frames"] == 101 and measured["force_rms_N"] == pytest.approx(10.0)
    assert pelvis_residuals(o.dynamics.tau, 60.0, np.zeros(300, bool))["frames"] == 0
