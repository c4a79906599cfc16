"""No point of the swing foot's outline goes through the floor (issue 18: "none pushes a swing foot
through the floor"). Swing runs from the foot-off event (``Stride.stance`` false); at the toe-off
instant the toe tip may touch the floor (tolerance 2 mm).

Known failure (docs/simulate.md, "Known limitations"): the rigid foot has no toe joint, so its toe tip
is 23-63 mm below the floor at foot off and through the early swing. Strict xfail: the test starts
failing (XPASS) the day the simulator meets it, and then the mark goes.
"""
from __future__ import annotations

import numpy as np
import pytest

from gaittool.model.fk import forward_kinematics
from gaittool.simulate.gait import make_pattern
from gaittool.simulate.motion import FOOT_SEG, build_stride
from gaittool.simulate.subject import make_subject

#: lowest allowed point of the foot outline in swing, m
TOLERANCE = -0.002


def lowest_swing_point(subject, stride, side: str) -> float:
    """Lowest height (m) of the rigid foot's sole outline and heel pivot over this side's swing."""
    i = "RL".index(side)
    P = forward_kinematics(subject.model, stride.q)
    sole = subject.sole[side]
    points = np.vstack([sole["outline"], sole["heel"]])
    z = (P.o[:, FOOT_SEG[side], None] + np.einsum("nij,kj->nki", P.R[:, FOOT_SEG[side]], points))[..., 2]
    return float(z[~stride.stance[:, i]].min())


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="rigid foot without a toe joint: the toe tip is below the floor "
                                       "at foot off (docs/simulate.md, Known limitations)")
@pytest.mark.parametrize("preset", ["normal", "crouch", "stiff_knee", "equinus"])
def test_no_point_of_the_swing_foot_is_below_the_floor(preset):
    subject = make_subject()
    stride = build_stride(subject, make_pattern(preset))
    low = {side: lowest_swing_point(subject, stride, side) for side in "RL"}
    assert min(low.values()) >= TOLERANCE, {s: round(1000 * v, 1) for s, v in low.items()}
