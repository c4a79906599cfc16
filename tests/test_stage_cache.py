"""data.stage_arrays / stages_from_arrays: the stage cache gives back exactly what was solved."""
from __future__ import annotations

import dataclasses

import numpy as np

from gaittool.data import Dynamics, Kinematics, MuscleResult, stage_arrays, stages_from_arrays


def _stages(rng, T=40):
    q = rng.normal(size=(T, 21))
    kin = Kinematics(q=q, qd=rng.normal(size=(T, 21)), qdd=rng.normal(size=(T, 21)), rate=120.0,
                     time=np.arange(T) / 120.0, q_raw=q + 0.01, marker_labels=("LASI", "RASI"),
                     marker_residuals=rng.uniform(0, 0.01, (T, 2)), frame_rms=rng.uniform(0, 0.01, T),
                     dof_status=rng.integers(0, 3, (T, 21)).astype(np.int8), outliers=(("LASI", 3, 5),),
                     iterations=rng.integers(1, 9, T), cutoff_hz=8.0, filter_mode="causal")
    tau = rng.normal(size=(T, 21))
    power = tau * kin.qd
    power[:, :6] = np.nan
    dyn = Dynamics(tau=tau, power=power, foot_loads={"R": rng.normal(size=(T, 6)), "L": rng.normal(size=(T, 6))},
                   kinetics_valid={"R": rng.random(T) > 0.5, "L": rng.random(T) > 0.5}, mass=71.5)
    mus = MuscleResult(names=("glmax1", "soleus"), force={s: rng.uniform(0, 900, (T, 2)) for s in "RL"},
                       activation={s: rng.uniform(0, 1, (T, 2)) for s in "RL"},
                       reserve={s: rng.normal(size=(T, 6)) for s in "RL"},
                       muscle_dofs={"R": (6, 7, 8, 9, 10, 11), "L": (12, 13, 14, 15, 16, 17)},
                       solver_paths={"active_set_certified": 0.75, "piqp": 0.25})
    return kin, dyn, mus


def _assert_equal(a, b):
    assert type(a) is type(b)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, dict):
            assert x.keys() == y.keys(), f.name
            for k in x:
                np.testing.assert_array_equal(x[k], y[k], err_msg=f"{f.name}[{k}]")
        elif isinstance(x, np.ndarray):
            assert x.dtype == y.dtype, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


def test_round_trip_through_an_npz_file(tmp_path):
    kin, dyn, mus = _stages(np.random.default_rng(1))
    np.savez_compressed(tmp_path / "t.npz", **stage_arrays(kin, dyn, mus))
    with np.load(tmp_path / "t.npz", allow_pickle=False) as z:
        back = stages_from_arrays({k: z[k] for k in z.files}, time=kin.time)
    for want, got in zip((kin, dyn, mus), back):
        _assert_equal(want, got)


def test_kinematics_only():
    kin, _, _ = _stages(np.random.default_rng(2))
    k, d, m = stages_from_arrays(stage_arrays(kin), time=kin.time)
    _assert_equal(kin, k)
    assert d is None and m is None
