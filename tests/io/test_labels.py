"""Label mapping onto HBM-Gait names."""
from __future__ import annotations

import numpy as np

from gaittool.io.labels import apply_label_map, map_labels


def test_plug_in_gait_with_prefix_and_sacrum():
    m = map_labels(["Jo:LASI", "Jo:RASI", "Jo:SACR", "Jo:LKNE", "Jo:LANK", "Jo:LTOE", "Jo:LTHI", "Jo:LTIB",
                    "Jo:CLAV", "Jo:STRN", "Jo:C7", "Jo:LFHD"])
    assert m == {"Jo:LASI": "LASIS", "Jo:RASI": "RASIS", "Jo:SACR": "SACR", "Jo:LKNE": "LLEK", "Jo:LANK": "LLM",
                 "Jo:LTOE": "LMT2", "Jo:LTHI": "LLTHI", "Jo:LTIB": "LLSHA", "Jo:CLAV": "JN", "Jo:STRN": "XIPH",
                 "Jo:C7": "C7", "Jo:LFHD": "LFHD"}


def test_cgm2_second_metatarsal_beats_toe_and_medial_markers():
    m = map_labels(["LTOE", "LSMH", "LVMH", "LFMH", "LKNM", "LMED", "RKNM", "RMED"])
    assert m["LSMH"] == "LMT2" and m["LTOE"] == "LTOE"   # the loser keeps its own name
    assert m["LVMH"] == "LMT5" and m["LFMH"] == "LFMH"
    assert (m["LKNM"], m["LMED"], m["RKNM"], m["RMED"]) == ("LMEK", "LMM", "RMEK", "RMM")


def test_dotted_names_and_user_map_wins():
    m = map_labels(["R.ASIS", "L.PSIS", "R.Knee.Medial", "R.Ankle.Lat", "L.Ankle", "L.Heel", "R.MT5", "R.GTR"],
                   {"R.GTR": "RGTRO", "L.Heel": "LHEE2"})
    assert m == {"R.ASIS": "RASIS", "L.PSIS": "LPSIS", "R.Knee.Medial": "RMEK", "R.Ankle.Lat": "RLM",
                 "L.Ankle": "LLM", "L.Heel": "LHEE2", "R.MT5": "RMT5", "R.GTR": "RGTRO"}


def test_sacrum_stands_in_for_absent_psis_only():
    T = 4
    sacr = np.arange(12.0).reshape(T, 3)
    out, orig = apply_label_map({"LASI": np.zeros((T, 3)), "RASI": np.ones((T, 3)), "SACR": sacr})
    np.testing.assert_array_equal(out["LPSIS"], sacr)
    np.testing.assert_array_equal(out["RPSIS"], sacr)
    assert orig["LPSIS"] == "SACR" and orig["LASIS"] == "LASI"
    out, _ = apply_label_map({"LPSI": np.full((T, 3), 7.0), "SACR": sacr})
    np.testing.assert_array_equal(out["LPSIS"], 7.0)      # a real PSIS is never overwritten
    np.testing.assert_array_equal(out["RPSIS"], sacr)


def test_opensim_toe_tip_stands_in_for_mt2_only_where_there_is_none():
    from gaittool.io.labels import stand_in_note

    m = map_labels(["R.Toe.Tip", "L.Toe.Tip", "R.Toe.Lat", "R.Heel"])
    assert (m["R.Toe.Tip"], m["L.Toe.Tip"], m["R.Toe.Lat"]) == ("RMT2", "LMT2", "RMT5")
    assert stand_in_note("R.Toe.Tip", "RMT2") == ("RMT2 is taken from R.Toe.Tip: the toe tip stands in for the "
                                                  "2nd metatarsal head (the marker set has no MT2)")
    assert stand_in_note("R.Toe.Lat", "RMT5") == "" and stand_in_note("RTOE", "RMT2") == ""
    for mt2 in ("R.MT2", "RTOE", "RSMH"):        # any real MT2 marker wins; the toe tip keeps its name
        m = map_labels(["R.Toe.Tip", mt2])
        assert m[mt2] == "RMT2" and m["R.Toe.Tip"] == "R.Toe.Tip"
