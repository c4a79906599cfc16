"""Errors name the file they concern."""
from __future__ import annotations

import pickle

import pytest

from gaittool.errors import InputError, OutputError, naming
from gaittool.gait.events import pelvis_centre


def test_a_kernel_error_gets_the_file_it_was_raised_for():
    with pytest.raises(InputError) as err:
        with naming("/lab/p1/walk03.c3d"):
            pelvis_centre({})
    assert str(err.value) == ("/lab/p1/walk03.c3d: has none of the pelvis markers LASIS, RASIS, LPSIS, RPSIS; "
                              "label the pelvis markers or map them in session.toml.")
    assert pickle.loads(pickle.dumps(err.value)).path == "/lab/p1/walk03.c3d"


def test_an_error_that_names_its_file_keeps_it():
    with pytest.raises(OutputError) as err:
        with naming("walk03.c3d"):
            raise OutputError("/out/gaittool", "is read-only", "choose another --out folder")
    assert err.value.path == "/out/gaittool" and err.value.exit_code == 3
