"""The per-cycle feature table (results/features.py, api.features, `gaittool features`): its values
against the channels they summarise, the validity gate, and a CSV that reads as numbers."""
from __future__ import annotations

import csv
import math
import shutil
import warnings

import numpy as np
import pytest

from gaittool.api import features, load
from gaittool.cli import main
from gaittool.results.features import ID_COLUMNS, channel_base, cycle_rows
from gaittool.simulate.session import SessionSpec, simulate_session


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """A root with one simulated overground session (solved by the first features call) and a broken one."""
    base = tmp_path_factory.mktemp("features")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        simulate_session(base / "s1", SessionSpec(seed=3, functional=False, n_walks=1))
    shutil.copytree(base / "s1", base / "s2broken")
    for trial in (base / "s2broken").glob("walk*.c3d"):
        trial.write_bytes(trial.read_bytes()[:3000])
    return base


@pytest.fixture(scope="module")
def table(root):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return features([root])


def test_broken_session_is_reported_and_the_rest_goes_on(table, root):
    rows, failures = table
    assert [f.name for f, _ in failures] == ["s2broken"]
    assert "s2broken" in failures[0][1] or "walk" in failures[0][1]
    assert {r["session"] for r in rows} == {"s1"}


def test_one_row_per_cycle_with_its_times(table, root):
    rows, _ = table
    cycles = load(root / "s1" / "gaittool" / "walk01.mox").cycles
    assert len(rows) == len(cycles) and [(r["side"], r["start_s"]) for r in rows] == \
        sorted((c.side, c.start) for c in cycles)
    for r in rows:
        assert r["stride_time [s]"] == pytest.approx(r["end_s"] - r["start_s"]) or not r["valid_kinematics"]
        assert list(r)[:len(ID_COLUMNS)] == list(ID_COLUMNS)


def test_phase_statistics_equal_the_channel_over_the_window(table, root):
    """Knee flexion max over swing and mean over stance, recomputed from the time series."""
    rows, _ = table
    trial = load(root / "s1" / "gaittool" / "walk01.mox")
    checked = 0
    for r in rows:
        if not r["valid_kinematics"] or not math.isfinite(r["foot_off_s"]):
            continue
        x = trial[f"Rotation {r['side']}KneeFlex"]
        swing = (trial.time >= r["foot_off_s"] - 1e-9) & (trial.time <= r["end_s"] + 1e-9)
        stance = (trial.time >= r["start_s"] - 1e-9) & (trial.time <= r["foot_off_s"] + 1e-9)
        assert r["Rotation KneeFlex [deg] swing max"] == pytest.approx(np.max(x[swing]))
        assert r["Rotation KneeFlex [deg] stance mean"] == pytest.approx(np.mean(x[stance]))
        assert 50 < r["Rotation KneeFlex [deg] swing max"] < 75     # normal swing knee flexion (Winter 1991)
        checked += 1
    assert checked >= 3


def test_kinetics_of_a_cycle_without_valid_kinetics_stay_empty(table):
    rows, _ = table
    kinetic = [c for c in rows[0] if c.startswith(("Moment ", "Power "))]
    assert kinetic
    for r in rows:
        values = np.array([r[c] for c in kinetic], float)
        if r["valid_kinetics"]:
            assert np.isfinite(values).any()
        else:
            assert np.isnan(values).all()
    assert any(r["valid_kinetics"] for r in rows) and not all(r["valid_kinetics"] for r in rows)


def test_channel_base_keeps_the_rows_side_only():
    assert channel_base("Rotation RKneeFlex", "R") == "Rotation KneeFlex"
    assert channel_base("Rotation RKneeFlex", "L") is None
    assert channel_base("L.GRF.Z", "L") == "GRF.Z"
    assert channel_base("RProgression", "R") == "Progression"
    assert channel_base("Rotation PelvicTil", "L") == "Rotation PelvicTil"


def test_command_writes_a_csv_of_numbers(root, table, tmp_path, capsys):
    out = tmp_path / "table.csv"
    assert main(["features", str(root), "-o", str(out)]) == 1          # one session failed
    with out.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        body = list(reader)
    assert len(header) == len(set(header)) and len(body) == len(table[0])
    assert not any(name.startswith("FP") for name in header)
    text = {"subject", "session", "trial", "side", "reason", "valid_kinematics", "valid_kinetics"}
    for row in body:
        for name, cell in zip(header, row):
            if name not in text and cell != "":
                float(cell)                                  # raises on anything but a number
    assert "failed" in capsys.readouterr().err


def test_pandas_reads_the_table_as_numbers(root, tmp_path):
    pd = pytest.importorskip("pandas")
    out = tmp_path / "t.csv"
    main(["features", str(root / "s1"), "-o", str(out)])
    frame = pd.read_csv(out)
    numeric = frame.drop(columns=["subject", "session", "trial", "side", "reason"])
    assert all(np.issubdtype(t, np.number) or t == bool for t in numeric.dtypes)
