"""Fixtures of the browser tests: synthetic trials (tests/tui/synthetic.py) in memory and on disk."""
from __future__ import annotations

import pytest

from tests.tui.synthetic import make_normative, make_trial


@pytest.fixture()
def trials():
    """Two walking trials with different seeds."""
    return [make_trial("walk01", seed=1), make_trial("walk02", seed=2)]


@pytest.fixture()
def normative():
    """A reference set with a knee flexion band and step width / cadence ranges."""
    return make_normative()
