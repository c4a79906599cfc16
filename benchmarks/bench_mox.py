"""Write / read time and size of a results pair (TRIAL.mox + sidecar) for a 60 s, 100 Hz trial.

All channels: 18 angles + 2 foot progression + 3 pelvis positions, 15 moments, 15 powers, 6 pelvis
residuals, 12 reserves, 86 muscle forces + 86 activations, 2 plates x 9, 6 foot GRF, belt speed,
spatio-temporal parameters, 27 marker residuals; per-cycle data on ~58 cycles per side.
Run: python benchmarks/bench_mox.py [seconds ...]   (default 10 60)
"""
from __future__ import annotations

import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from gaittool.io.trial import Event
from gaittool.dofs import DOF_NAMES
from gaittool.results.channels import build_channels
from gaittool.data import Cycle, Dynamics, GaitAnalysis, GroundReactions, Kinematics, MuscleResult
from gaittool.results.export import export_csv, export_mot
from gaittool.results.store import make_sidecar, make_trial_results, read_results, write_results

RATE, MASS, G = 100.0, 70.0, 9.80665


def trial(seconds: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE)
    t = np.arange(n) / RATE
    w = 2 * np.pi
    q = rng.uniform(0.05, 0.6, 21) * np.sin(w * t[:, None] + rng.uniform(0, 6, 21))
    qd = np.gradient(q, 1 / RATE, axis=0)
    markers = tuple(f"M{k:02d}" for k in range(27))
    res = np.abs(rng.normal(0.004, 0.002, (n, 27)))
    res[rng.random((n, 27)) < 0.01] = np.nan
    kin = Kinematics(q=q, qd=qd, qdd=np.gradient(qd, 1 / RATE, axis=0), rate=RATE, time=t, q_raw=q,
                     marker_labels=markers, marker_residuals=res,
                     frame_rms=np.sqrt(np.nanmean(res ** 2, axis=1)), dof_status=np.zeros((n, 21), np.int8))
    tau = rng.normal(0, 30, (n, 21))
    stance = {s: ((t + off) % 1.0) < 0.6 for s, off in (("R", 0.0), ("L", 0.5))}
    loads = {s: np.c_[np.zeros((n, 2)), np.where(stance[s], MASS * G, 0.0), np.zeros((n, 3))] for s in "RL"}
    dyn = Dynamics(tau=tau, power=tau * qd, foot_loads=loads, kinetics_valid={s: np.ones(n, bool) for s in "RL"},
                   mass=MASS)
    names = tuple(f"muscle{k:02d}" for k in range(43))
    force = {s: np.abs(rng.normal(100, 50, (n, 43))) for s in "RL"}
    dofs = {s: tuple(i for i, d in enumerate(DOF_NAMES) if d[0] == s and d[1:4] in ("Hip", "Kne", "Ank")) for s in "RL"}
    mus = MuscleResult(names=names, force=force, activation={s: force[s] / 1000 for s in "RL"},
                       reserve={s: np.zeros((n, 6)) for s in "RL"}, muscle_dofs=dofs)
    pf = np.stack([loads["R"][:, :3], loads["L"][:, :3]], axis=1)
    grf = GroundReactions(force=pf, cop=np.where(pf[..., 2:3] > 20, 0.3, np.nan) * np.ones(3),
                          free_moment=np.zeros_like(pf), plate_names=("FP1", "FP2"),
                          foot_assignment=np.where(pf[..., 2] > 20, np.array([0, 1]), -1).astype(np.int8))
    cycles = tuple(Cycle(s, k + off, k + 1 + off, k + off + 0.6, True, True)
                   for s, off in (("R", 0.1), ("L", 0.6)) for k in range(int(seconds) - 1))
    events = tuple(Event("Foot Strike", c.side, c.start, "plate") for c in cycles)
    params = {"step_length": {"L": (0.6, 0.01, 50), "R": (0.62, 0.01, 50), "": (0.61, 0.01, 100)},
              "walking_speed": {"": (1.2, 0.0, 1)}, "cadence": {"": (110.0, 1.0, 100)}}
    gait = GaitAnalysis(events=events, cycles=cycles, parameters=params)
    channels = build_channels(kinematics=kin, dynamics=dyn, muscles=mus, grf=grf, gait=gait, mass=MASS,
                              belt_speeds={"belt": np.full(n, 1.2)},
                              foot_progression={"L": np.full(n, 5.0), "R": np.full(n, 4.0)})
    sidecar = make_sidecar(subject={"mass": MASS}, inputs={"walk.c3d": "0" * 64}, options={}, gait=gait,
                           kinematics=kin, dynamics=dyn, muscles=mus)
    return make_trial_results("walk", {"patient": {"name": "Bench"}}, channels, sidecar)


def main(sizes: list[float]) -> None:
    for seconds in sizes:
        results = trial(seconds)
        n = int(seconds * RATE)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            path = write_results(tmp, results)
            t_write = time.perf_counter() - t0
            t0 = time.perf_counter()
            back = read_results(path)
            t_read = time.perf_counter() - t0
            t0 = time.perf_counter()
            export_csv(back, Path(tmp) / "walk.csv")
            t_csv = time.perf_counter() - t0
            t0 = time.perf_counter()
            export_mot(back, Path(tmp) / "walk.mot")
            t_mot = time.perf_counter() - t0
            tracemalloc.start()             # second pass for memory only (tracemalloc slows allocation)
            write_results(tmp, results)
            _, peak_w = tracemalloc.get_traced_memory()
            tracemalloc.reset_peak()
            read_results(path)
            _, peak_r = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            size = path.stat().st_size / 1e6
            side = path.with_name("walk.gaittool.json").stat().st_size / 1e3
            n_cyc = sum(1 for c in results.channels.values() if c.cycles is not None)
            print(f"{seconds:5.0f} s, {n} frames, {len(results.channels)} channels ({n_cyc} normalised): "
                  f".mox {size:.1f} MB + sidecar {side:.0f} kB | write {t_write:.2f} s "
                  f"({n / t_write:,.0f} frames/s, {1000 * t_write / n:.3f} ms/frame, peak {peak_w / 1e6:.0f} MB) | "
                  f"read {t_read:.2f} s ({n / t_read:,.0f} frames/s, peak {peak_r / 1e6:.0f} MB) | "
                  f"csv {t_csv:.2f} s, mot {t_mot:.2f} s")


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [10.0, 60.0])
