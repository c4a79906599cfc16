"""The model file round-trips and rejects broken or foreign files."""
import json

import numpy as np
import pytest

from gaittool.errors import InputError
from gaittool.model.fk import marker_positions
from gaittool.model.calibrate import calibrate_static
from gaittool.model.modelfile import load_model, save_model
from tests.model.standing import SUBJECT, standing_trial


def test_round_trip(tmp_path):
    model = calibrate_static(standing_trial(), SUBJECT)
    back = load_model(save_model(model, tmp_path / "s.model.json"))
    np.testing.assert_allclose(back.mass, model.mass)
    np.testing.assert_allclose(back.inertia, model.inertia)
    q = model.q_static[None] + 0.1
    np.testing.assert_allclose(marker_positions(back, q), marker_positions(model, q), atol=1e-14)
    assert back.marker_names == model.marker_names


@pytest.mark.parametrize("content, match", [
    ("{not json", "is not valid JSON"),
    (json.dumps({"schema": "other"}), "is not a gaittool model file"),
    (json.dumps({"schema": "gaittool.model", "schema_version": 99}), "schema version 99"),
    (json.dumps({"schema": "gaittool.model", "schema_version": 1, "dof_names": []}), "is damaged"),
])
def test_broken_files(tmp_path, content, match):
    p = tmp_path / "bad.model.json"
    p.write_text(content)
    with pytest.raises(InputError, match=match):
        load_model(p)
